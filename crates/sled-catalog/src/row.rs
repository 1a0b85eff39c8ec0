//! One catalog row, read from a record: what `log list` shows and filters on.

use std::path::Path;

use serde::Serialize;
use sled_record::Record;
use sled_record::names::META_TEST;
use sled_record::shot::{META_SENSORS, SensorsMeta};

use crate::error::Result;

/// A peak of one channel of a record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeakRow {
    /// The channel.
    pub channel: String,
    /// `measured`, or the simulation it comes from (`lockstep`, `prediction`, ...).
    pub kind: String,
    /// Largest magnitude, sign kept, in `unit`.
    pub value: f64,
    /// The recorded unit.
    pub unit: String,
    /// The same value in SI (NaN when the unit is not known to sled-units).
    #[serde(skip)]
    pub value_si: f64,
    /// When it occurred, s on the record's time axis.
    pub time_s: f64,
}

/// One record in the catalog.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The record file.
    pub path: String,
    /// Its size and modification time when indexed (ns since the epoch).
    pub file_bytes: u64,
    #[serde(skip)]
    pub mtime_ns: i64,
    pub test_id: String,
    /// When the record was started, UTC (RFC 3339).
    pub started_utc: String,
    /// Its day, `YYYY-MM-DD` (what `--since` compares).
    pub date: String,
    pub rig: String,
    pub seat: String,
    /// The dummy, when the test names one.
    pub dummy: String,
    pub pulse: String,
    /// `completed`, `aborted` or `truncated`.
    pub outcome: String,
    /// Why it was aborted (empty otherwise).
    pub reason: String,
    /// Messages lost to queue overflow, when the record says.
    pub lost_messages: Option<u64>,
    /// The host's verdicts and ratings (`sledctl.summary` notes), as written.
    pub ratings: std::collections::BTreeMap<String, String>,
    /// The serials of the sensors used.
    pub sensors: Vec<String>,
    pub peaks: Vec<PeakRow>,
}

/// How a store keeps a row's ratings (JSON) and sensors (serials joined by
/// commas) in one text column each, and reads them back: the same for every
/// store.
pub(crate) fn ratings_text(r: &Row) -> String {
    serde_json::to_string(&r.ratings).unwrap_or_default()
}

pub(crate) fn sensors_text(r: &Row) -> String {
    r.sensors.join(",")
}

pub(crate) fn ratings_of(text: &str) -> std::collections::BTreeMap<String, String> {
    serde_json::from_str(text).unwrap_or_default()
}

pub(crate) fn sensors_of(text: &str) -> Vec<String> {
    text.split(',')
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect()
}

/// The SI value of `value` in `unit` (NaN when the unit is unknown).
pub(crate) fn to_si(value: f64, unit: &str) -> f64 {
    sled_units::Quantity::of(value, unit).map_or(f64::NAN, |q| q.value_si())
}

/// Reads the row of the record at `path` (any ending: complete, aborted, truncated).
pub fn row_of(path: &Path, file_bytes: u64, mtime_ns: i64) -> Result<Row> {
    let rec = Record::open(path)?;
    let l = rec.listing();
    let sensors = rec
        .metadata_as::<SensorsMeta>(META_SENSORS)
        .ok()
        .flatten()
        .map(|m| m.sensors.into_iter().map(|s| s.serial).collect())
        .unwrap_or_default();
    let summary = rec.summary().unwrap_or_default();
    let dummy = rec
        .metadata(META_TEST)
        .and_then(|m| m.get("dummy"))
        .cloned()
        .unwrap_or_default();
    Ok(Row {
        path: path.to_string_lossy().to_string(),
        file_bytes,
        mtime_ns,
        test_id: l.test_id,
        date: l.started_utc.get(..10).unwrap_or("").to_string(),
        started_utc: l.started_utc,
        rig: l.rig,
        seat: l.seat,
        dummy,
        pulse: l.pulse,
        outcome: l.ending.word().to_string(),
        reason: match &l.ending {
            sled_record::Ending::Aborted { reason } => reason.clone(),
            _ => String::new(),
        },
        lost_messages: l.lost_messages,
        ratings: summary.notes,
        sensors,
        peaks: l
            .peaks
            .into_iter()
            .map(|p| PeakRow {
                value_si: to_si(p.value, &p.unit),
                channel: p.channel,
                kind: p.kind.name().to_string(),
                value: p.value,
                unit: p.unit,
                time_s: p.time_s,
            })
            .collect(),
    })
}
