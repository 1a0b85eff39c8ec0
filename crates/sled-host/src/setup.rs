//! A shot's set-up from what the operator names: a rig (a file, or the
//! shipped `mock` / `lab-can0`), a test (a file, or the shipped `standard` /
//! `far25-562-test2`) and everything the test names (seat, pulse,
//! acceptance rule), read once into [`Loaded`]; then the [`Plan`], with the
//! learned command `tune` left for this rig, test and profile when one fits.
//!
//! The sensors' calibrations are judged on a day the caller gives
//! ([`calibrations`], [`refuse_expired`]; the rule is
//! `sled_control::calibration`), and kept in the record ([`sensors_meta`]).
//!
//! What `sledctl run`, `demo` and `tune` share. Reads the configuration
//! files (through `sled-config`) and a learned command; touches no rig.
//! Each error says what was being read, then its cause, in one text
//! ([`HostError::Config`]).

use std::path::{Path, PathBuf};

use sled_config::{RigConfig, SeatPreset, SeatRef, TestConfig, builtin, load};
use sled_pulse::{AcceptanceRule, Catalog, Pulse};

use sled_control::calibration::{CalibrationCheck, SensorDue, check_calibrations};
use sled_record::shot::{SensorEntry, SensorsMeta};
use sled_time::Date;

use crate::error::{HostError, Result};
use crate::learned::{self, Learned};
use crate::plan::{Plan, PlanRequest, Source};

/// A rig, a test and everything they name, read once.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The rig.
    pub rig: RigConfig,
    /// The rig's file (name and text, for the record).
    pub rig_source: Source,
    /// The test.
    pub test: TestConfig,
    /// The test's file.
    pub test_source: Source,
    /// The seat preset, with the test's overrides.
    pub seat: SeatPreset,
    /// The seat preset's file, when it is one.
    pub seat_source: Option<Source>,
    /// The pulse the test names.
    pub pulse: Pulse,
    /// The acceptance rule: the test's, else the pulse's own.
    pub rule: Option<AcceptanceRule>,
}

/// `what: cause: cause's cause…`, as a chain printer says it.
fn said(what: impl Into<String>, e: &dyn std::error::Error) -> HostError {
    let mut why = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        why.push_str(": ");
        why.push_str(&c.to_string());
        cause = c.source();
    }
    HostError::config(what, why)
}

/// The catalog: the shipped pulses plus those in `dir` (a lab's own).
pub fn catalog(dir: Option<&Path>) -> Result<Catalog> {
    load::catalog_with(dir).map_err(|e| said("reading the pulse catalog", &e))
}

/// A rig file, or the name of a shipped rig (`mock`, `lab-can0`) when no
/// such file exists.
pub fn rig(arg: &Path) -> Result<RigConfig> {
    if !arg.exists() {
        match arg.to_str() {
            Some("mock") => {
                return builtin::mock_rig().map_err(|e| said("the shipped mock rig", &e));
            }
            Some("lab-can0") => {
                return builtin::lab_rig().map_err(|e| said("the shipped lab rig", &e));
            }
            _ => {}
        }
    }
    load::load_rig(arg).map_err(|e| said(format!("rig `{}`", arg.display()), &e))
}

/// The file of a shipped test, by its short name.
fn shipped_test(name: &str) -> Option<&'static str> {
    match name {
        "standard" => Some("rig-config/tests/standard.toml"),
        "far25-562-test2" => Some("rig-config/tests/far25-562-test2.toml"),
        _ => None,
    }
}

/// Reads `rig_arg` (a file, or `mock` / `lab-can0`) and `test_arg` (a file,
/// or `standard` / `far25-562-test2`) and what the test names.
pub fn load_shot(rig_arg: &Path, test_arg: &Path) -> Result<Loaded> {
    let rig = rig(rig_arg)?;
    let rig_source = if rig_arg.exists() {
        Source {
            name: rig_arg.display().to_string(),
            text: load::read(rig_arg)
                .map_err(|e| said(format!("rig `{}`", rig_arg.display()), &e))?,
        }
    } else {
        let name = format!("rig-config/rigs/{}.toml", rig_arg.display());
        Source {
            text: builtin::file(&name).unwrap_or_default().to_string(),
            name,
        }
    };
    let catalog = catalog(None)?;
    let (test, test_source, base_dir) = match test_arg.to_str().and_then(shipped_test) {
        Some(name) if !test_arg.exists() => {
            let text = builtin::file(name).unwrap_or_default();
            let test = match name {
                "rig-config/tests/standard.toml" => builtin::standard_test(),
                _ => builtin::far25_test2(),
            }
            .map_err(|e| said(format!("the shipped test `{name}`"), &e))?;
            (
                test,
                Source {
                    name: name.into(),
                    text: text.into(),
                },
                PathBuf::from("."),
            )
        }
        _ => {
            let what = || format!("test `{}`", test_arg.display());
            let test = load::load_test(test_arg, &catalog).map_err(|e| said(what(), &e))?;
            let text = load::read(test_arg).map_err(|e| said(what(), &e))?;
            (
                test,
                Source {
                    name: test_arg.display().to_string(),
                    text,
                },
                test_arg.parent().unwrap_or(Path::new(".")).to_path_buf(),
            )
        }
    };
    let seat_of = || format!("the seat of test `{}`", test.id);
    let base = load::resolve_seat(&test.seat, &base_dir).map_err(|e| said(seat_of(), &e))?;
    let seat = test.seat_with_overrides(&base);
    let seat_source = match &test.seat {
        SeatRef::File(f) => {
            let path = base_dir.join(f);
            Some(Source {
                name: path.display().to_string(),
                text: load::read(&path).map_err(|e| said(seat_of(), &e))?,
            })
        }
        SeatRef::Builtin(_) => None,
    };
    let pulse = load::resolve_pulse(test.pulse.as_str(), &catalog, &base_dir).map_err(|e| {
        said(
            format!("the pulse `{}` of test `{}`", test.pulse.as_str(), test.id),
            &e,
        )
    })?;
    let rule = match &test.acceptance {
        Some(id) => {
            let entry = catalog.resolve(id).map_err(|e| {
                said(
                    format!("the acceptance rule `{id}` of test `{}`", test.id),
                    &e,
                )
            })?;
            Some(entry.acceptance.ok_or_else(|| {
                HostError::config(
                    format!("test `{}`", test.id),
                    format!("acceptance `{id}` names a pulse without an acceptance rule"),
                )
            })?)
        }
        None => pulse.acceptance.clone(),
    };
    Ok(Loaded {
        rig,
        rig_source,
        test,
        test_source,
        seat,
        seat_source,
        pulse,
        rule,
    })
}

/// The plan of a shot: with `learned` when given, else the profiler's;
/// `bus` instead of the rig's interface, `arm_window_s` instead of its arm
/// window.
pub fn plan(
    l: &Loaded,
    learned: Option<(Learned, PathBuf)>,
    bus: Option<&str>,
    arm_window_s: Option<f64>,
) -> Result<Plan> {
    let mut rig = l.rig.clone();
    if let Some(b) = bus {
        rig.can.interface = b.to_string();
    }
    Plan::build(PlanRequest {
        rig,
        rig_source: l.rig_source.clone(),
        test: l.test.clone(),
        test_source: l.test_source.clone(),
        seat: l.seat.clone(),
        seat_source: l.seat_source.clone(),
        rule: l.rule.clone(),
        pulse: l.pulse.clone(),
        learned,
        arm_window_s,
    })
    .map_err(|e| {
        said(
            format!("planning test `{}` on rig `{}`", l.test.id, l.rig.name),
            &e,
        )
    })
}

/// Where the learned command of this plan's rig, test and profile is kept.
pub fn learned_path(out_dir: &Path, plan: &Plan) -> PathBuf {
    let key = learned::key(&plan.req.rig.name, &plan.req.test.id, plan.base_crc);
    learned::path(out_dir, &key)
}

/// The plan for a `run`: the learned command if one fits, else the
/// profiler's (the plan says which, and why a learned one is not used).
pub fn plan_with_learned(
    l: &Loaded,
    out_dir: &Path,
    use_learned: bool,
    bus: Option<&str>,
    arm_window_s: Option<f64>,
) -> Result<Plan> {
    let base = plan(l, None, bus, arm_window_s)?;
    if !use_learned {
        return Ok(base);
    }
    let path = learned_path(out_dir, &base);
    match Learned::load(&path)? {
        Some(found) => plan(l, Some((found, path)), bus, arm_window_s),
        None => Ok(base),
    }
}

/// The calibration check of `rig`'s sensors on `today`: each channel's sensor
/// and its due date, and the DAQ channels that name none.
pub fn calibrations(
    rig: &RigConfig,
    today: Date,
    override_reason: Option<&str>,
) -> CalibrationCheck {
    let dues: Vec<SensorDue> = rig
        .used_sensors()
        .into_iter()
        .map(|u| SensorDue {
            channel: u.channel,
            serial: u.sensor.serial,
            certificate: u.sensor.certificate,
            due: u.sensor.due,
        })
        .collect();
    let unchecked: Vec<String> = rig
        .channels
        .iter()
        .filter(|c| c.calibration.is_some() && c.sensor.is_none())
        .map(|c| c.name.clone())
        .collect();
    check_calibrations(&dues, &unchecked, today, override_reason)
}

/// An error naming every expired sensor, unless the check was overridden: a
/// shot refused here touches nothing. The supervisor applies the same check
/// again as arm blockers.
pub fn refuse_expired(rig: &RigConfig, check: &CalibrationCheck) -> Result<()> {
    let blockers = check.blockers();
    if blockers.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = blockers.iter().map(ToString::to_string).collect();
    Err(HostError::config(
        format!("the sensors of rig `{}`", rig.name),
        format!(
            "refusing to arm: {}; recalibrate, or shoot anyway with --calibration-override \"REASON\" (recorded)",
            list.join("; ")
        ),
    ))
}

/// A recorded signal with its channel's sensor (serial, sensitivity,
/// calibration date) in its metadata, for exports that are per channel
/// (ISO-MME); unchanged when the channel names no sensor.
pub fn with_sensor(
    signal: sled_record::Signal,
    rig: &RigConfig,
    channel: &str,
) -> sled_record::Signal {
    use sled_record::shot;
    match rig
        .used_sensors()
        .into_iter()
        .find(|u| u.channel == channel)
    {
        Some(u) => signal
            .with(shot::SIGNAL_META_SENSOR_SERIAL, u.sensor.serial)
            .with(shot::SIGNAL_META_SENSOR_SENSITIVITY, u.sensor.sensitivity)
            .with(
                shot::SIGNAL_META_CALIBRATION_DATE,
                u.sensor.calibrated.to_string(),
            ),
        None => signal,
    }
}

/// What the record keeps of the shot's sensors ([`sled_record::shot::META_SENSORS`]).
pub fn sensors_meta(rig: &RigConfig, check: &CalibrationCheck) -> SensorsMeta {
    let used = rig.used_sensors();
    SensorsMeta {
        checked_on: check.today.to_string(),
        sensor_file: rig.sensor_file.clone().unwrap_or_default(),
        sensors: used
            .into_iter()
            .map(|u| {
                let standing = check.sensors.iter().find(|s| s.sensor.channel == u.channel);
                let s = u.sensor;
                SensorEntry {
                    channel: u.channel,
                    serial: s.serial,
                    model: s.model,
                    kind: s.kind.name().to_string(),
                    sensitivity: s.sensitivity,
                    excitation_v: s.excitation_v,
                    range: s.range,
                    polarity: if s.inverted { "negative" } else { "positive" }.to_string(),
                    calibrated: s.calibrated.to_string(),
                    due: s.due.to_string(),
                    certificate: s.certificate,
                    status: standing.map_or("unknown", |s| s.status).to_string(),
                    days_to_due: standing.map_or(0, |s| s.days_to_due),
                }
            })
            .collect(),
        unchecked_channels: check.unchecked_channels.clone(),
        override_reason: check.override_reason.clone(),
        warnings: check.warnings.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_rig_and_test_plan() {
        let l = load_shot(Path::new("mock"), Path::new("standard")).unwrap();
        assert_eq!(l.test_source.name, "rig-config/tests/standard.toml");
        assert_eq!(l.rig_source.name, "rig-config/rigs/mock.toml");
        assert!(!l.rig_source.text.is_empty());
        let p = plan(&l, None, Some("vbus:setup-test"), Some(12.0)).unwrap();
        assert_eq!(p.req.rig.can.interface, "vbus:setup-test");
        assert!(p.learned.is_none());
    }

    #[test]
    fn errors_say_what_was_read_then_each_cause() {
        let e = rig(Path::new("/nonexistent/rig.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("rig `/nonexistent/rig.toml`: cannot read /nonexistent/rig.toml: "),
            "{e}"
        );
        let e = load_shot(Path::new("mock"), Path::new("/nonexistent/test.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("test `/nonexistent/test.toml`: "), "{e}");
    }

    fn day(s: &str) -> Date {
        Date::parse(s).unwrap()
    }

    #[test]
    fn the_shipped_mock_rig_is_calibrated_on_a_day_before_its_due_dates() {
        let rig = rig(Path::new("mock")).unwrap();
        let c = calibrations(&rig, day("2026-12-20"), None);
        assert_eq!(c.sensors.len(), 9);
        assert!(
            c.blockers().is_empty() && c.warnings.is_empty(),
            "{:?}",
            c.warnings
        );
        assert!(refuse_expired(&rig, &c).is_ok());
        let meta = sensors_meta(&rig, &c);
        let belt = meta
            .sensors
            .iter()
            .find(|s| s.channel == "belt_load")
            .unwrap();
        assert_eq!(
            (
                belt.serial.as_str(),
                belt.sensitivity.as_str(),
                belt.calibrated.as_str()
            ),
            ("BLT-7731", "0.25 mV/lbf", "2026-10-15")
        );
    }

    #[test]
    fn an_expired_calibration_refuses_the_shot_and_names_the_sensor() {
        let rig = rig(Path::new("mock")).unwrap();
        // The belt cells are due 2099-10-15 (fixture dates, far in the future:
        // rig-config/sensors/mock.toml): the day after, they are past due.
        let c = calibrations(&rig, day("2099-10-16"), None);
        let e = refuse_expired(&rig, &c).unwrap_err().to_string();
        assert!(
            e.contains("refusing to arm: sensor BLT-7731 on belt_load: calibration was due 2099-10-15 (1 day ago, certificate CAL-2026-1015-07)"),
            "{e}"
        );
        assert!(
            e.contains("BLT-7732 on harness_load") && e.contains("--calibration-override"),
            "{e}"
        );
        // The accelerometers (due 2099-09-01) too; the seat cells (2099-11-02) only warn.
        assert_eq!(c.blockers().len(), 2 + 4);
        assert_eq!(c.warnings.len(), 3, "{:?}", c.warnings);
        // Overridden with a reason: allowed, and the record says so.
        let c = calibrations(&rig, day("2099-10-16"), Some("recalibration booked; QA ok"));
        assert!(refuse_expired(&rig, &c).is_ok());
        let meta = sensors_meta(&rig, &c);
        assert_eq!(
            meta.override_reason.as_deref(),
            Some("recalibration booked; QA ok")
        );
        assert!(
            meta.sensors
                .iter()
                .any(|s| s.serial == "BLT-7731" && s.status == "expired" && s.days_to_due == -1)
        );
    }

    #[test]
    fn no_learned_command_means_the_profilers() {
        let l = load_shot(Path::new("mock"), Path::new("standard")).unwrap();
        let dir = Path::new("/nonexistent/records");
        let p = plan_with_learned(&l, dir, true, None, None).unwrap();
        assert!(p.learned.is_none());
        assert_eq!(
            learned_path(dir, &p).parent().and_then(Path::file_name),
            Some(std::ffi::OsStr::new("learned"))
        );
    }
}
