//! The bus budget: frames per second of every message in each phase of a
//! test, times its worst-case bit time (every stuffable bit stuffed), over
//! the nominal and data bit rates. Computed from the database (cycle times,
//! sample rates, frame formats) and optional rate overrides from the rig.

use std::collections::BTreeMap;

use crate::Error;
use crate::bits::{FrameBits, worst_case_bits};
use crate::dbc::{Activity, Database};

/// Bit rates of the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusTiming {
    pub nominal_bps: f64,
    pub data_bps: f64,
}

impl BusTiming {
    /// The rates the database declares (`SledNominalBitrate`, `SledDataBitrate`).
    pub fn of(db: &Database) -> Self {
        Self {
            nominal_bps: f64::from(db.nominal_bitrate),
            data_bps: f64::from(db.data_bitrate.max(db.nominal_bitrate)),
        }
    }
}

/// A phase of a test, by what is on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Phase {
    /// Heartbeats, status, sled motion, time sync.
    Idle,
    /// Idle plus the profile upload (DAQ nodes not streaming).
    Upload,
    /// Idle plus the DAQ sample streams (zeroing and noise checks).
    PreShot,
    /// Pre-shot plus the setpoint stream: the busiest phase.
    Shot,
}

impl Phase {
    pub const ALL: [Phase; 4] = [Phase::Idle, Phase::Upload, Phase::PreShot, Phase::Shot];

    pub fn name(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Upload => "profile upload",
            Phase::PreShot => "pre-shot (streaming)",
            Phase::Shot => "shot",
        }
    }

    fn includes(self, a: Activity) -> bool {
        match a {
            Activity::Always => true,
            Activity::Upload => self == Phase::Upload,
            Activity::Streaming => matches!(self, Phase::PreShot | Phase::Shot),
            Activity::Shot => self == Phase::Shot,
        }
    }
}

/// Rates that differ from the database's defaults (from the rig config).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rates {
    /// Frames per second by message name (e.g. the control rate for
    /// `HOST_Setpoint` and `SLED_Motion`).
    pub frames_per_s: BTreeMap<String, f64>,
    /// Sample rate by sample-block message name.
    pub sample_rate_hz: BTreeMap<String, f64>,
}

impl Rates {
    /// Sets the frame rate of `name`, which must be a message of `db`.
    pub fn set_frame_rate(&mut self, db: &Database, name: &str, hz: f64) -> Result<(), Error> {
        if db.message_by_name(name).is_none() {
            return Err(Error::BadRate(format!("no message {name} in the DBC")));
        }
        self.frames_per_s.insert(name.to_string(), hz);
        Ok(())
    }

    /// Sets the sample rate of `name`, which must be a sample-block message
    /// of `db`.
    pub fn set_sample_rate(&mut self, db: &Database, name: &str, hz: f64) -> Result<(), Error> {
        match db.message_by_name(name) {
            Some(m) if m.sample_shape().is_some() => {}
            Some(_) => {
                return Err(Error::BadRate(format!(
                    "{name} is not a sample-block message"
                )));
            }
            None => return Err(Error::BadRate(format!("no message {name} in the DBC"))),
        }
        self.sample_rate_hz.insert(name.to_string(), hz);
        Ok(())
    }
}

/// `NAME=2000Hz` / `NAME=10kHz` / `NAME=2000` (a plain number is in Hz;
/// `sled_units::parse_rate_hz`): a message and its rate, as `sledctl can
/// budget --rate` and `--sample-rate` take them.
pub fn parse_message_rate(text: &str) -> Result<(String, f64), Error> {
    let bad = |problem: String| Error::BadRate(format!("{text:?}: {problem}"));
    let (name, v) = text
        .split_once('=')
        .ok_or_else(|| bad("expected MESSAGE=RATE, e.g. HOST_Setpoint=2kHz".to_string()))?;
    let hz = sled_units::parse_rate_hz(v).map_err(|e| match e {
        sled_units::UnitError::OutOfRange { why, .. } => bad(why),
        e => bad(e.to_string()),
    })?;
    Ok((name.to_string(), hz))
}

/// One message's share of the bus.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadRow {
    pub message: String,
    pub id: u32,
    pub len: usize,
    pub fd: bool,
    pub brs: bool,
    pub frames_per_s: f64,
    pub bits: FrameBits,
    pub frame_time_us: f64,
    /// Fraction of the bus time (0..1).
    pub load: f64,
}

/// The budget of one phase.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadReport {
    pub phase: Phase,
    pub timing: BusTiming,
    pub rows: Vec<LoadRow>,
    /// Fraction of the bus time (0..1).
    pub total: f64,
}

/// Computes the worst-case bus load of a phase.
pub fn bus_load(db: &Database, timing: BusTiming, rates: &Rates, phase: Phase) -> LoadReport {
    let mut rows = Vec::new();
    for m in &db.messages {
        if !phase.includes(m.active) {
            continue;
        }
        let fps = match rates.frames_per_s.get(&m.name) {
            Some(f) => *f,
            None => m.frames_per_second(rates.sample_rate_hz.get(&m.name).copied()),
        };
        if fps <= 0.0 {
            continue;
        }
        let bits = worst_case_bits(m.len, m.fd, m.brs, m.extended);
        let t = bits.seconds(timing.nominal_bps, timing.data_bps);
        rows.push(LoadRow {
            message: m.name.clone(),
            id: m.id,
            len: m.len,
            fd: m.fd,
            brs: m.brs,
            frames_per_s: fps,
            bits,
            frame_time_us: t * 1e6,
            load: fps * t,
        });
    }
    let total = rows.iter().map(|r| r.load).sum();
    LoadReport {
        phase,
        timing,
        rows,
        total,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_rates_need_a_name_and_a_rate_in_hz() {
        assert_eq!(
            parse_message_rate("DAQ_SEAT_Samples=10kHz").unwrap(),
            ("DAQ_SEAT_Samples".to_string(), 10e3)
        );
        assert_eq!(
            parse_message_rate("HOST_Setpoint=2000Hz").unwrap().1,
            2000.0
        );
        assert_eq!(parse_message_rate("HOST_Setpoint=2000").unwrap().1, 2000.0);
        let e = parse_message_rate("HOST_Setpoint").unwrap_err().to_string();
        assert_eq!(
            e,
            "\"HOST_Setpoint\": expected MESSAGE=RATE, e.g. HOST_Setpoint=2kHz"
        );
        let e = parse_message_rate("HOST_Setpoint=2 s")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("\"HOST_Setpoint=2 s\": expected a rate (Hz, kHz)"),
            "{e}"
        );
        let e = parse_message_rate("HOST_Setpoint=-5Hz")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "\"HOST_Setpoint=-5Hz\": a rate cannot be negative");
    }

    #[test]
    fn rates_are_set_only_for_messages_that_take_them() {
        let db = crate::builtin().unwrap();
        let mut r = Rates::default();
        r.set_frame_rate(db, "HOST_Setpoint", 2000.0).unwrap();
        assert_eq!(r.frames_per_s.get("HOST_Setpoint"), Some(&2000.0));
        let e = r.set_frame_rate(db, "NOPE", 1.0).unwrap_err().to_string();
        assert_eq!(e, "no message NOPE in the DBC");
        r.set_sample_rate(db, "DAQ_SEAT_Samples", 10e3).unwrap();
        assert_eq!(r.sample_rate_hz.get("DAQ_SEAT_Samples"), Some(&10e3));
        let e = r
            .set_sample_rate(db, "HOST_Setpoint", 1.0)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "HOST_Setpoint is not a sample-block message");
        let e = r.set_sample_rate(db, "NOPE", 1.0).unwrap_err().to_string();
        assert_eq!(e, "no message NOPE in the DBC");
        assert_eq!(r.frames_per_s.len() + r.sample_rate_hz.len(), 2);
    }
}
