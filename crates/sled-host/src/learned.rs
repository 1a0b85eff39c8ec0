//! Learned commands: what `sledctl tune` found, kept for later `run`s.
//!
//! A learned command is the feedforward the sled flew on the last tuning
//! shot, one sample per control period, the same length as the profiler's
//! command. It is saved as JSON under `<record dir>/learned/`, named by rig,
//! test and the CRC of the profiler's own command for that pulse on that rig
//! (`mock--standard--1a2b3c4d.json`): a change to the pulse, the rig's limits
//! or the control rate gives another profile, another key, and the old
//! learning is not used. A run looks its key up and flies the learned
//! command (saying so in the plan) after checking that it still fits the
//! rig.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sled_config::{RigConfig, TestConfig};
use sled_pulse::RigLimits;

use crate::error::{HostError, Result};

/// The file format's name.
pub const FORMAT: &str = "sledctl-learned/1";

/// One tuning shot's result, for the history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShotNorms {
    pub shot: u32,
    /// RMS of target − measured over the pulse, g.
    pub rms_error_g: f64,
    pub peak_error_g: f64,
    pub accepted: bool,
    pub record: String,
}

/// A learned command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Learned {
    pub format: String,
    pub rig: String,
    pub test: String,
    pub pulse: String,
    /// CRC-32 of the profiler's own command (hex): the key's last part.
    pub profile_crc: String,
    pub sample_period_us: u16,
    /// The learned feedforward, m/s².
    pub command_mps2: Vec<f64>,
    /// Tuning shots that went into it.
    pub shots: u32,
    pub history: Vec<ShotNorms>,
    /// Whether the last shot met the acceptance rule.
    pub converged: bool,
}

/// The key of a rig, test and profile.
pub fn key(rig: &str, test: &str, profile_crc: u32) -> String {
    let clean = |s: &str| {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
    };
    format!("{}--{}--{profile_crc:08x}", clean(rig), clean(test))
}

/// Where the learned command of `key` lives under a record directory.
pub fn path(record_dir: &Path, key: &str) -> PathBuf {
    record_dir.join("learned").join(format!("{key}.json"))
}

impl Learned {
    /// Reads one, if the file exists.
    pub fn load(path: &Path) -> Result<Option<Learned>> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(cause) => {
                return Err(HostError::Io {
                    path: path.to_path_buf(),
                    what: "reading the learned command",
                    cause,
                });
            }
        };
        let l: Learned = serde_json::from_str(&text).map_err(|e| HostError::Learned {
            path: path.to_path_buf(),
            why: format!("not a learned command: {e}"),
        })?;
        if l.format != FORMAT {
            return Err(HostError::Learned {
                path: path.to_path_buf(),
                why: format!("format `{}`, expected `{FORMAT}`", l.format),
            });
        }
        Ok(Some(l))
    }

    /// Writes it (to a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<()> {
        let io = |what, cause| HostError::Io {
            path: path.to_path_buf(),
            what,
            cause,
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| io("creating the directory", e))?;
        }
        let text = serde_json::to_string_pretty(self).map_err(|e| HostError::Learned {
            path: path.to_path_buf(),
            why: e.to_string(),
        })?;
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, text + "\n").map_err(|e| io("writing", e))?;
        std::fs::rename(&tmp, path).map_err(|e| io("renaming into place", e))
    }

    /// Whether this command may be flown for `test` on `rig` whose profiler
    /// command is `base` (CRC `base_crc`): same key, same length and rate,
    /// and within the rig's acceleration, thrust, speed and stroke, ending at
    /// rest. The reason it may not, otherwise.
    pub fn fits(
        &self,
        rig: &RigConfig,
        test: &TestConfig,
        base_crc: u32,
        base: &[f64],
        limits: &RigLimits,
    ) -> std::result::Result<(), String> {
        if self.rig != rig.name || self.test != test.id {
            return Err(format!(
                "it was learned for rig `{}`, test `{}`",
                self.rig, self.test
            ));
        }
        if self.profile_crc != format!("{base_crc:08x}") {
            return Err(format!(
                "it was learned on another profile (CRC {}, this one {base_crc:08x})",
                self.profile_crc
            ));
        }
        let period_us = (1e6 / limits.control_rate_hz).round();
        if f64::from(self.sample_period_us) != period_us || self.command_mps2.len() != base.len() {
            return Err(format!(
                "{} samples at {} µs, the profile has {} at {period_us} µs",
                self.command_mps2.len(),
                self.sample_period_us,
                base.len()
            ));
        }
        check_command(&self.command_mps2, limits)
    }
}

/// A command's kinematics against the rig's limits.
pub fn check_command(command: &[f64], limits: &RigLimits) -> std::result::Result<(), String> {
    let dt = 1.0 / limits.control_rate_hz;
    if let Some(i) = command.iter().position(|a| !a.is_finite()) {
        return Err(format!("sample {i} is not a number"));
    }
    let peak = command.iter().copied().fold(0.0f64, |m, a| m.max(a.abs()));
    if peak > limits.max_accel_mps2 {
        return Err(format!(
            "its peak {:.1} m/s² exceeds the rig's {:.1} m/s²",
            peak, limits.max_accel_mps2
        ));
    }
    if let Some(thrust) = limits.max_thrust_n {
        let need = peak * limits.moving_mass_kg;
        if need > thrust {
            return Err(format!(
                "it needs {need:.0} N of thrust, the rig has {thrust:.0} N"
            ));
        }
    }
    let (mut v, mut x, mut v_max, mut x_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for a in command {
        let v_next = v + a * dt;
        x += 0.5 * (v + v_next) * dt;
        v = v_next;
        v_max = v_max.max(v.abs());
        x_max = x_max.max(x);
    }
    if v_max > limits.max_velocity_mps {
        return Err(format!(
            "it reaches {v_max:.2} m/s, the rig's limit is {:.2} m/s",
            limits.max_velocity_mps
        ));
    }
    if x_max + limits.stroke_margin_m > limits.stroke_m {
        return Err(format!(
            "it needs {:.2} m of stroke with the margin, the rig has {:.2} m",
            x_max + limits.stroke_margin_m,
            limits.stroke_m
        ));
    }
    if v.abs() > 0.05 {
        return Err(format!("it ends at {v:.3} m/s, not at rest"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use sled_config::builtin;

    fn learned_for(base: &[f64], crc: u32) -> Learned {
        Learned {
            format: FORMAT.into(),
            rig: "mock".into(),
            test: "standard".into(),
            pulse: "fig17:3".into(),
            profile_crc: format!("{crc:08x}"),
            sample_period_us: 1000,
            command_mps2: base.to_vec(),
            shots: 2,
            history: vec![],
            converged: true,
        }
    }

    #[test]
    fn saves_loads_and_checks_its_fit() {
        let rig = builtin::mock_rig().unwrap();
        let test = builtin::standard_test().unwrap();
        let limits = rig.rig_limits();
        let p = sled_pulse::profile(&sled_pulse::standard_pulse(), &limits).unwrap();
        let base = &p.trajectory.accel_mps2;
        let l = learned_for(base, 0xabcd);
        let dir = tempfile::tempdir().unwrap();
        let k = key("mock", "standard", 0xabcd);
        assert_eq!(k, "mock--standard--0000abcd");
        let at = path(dir.path(), &k);
        assert_eq!(Learned::load(&at).unwrap(), None);
        l.save(&at).unwrap();
        let back = Learned::load(&at).unwrap().unwrap();
        assert_eq!(back, l);
        assert_eq!(back.fits(&rig, &test, 0xabcd, base, &limits), Ok(()));
        assert!(
            back.fits(&rig, &test, 0x1234, base, &limits)
                .unwrap_err()
                .contains("another profile")
        );
        // A command that would not stop, or that is too strong, is refused.
        let mut fast = l.clone();
        for a in fast.command_mps2.iter_mut() {
            *a *= 1.5;
        }
        assert!(fast.fits(&rig, &test, 0xabcd, base, &limits).is_err());
        std::fs::write(&at, "{}").unwrap();
        assert!(Learned::load(&at).is_err());
    }
}
