//! A shot record read into memory in the layout of `sled_record::shot`: every
//! signal channel with its metadata, the configuration files attached at the
//! shot, the simulator's set-up, and what is missing.
//!
//! Reading never fails on a record that is merely incomplete: a truncated or
//! aborted record gives what it holds, and [`Shot::notes`] says what could
//! not be found or parsed, so the report and replay can say so.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use sled_config::{RigConfig, SeatPreset, TestConfig};
use sled_record::names::META_JSON_KEY;
use sled_record::shot::{self as layout, GapsMeta, ScenarioMeta};
use sled_record::{Ending, Integrity, Loss, Record, RecordSpec, SignalKind};

use crate::error::Result;

/// One channel of the record: a signal in engineering units with its
/// metadata, on the record's time axis (s from the fire command).
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: String,
    pub unit: String,
    pub kind: SignalKind,
    pub topic: String,
    /// The signal's metadata (`cfc`, `sim`, `iso_mme`, `zero_offset`, ...).
    pub metadata: BTreeMap<String, String>,
    /// s from the record's time origin, ascending.
    pub time_s: Vec<f64>,
    /// In `unit`; NaN where the recorded value was not a finite number.
    pub values: Vec<f64>,
}

impl Channel {
    fn meta_f64(&self, key: &str) -> Option<f64> {
        self.metadata
            .get(key)
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|v| v.is_finite())
    }

    /// The SAE J211 class from the signal metadata.
    pub fn cfc(&self) -> Option<f64> {
        self.meta_f64(layout::SIGNAL_META_CFC).filter(|c| *c > 0.0)
    }

    /// The simulator output it is compared with (`belt_load`).
    pub fn sim(&self) -> Option<&str> {
        self.metadata
            .get(layout::SIGNAL_META_SIM)
            .map(String::as_str)
            .filter(|s| !s.is_empty())
    }

    /// −1 when its sign is opposite to the simulator output's, else 1.
    pub fn sim_sign(&self) -> f64 {
        match self.meta_f64(layout::SIGNAL_META_SIM_SIGN) {
            Some(s) if s < 0.0 => -1.0,
            _ => 1.0,
        }
    }

    /// The ISO-MME channel code, if configured.
    pub fn iso_mme(&self) -> Option<&str> {
        self.metadata
            .get(layout::SIGNAL_META_ISO_MME)
            .map(String::as_str)
            .filter(|s| !s.is_empty())
    }

    /// The offset removed by pre-shot zeroing, in the channel's unit.
    pub fn zero_offset(&self) -> Option<f64> {
        self.meta_f64(layout::SIGNAL_META_ZERO_OFFSET)
    }

    /// ± full scale in the channel's unit.
    pub fn full_scale(&self) -> Option<f64> {
        self.meta_f64(layout::SIGNAL_META_FULL_SCALE)
            .filter(|f| *f > 0.0)
    }

    /// The node that measured it.
    pub fn node(&self) -> Option<&str> {
        self.metadata
            .get(layout::SIGNAL_META_NODE)
            .map(String::as_str)
    }

    /// `<topic>.<name>`, never ambiguous.
    pub fn path(&self) -> String {
        format!("{}.{}", self.topic, self.name)
    }

    /// Samples whose value is a finite number.
    pub fn finite_samples(&self) -> usize {
        self.values.iter().filter(|v| v.is_finite()).count()
    }

    /// First and last time, s.
    pub fn span_s(&self) -> Option<(f64, f64)> {
        Some((*self.time_s.first()?, *self.time_s.last()?))
    }
}

/// A metadata record shown as a table: key/value rows, or (for a JSON array
/// of objects, such as the pre-shot checks) one row per element.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "layout", rename_all = "lowercase")]
pub enum MetaTable {
    /// `key: value` rows.
    Rows { rows: Vec<(String, String)> },
    /// A table with column names.
    Table {
        columns: Vec<String>,
        rows: Vec<Vec<String>>,
    },
}

impl MetaTable {
    /// From a metadata record's map: its exact JSON when it has one, else its keys.
    pub fn from_metadata(map: &BTreeMap<String, String>) -> MetaTable {
        if let Some(value) = map
            .get(META_JSON_KEY)
            .and_then(|j| serde_json::from_str::<serde_json::Value>(j).ok())
        {
            if let serde_json::Value::Array(items) = &value
                && !items.is_empty()
                && items.iter().all(|i| i.is_object())
            {
                let mut columns: Vec<String> = Vec::new();
                for item in items {
                    if let serde_json::Value::Object(o) = item {
                        for k in o.keys() {
                            if !columns.contains(k) {
                                columns.push(k.clone());
                            }
                        }
                    }
                }
                let rows = items
                    .iter()
                    .map(|item| {
                        columns
                            .iter()
                            .map(|c| item.get(c).map(json_text).unwrap_or_default())
                            .collect()
                    })
                    .collect();
                return MetaTable::Table { columns, rows };
            }
            let mut rows = Vec::new();
            flatten("", &value, &mut rows);
            return MetaTable::Rows { rows };
        }
        MetaTable::Rows {
            rows: map
                .iter()
                .filter(|(k, _)| k.as_str() != META_JSON_KEY)
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        }
    }

    /// Whether it has nothing to show.
    pub fn is_empty(&self) -> bool {
        match self {
            MetaTable::Rows { rows } => rows.is_empty(),
            MetaTable::Table { rows, .. } => rows.is_empty(),
        }
    }
}

fn json_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Null => String::new(),
        other => other.to_string(),
    }
}

fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
    match v {
        serde_json::Value::Object(o) => {
            for (k, child) in o {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, child, out);
            }
        }
        other => out.push((
            if prefix.is_empty() {
                "value".to_string()
            } else {
                prefix.to_string()
            },
            json_text(other),
        )),
    }
}

/// A shot record in memory.
#[derive(Debug, Clone)]
pub struct Shot {
    pub path: PathBuf,
    pub spec: RecordSpec,
    /// `started_utc` of the identity, when present.
    pub started_utc: Option<String>,
    pub ending: Ending,
    pub integrity: Integrity,
    pub losses: Vec<Loss>,
    /// Every signal channel, in the record's topic order.
    pub channels: Vec<Channel>,
    /// The test as attached at the shot (`test.toml`), when it parses.
    pub test: Option<TestConfig>,
    /// The seat preset as attached (`seat.toml`), or the shipped one the test names.
    pub seat: Option<SeatPreset>,
    /// The rig as attached (`rig.toml`).
    pub rig: Option<RigConfig>,
    /// The simulator's set-up (`sledctl.scenario`), when written in the layout's form.
    pub scenario: Option<ScenarioMeta>,
    /// The samples the host counted missing, per stream and channel (`sledctl.gaps`), with the
    /// rig's limits; `None` in a record written before they were counted.
    pub gaps: Option<GapsMeta>,
    /// The prediction corridor (`sledctl.corridor`), in a record of a shot
    /// that computed one.
    pub corridor: Option<sled_record::shot::CorridorMeta>,
    /// Metadata records shown as tables, by name (`sledctl.preshot`, `sledctl.realtime`, ...).
    pub metadata: BTreeMap<String, MetaTable>,
    /// Raw CAN frames in the record, per bus.
    pub can_frames: BTreeMap<String, u64>,
    /// What could not be found or read, one sentence each.
    pub notes: Vec<String>,
}

impl Shot {
    /// Opens and reads a record (complete, aborted or truncated).
    pub fn open(path: impl AsRef<Path>) -> Result<Shot> {
        let rec = Record::open(path.as_ref())?;
        Shot::from_record(&rec)
    }

    /// Reads everything the reports need from an open record.
    pub fn from_record(rec: &Record) -> Result<Shot> {
        let mut notes = Vec::new();
        let mut channels = Vec::new();
        for topic in rec.topics().iter().filter(|t| !t.signals.is_empty()) {
            let series = rec.group_series(&topic.topic)?;
            for (s, info) in series.into_iter().zip(&topic.signals) {
                channels.push(Channel {
                    name: s.name,
                    unit: s.unit,
                    kind: s.kind,
                    topic: s.topic,
                    metadata: info.metadata.clone(),
                    time_s: s.time_s,
                    values: s.values,
                });
            }
        }
        let attachment_text = |name: &str| {
            rec.attachment(name)
                .and_then(|a| String::from_utf8(a.data.clone()).ok())
        };
        let catalog = sled_config::builtin::catalog().ok();
        let test = match (attachment_text(layout::ATTACH_TEST), &catalog) {
            (Some(text), Some(catalog)) => {
                match sled_config::parse_test(layout::ATTACH_TEST, &text, catalog) {
                    Ok(t) => Some(t),
                    Err(e) => {
                        notes.push(format!(
                            "the attached {} does not parse against the shipped pulse catalog ({e}); \
                             acceptance rule and limits are not known",
                            layout::ATTACH_TEST
                        ));
                        None
                    }
                }
            }
            (None, _) => {
                notes.push(format!(
                    "no {} attached: acceptance rule and limits are not known",
                    layout::ATTACH_TEST
                ));
                None
            }
            (Some(_), None) => None,
        };
        let seat = match attachment_text(layout::ATTACH_SEAT) {
            Some(text) => match sled_config::parse_seat(layout::ATTACH_SEAT, &text) {
                Ok(s) => Some(s),
                Err(e) => {
                    notes.push(format!(
                        "the attached {} does not parse ({e})",
                        layout::ATTACH_SEAT
                    ));
                    None
                }
            },
            None => match test.as_ref().map(|t| &t.seat) {
                Some(sled_config::SeatRef::Builtin(col)) => Some(SeatPreset::from_column(*col)),
                _ => None,
            },
        };
        let rig = match attachment_text(layout::ATTACH_RIG) {
            Some(text) => match sled_config::parse_rig(layout::ATTACH_RIG, &text) {
                Ok(r) => Some(r),
                Err(e) => {
                    notes.push(format!(
                        "the attached {} does not parse ({e})",
                        layout::ATTACH_RIG
                    ));
                    None
                }
            },
            None => None,
        };
        let scenario = match rec.metadata_as::<ScenarioMeta>(layout::META_SCENARIO) {
            Ok(s) => s,
            Err(e) => {
                notes.push(format!(
                    "metadata {} is not in the layout's form ({e}); the simulator set-up is rebuilt from the attached files",
                    layout::META_SCENARIO
                ));
                None
            }
        };
        let gaps = match rec.metadata_as::<GapsMeta>(layout::META_GAPS) {
            Ok(Some(g)) => Some(g),
            Ok(None) => {
                notes.push(format!(
                    "no {} in the record: missing samples were not counted by the host (only the gaps the report finds on each channel's time base are known)",
                    layout::META_GAPS
                ));
                None
            }
            Err(e) => {
                notes.push(format!(
                    "metadata {} is not in the layout's form ({e}): missing samples are not known",
                    layout::META_GAPS
                ));
                None
            }
        };
        let corridor = match rec.metadata_as(layout::META_CORRIDOR) {
            Ok(c) => c,
            Err(e) => {
                notes.push(format!(
                    "metadata {} is not in the layout's form ({e}): no prediction corridor",
                    layout::META_CORRIDOR
                ));
                None
            }
        };
        let mut metadata = BTreeMap::new();
        for name in [
            layout::META_PRESHOT,
            layout::META_REALTIME,
            layout::META_SCENARIO,
            layout::META_PROFILE,
            layout::META_TIMESYNC,
        ] {
            if let Some(map) = rec.metadata(name) {
                metadata.insert(name.to_string(), MetaTable::from_metadata(map));
            }
        }
        let mut can_frames = BTreeMap::new();
        for t in rec.topics().iter().filter(|t| t.kind == "can") {
            let bus = t
                .topic
                .strip_prefix("/can/")
                .unwrap_or(&t.topic)
                .to_string();
            can_frames.insert(bus, t.messages);
        }
        let shot = Shot {
            path: rec.path().to_path_buf(),
            spec: rec.spec().clone(),
            started_utc: rec
                .metadata(sled_record::names::META_RECORD)
                .and_then(|m| m.get("started_utc"))
                .cloned(),
            ending: rec.ending().clone(),
            integrity: rec.integrity().clone(),
            losses: rec.losses().to_vec(),
            channels,
            test,
            seat,
            rig,
            scenario,
            gaps,
            corridor,
            metadata,
            can_frames,
            notes,
        };
        Ok(shot.with_layout_notes())
    }

    fn with_layout_notes(mut self) -> Shot {
        let mut missing = Vec::new();
        if self.measured(layout::SLED_ACCEL).is_none() {
            missing.push(format!(
                "no measured {} on /measured/{}",
                layout::SLED_ACCEL,
                layout::GROUP_SLED
            ));
        }
        if self.command(layout::COMMAND_ACCEL).is_none() {
            missing.push(format!(
                "no {} on /command/{}",
                layout::COMMAND_ACCEL,
                layout::GROUP_PROFILE
            ));
        }
        if !self
            .channels
            .iter()
            .any(|c| c.kind == SignalKind::SimPrediction)
        {
            missing.push("no prediction (/sim/prediction/design)".to_string());
        }
        if !self
            .channels
            .iter()
            .any(|c| c.kind == SignalKind::SimLockstep)
        {
            missing.push("no lockstep simulation (/sim/lockstep/design)".to_string());
        }
        for m in missing {
            self.notes.push(format!("the record has {m}"));
        }
        self
    }

    /// Channels of one kind.
    pub fn of_kind(&self, kind: SignalKind) -> impl Iterator<Item = &Channel> {
        self.channels.iter().filter(move |c| c.kind == kind)
    }

    /// A channel of `kind` by name.
    pub fn find(&self, kind: SignalKind, name: &str) -> Option<&Channel> {
        self.of_kind(kind).find(|c| c.name == name)
    }

    /// A measured channel by name.
    pub fn measured(&self, name: &str) -> Option<&Channel> {
        self.find(SignalKind::Measured, name)
    }

    /// A command channel by name.
    pub fn command(&self, name: &str) -> Option<&Channel> {
        self.find(SignalKind::Command, name)
    }

    /// The lockstep simulation's channel of a design variable (`belt_load`).
    pub fn lockstep(&self, name: &str) -> Option<&Channel> {
        self.find(SignalKind::SimLockstep, name)
    }

    /// The prediction's channel of a design variable.
    pub fn prediction(&self, name: &str) -> Option<&Channel> {
        self.find(SignalKind::SimPrediction, name)
    }

    /// What the shot's pulse is judged by, chosen as the host chose it
    /// (`sled_analysis::shot_acceptance::for_pulse`): the test's rule, else
    /// the pulse's own, else tracking of the target shape. The pulse is
    /// resolved in the shipped catalog.
    pub fn acceptance(
        &self,
    ) -> std::result::Result<sled_analysis::shot_acceptance::Acceptance, String> {
        let test = self
            .test
            .as_ref()
            .ok_or_else(|| "the test configuration is not in the record".to_string())?;
        let rule = match &test.acceptance {
            Some(_) => Some(self.acceptance_rule()?),
            None => None,
        };
        let catalog = sled_config::builtin::catalog().map_err(|e| e.to_string())?;
        let id = test.pulse.as_str();
        let pulse = catalog.resolve(id).map_err(|e| {
            format!(
                "the test's pulse `{id}` is not in the shipped catalog ({e}): the target is unknown"
            )
        })?;
        Ok(sled_analysis::shot_acceptance::for_pulse(rule, &pulse))
    }

    /// The control loop's period, s: the record's `sledctl.clock`
    /// `control_period_ns`, else the rig file's control rate, else 1 ms.
    pub fn control_period_s(&self) -> f64 {
        let recorded = match self.metadata.get("sledctl.clock") {
            Some(MetaTable::Rows { rows }) => rows
                .iter()
                .find(|(k, _)| k == "control_period_ns")
                .and_then(|(_, v)| v.parse::<f64>().ok()),
            _ => None,
        };
        recorded
            .map(|ns| ns * 1e-9)
            .or_else(|| self.rig.as_ref().map(|r| 1.0 / r.control.rate_hz))
            .filter(|s| s.is_finite() && *s > 0.0)
            .unwrap_or(1e-3)
    }

    /// The acceptance rule the test names, resolved in the shipped catalog.
    pub fn acceptance_rule(&self) -> std::result::Result<sled_pulse::AcceptanceRule, String> {
        let test = self
            .test
            .as_ref()
            .ok_or_else(|| "the test configuration is not in the record".to_string())?;
        let id = test
            .acceptance
            .as_ref()
            .ok_or_else(|| format!("test {} names no acceptance rule", test.id))?;
        let catalog = sled_config::builtin::catalog().map_err(|e| e.to_string())?;
        let pulse = catalog
            .resolve(id)
            .map_err(|e| format!("acceptance rule {id}: {e}"))?;
        pulse
            .acceptance
            .ok_or_else(|| format!("catalog pulse {id} has no acceptance rule"))
    }
}

/// The design variables as the layout records them: base name and unit, in
/// `sled_model::DesignVariables::NAMES` order.
pub fn design_signals() -> [(&'static str, &'static str); 10] {
    sled_model::DesignVariables::signals()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_signals_carry_the_layout_units() {
        let d = design_signals();
        assert_eq!(d[0], ("seat_displacement", "in"));
        assert_eq!(d[1], ("belt_load", "lbf"));
        assert_eq!(d[6], ("pelvis_decel", "g"));
        assert_eq!(d[7], ("head_velocity", "in/s"));
        for (base, _) in d {
            assert!(sled_config::SimOutput::from_name(base).is_some(), "{base}");
        }
    }

    #[test]
    fn metadata_tables_from_json_arrays_and_maps() {
        let arr = serde_json::json!([{"channel": "belt_load", "offset": 12.5}, {"channel": "x", "noise_rms": 1}]);
        let map = BTreeMap::from([(META_JSON_KEY.to_string(), arr.to_string())]);
        match MetaTable::from_metadata(&map) {
            MetaTable::Table { columns, rows } => {
                assert_eq!(columns, ["channel", "offset", "noise_rms"]);
                assert_eq!(rows[0], ["belt_load", "12.5", ""]);
                assert_eq!(rows[1], ["x", "", "1"]);
            }
            other => panic!("{other:?}"),
        }
        let plain = BTreeMap::from([("fifo".to_string(), "granted".to_string())]);
        assert_eq!(
            MetaTable::from_metadata(&plain),
            MetaTable::Rows {
                rows: vec![("fifo".into(), "granted".into())]
            }
        );
        let obj = serde_json::json!({"a": {"b": 1}, "c": "x"});
        let map = BTreeMap::from([(META_JSON_KEY.to_string(), obj.to_string())]);
        assert_eq!(
            MetaTable::from_metadata(&map),
            MetaTable::Rows {
                rows: vec![("a.b".into(), "1".into()), ("c".into(), "x".into())]
            }
        );
    }
}
