//! Pre-shot check of the sensors' calibrations: a shot is refused when a
//! sensor on one of its channels is past its calibration due date, and warned
//! about when one is due within [`DUE_SOON_DAYS`]. An operator may override
//! the refusal with a reason, which the record keeps. Pure: "today" is an
//! argument (the caller reads the one wall clock, `sled_time::today_utc`).
//!
//! A sensor is valid through its due date and past due the day after.

use serde::Serialize;
use sled_time::Date;

use crate::state::ArmBlocker;

/// A warning is given when a sensor is due within this many days.
pub const DUE_SOON_DAYS: i64 = 30;

/// A channel's sensor and when its calibration is due.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorDue {
    /// The rig channel.
    pub channel: String,
    /// The sensor's serial.
    pub serial: String,
    /// Its calibration certificate.
    pub certificate: String,
    /// When its next calibration is due.
    #[serde(serialize_with = "date_text")]
    pub due: Date,
}

fn date_text<S: serde::Serializer>(d: &Date, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(d)
}

/// One sensor's standing on the day of the shot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorStanding {
    #[serde(flatten)]
    pub sensor: SensorDue,
    /// Days from today to the due date (negative: past due).
    pub days_to_due: i64,
    /// `ok`, `due_soon` or `expired`.
    pub status: &'static str,
}

/// What the check found, for the terminal and the record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationCheck {
    /// The day it was judged on.
    #[serde(serialize_with = "date_text")]
    pub today: Date,
    /// Every sensor of the shot, in channel order.
    pub sensors: Vec<SensorStanding>,
    /// The DAQ channels with no sensor named (their calibration is not checked).
    pub unchecked_channels: Vec<String>,
    /// The operator's reason for shooting with an expired calibration.
    pub override_reason: Option<String>,
    /// Messages for the operator: each sensor due soon, each expired one
    /// (overridden), each unchecked channel.
    pub warnings: Vec<String>,
}

impl CalibrationCheck {
    /// The sensors past due.
    pub fn expired(&self) -> impl Iterator<Item = &SensorStanding> {
        self.sensors.iter().filter(|s| s.status == "expired")
    }

    /// What keeps the shot from arming: each expired sensor, unless overridden.
    pub fn blockers(&self) -> Vec<ArmBlocker> {
        if self.override_reason.is_some() {
            return Vec::new();
        }
        self.expired()
            .map(|s| ArmBlocker::CalibrationExpired {
                serial: s.sensor.serial.clone(),
                channel: s.sensor.channel.clone(),
                why: expired_text(s),
            })
            .collect()
    }
}

fn expired_text(s: &SensorStanding) -> String {
    let late = -s.days_to_due;
    format!(
        "calibration was due {} ({late} day{} ago, certificate {})",
        s.sensor.due,
        if late == 1 { "" } else { "s" },
        s.sensor.certificate
    )
}

/// Judges every sensor of a shot on `today`. `unchecked`: the DAQ channels
/// that name no sensor. `override_reason`: the operator's reason to shoot
/// with an expired calibration (blank reasons count as none).
pub fn check_calibrations(
    sensors: &[SensorDue],
    unchecked: &[String],
    today: Date,
    override_reason: Option<&str>,
) -> CalibrationCheck {
    let reason = override_reason
        .map(str::trim)
        .filter(|r| !r.is_empty())
        .map(str::to_string);
    let mut warnings = Vec::new();
    let standings: Vec<SensorStanding> = sensors
        .iter()
        .map(|s| {
            let days_to_due = today.days_until(s.due);
            let status = if days_to_due < 0 {
                "expired"
            } else if days_to_due <= DUE_SOON_DAYS {
                "due_soon"
            } else {
                "ok"
            };
            SensorStanding {
                sensor: s.clone(),
                days_to_due,
                status,
            }
        })
        .collect();
    for s in &standings {
        match s.status {
            "due_soon" => warnings.push(format!(
                "sensor {} on {}: calibration due {} (in {} day{})",
                s.sensor.serial,
                s.sensor.channel,
                s.sensor.due,
                s.days_to_due,
                if s.days_to_due == 1 { "" } else { "s" }
            )),
            "expired" => {
                if let Some(r) = &reason {
                    warnings.push(format!(
                        "sensor {} on {}: {}; OVERRIDDEN by the operator: {r}",
                        s.sensor.serial,
                        s.sensor.channel,
                        expired_text(s)
                    ));
                }
            }
            _ => {}
        }
    }
    for c in unchecked {
        warnings.push(format!(
            "channel {c} names no sensor: its calibration is not checked"
        ));
    }
    CalibrationCheck {
        today,
        sensors: standings,
        unchecked_channels: unchecked.to_vec(),
        override_reason: reason,
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn day(s: &str) -> Date {
        Date::parse(s).unwrap()
    }

    fn due(channel: &str, serial: &str, d: &str) -> SensorDue {
        SensorDue {
            channel: channel.into(),
            serial: serial.into(),
            certificate: format!("CAL-{serial}"),
            due: day(d),
        }
    }

    #[test]
    fn an_expired_sensor_blocks_and_is_named() {
        let s = [
            due("belt_load", "BLT-1", "2026-12-19"),
            due("head_accel_x", "ACC-1", "2027-06-01"),
        ];
        let c = check_calibrations(&s, &[], day("2026-12-20"), None);
        let b = c.blockers();
        assert_eq!(b.len(), 1);
        assert_eq!(
            b[0].to_string(),
            "sensor BLT-1 on belt_load: calibration was due 2026-12-19 (1 day ago, certificate CAL-BLT-1)"
        );
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        assert_eq!(c.sensors[1].status, "ok");
    }

    #[test]
    fn the_due_date_itself_is_still_valid_and_warned() {
        let s = [due("belt_load", "BLT-1", "2026-12-20")];
        let c = check_calibrations(&s, &[], day("2026-12-20"), None);
        assert!(c.blockers().is_empty());
        assert_eq!(c.sensors[0].status, "due_soon");
        assert_eq!(
            c.warnings,
            ["sensor BLT-1 on belt_load: calibration due 2026-12-20 (in 0 days)"]
        );
    }

    #[test]
    fn due_soon_is_thirty_days() {
        let s = [due("a", "S-1", "2027-01-19"), due("b", "S-2", "2027-01-20")];
        let c = check_calibrations(&s, &[], day("2026-12-20"), None);
        assert_eq!(c.sensors[0].status, "due_soon");
        assert_eq!(c.sensors[1].status, "ok");
        assert_eq!(c.warnings.len(), 1);
    }

    #[test]
    fn an_override_with_a_reason_arms_and_is_kept() {
        let s = [due("belt_load", "BLT-1", "2026-11-30")];
        let c = check_calibrations(
            &s,
            &["seat_x".to_string()],
            day("2026-12-20"),
            Some(" recal booked, QA approved "),
        );
        assert!(c.blockers().is_empty());
        assert_eq!(
            c.override_reason.as_deref(),
            Some("recal booked, QA approved")
        );
        assert!(c.warnings[0].contains("20 days ago") && c.warnings[0].contains("OVERRIDDEN"));
        assert!(c.warnings[1].contains("seat_x names no sensor"));
        // A blank reason is no override.
        let c = check_calibrations(&s, &[], day("2026-12-20"), Some("  "));
        assert_eq!(c.blockers().len(), 1);
        assert_eq!(c.override_reason, None);
    }
}
