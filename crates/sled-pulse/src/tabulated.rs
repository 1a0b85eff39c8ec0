//! Tabulated pulses: linear interpolation through (time, g) points, from CSV
//! text or from samples of a recorded test. Parsing takes a `&str`; reading
//! the file is the caller's business.

use serde::Serialize;
use sled_units::constants::STANDARD_GRAVITY_MPS2;

use crate::error::{PulseError, invalid};

/// A pulse given by points, linearly interpolated, zero outside its first
/// and last time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tabulated {
    times_s: Vec<f64>,
    values_g: Vec<f64>,
}

impl Tabulated {
    /// From points; times strictly increasing and ≥ 0.
    pub fn new(times_s: Vec<f64>, values_g: Vec<f64>) -> Result<Tabulated, PulseError> {
        let t = Tabulated { times_s, values_g };
        t.validate()?;
        Ok(t)
    }

    /// From evenly spaced samples starting at t = 0 (a recorded channel).
    pub fn from_samples(dt_s: f64, values_g: &[f64]) -> Result<Tabulated, PulseError> {
        if !dt_s.is_finite() || dt_s <= 0.0 {
            return Err(invalid(format!("sample interval must be > 0, got {dt_s}")));
        }
        let times = (0..values_g.len()).map(|k| k as f64 * dt_s).collect();
        Tabulated::new(times, values_g.to_vec())
    }

    /// Parses CSV text of (time, acceleration) rows.
    ///
    /// Fields are separated by `,`, `;` or tabs; blank lines and lines
    /// starting with `#` are skipped. An optional header row names the
    /// units: the time column `s` (default) or `ms` (`time_ms`, `t [ms]`,
    /// `time (ms)`), the acceleration column `g` (default) or `m/s^2`
    /// (`accel_mps2`, `a [m/s^2]`). Further columns are ignored.
    pub fn from_csv(text: &str) -> Result<Tabulated, PulseError> {
        let mut time_scale = 1.0;
        let mut accel_scale = 1.0;
        let mut times = Vec::new();
        let mut values = Vec::new();
        let mut header_seen = false;
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split([',', ';', '\t']).map(str::trim).collect();
            if fields.len() < 2 {
                return Err(PulseError::Csv {
                    line: line_no,
                    reason: format!("expected two columns (time, g), got `{line}`"),
                });
            }
            match (fields[0].parse::<f64>(), fields[1].parse::<f64>()) {
                (Ok(t), Ok(a)) => {
                    if !t.is_finite() || !a.is_finite() {
                        return Err(PulseError::Csv {
                            line: line_no,
                            reason: "values must be finite".into(),
                        });
                    }
                    times.push(t * time_scale);
                    values.push(a * accel_scale);
                }
                // A header is allowed once, before the first row.
                (Err(_), Err(_)) if !header_seen && times.is_empty() => {
                    header_seen = true;
                    time_scale = header_time_scale(fields[0]).ok_or_else(|| PulseError::Csv {
                        line: line_no,
                        reason: format!(
                            "header `{}`: the time column must be in s or ms (e.g. `time_s`, `time_ms`)",
                            fields[0]
                        ),
                    })?;
                    accel_scale = header_accel_scale(fields[1]).ok_or_else(|| PulseError::Csv {
                        line: line_no,
                        reason: format!(
                            "header `{}`: the acceleration column must be in g or m/s^2 (e.g. `accel_g`)",
                            fields[1]
                        ),
                    })?;
                }
                _ => {
                    return Err(PulseError::Csv {
                        line: line_no,
                        reason: format!("expected numbers (time, g), got `{line}`"),
                    });
                }
            }
        }
        if times.len() < 2 {
            return Err(PulseError::Csv {
                line: text.lines().count().max(1),
                reason: "a tabulated pulse needs at least two rows".into(),
            });
        }
        for k in 1..times.len() {
            if times[k] <= times[k - 1] {
                return Err(PulseError::Csv {
                    line: data_line(text, k),
                    reason: format!(
                        "times must increase: {} s after {} s",
                        times[k],
                        times[k - 1]
                    ),
                });
            }
        }
        if times[0] < 0.0 {
            return Err(PulseError::Csv {
                line: data_line(text, 0),
                reason: "times must be ≥ 0 (a pulse starts at t = 0)".into(),
            });
        }
        Tabulated::new(times, values)
    }

    /// Checks the points.
    pub fn validate(&self) -> Result<(), PulseError> {
        if self.times_s.len() != self.values_g.len() {
            return Err(invalid("times and values differ in length"));
        }
        if self.times_s.len() < 2 {
            return Err(invalid("a tabulated pulse needs at least two points"));
        }
        if self
            .times_s
            .iter()
            .chain(&self.values_g)
            .any(|v| !v.is_finite())
        {
            return Err(invalid("tabulated values must be finite"));
        }
        if self.times_s[0] < 0.0 {
            return Err(invalid("tabulated times must be ≥ 0"));
        }
        if self.times_s.windows(2).any(|w| w[1] <= w[0]) {
            return Err(invalid("tabulated times must increase strictly"));
        }
        Ok(())
    }

    /// The times, s.
    pub fn times(&self) -> &[f64] {
        &self.times_s
    }

    /// The values, g.
    pub fn values(&self) -> &[f64] {
        &self.values_g
    }

    /// Linear interpolation, zero outside the table.
    pub fn accel_g(&self, t_s: f64) -> f64 {
        let t = &self.times_s;
        let (Some(first), Some(last)) = (t.first(), t.last()) else {
            return 0.0;
        };
        if t_s < *first || t_s > *last {
            return 0.0;
        }
        let k = t.partition_point(|x| *x <= t_s);
        if k == 0 {
            return self.values_g[0];
        }
        if k >= t.len() {
            return self.values_g[t.len() - 1];
        }
        let (t0, t1) = (t[k - 1], t[k]);
        let (a0, a1) = (self.values_g[k - 1], self.values_g[k]);
        a0 + (a1 - a0) * (t_s - t0) / (t1 - t0)
    }

    /// The last time, s.
    pub fn duration_s(&self) -> f64 {
        self.times_s.last().copied().unwrap_or(0.0)
    }

    /// Trapezoid integral, G·s (exact for the interpolant).
    pub fn delta_v_gs(&self) -> f64 {
        self.times_s
            .windows(2)
            .zip(self.values_g.windows(2))
            .map(|(t, a)| 0.5 * (a[0] + a[1]) * (t[1] - t[0]))
            .sum()
    }

    /// Values multiplied by `factor`.
    pub fn scaled(&self, factor: f64) -> Tabulated {
        Tabulated {
            times_s: self.times_s.clone(),
            values_g: self.values_g.iter().map(|v| v * factor).collect(),
        }
    }

    /// `true` when the table starts and ends at zero (no jump at either end).
    pub fn is_continuous(&self) -> bool {
        self.values_g.first() == Some(&0.0) && self.values_g.last() == Some(&0.0)
    }
}

/// The 1-based line of the `k`-th data row (skipping comments, blanks and a header).
fn data_line(text: &str, k: usize) -> usize {
    let mut seen = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let first = line.split([',', ';', '\t']).next().unwrap_or("").trim();
        if first.parse::<f64>().is_err() {
            continue;
        }
        if seen == k {
            return i + 1;
        }
        seen += 1;
    }
    text.lines().count()
}

fn unit_in(header: &str) -> String {
    let h = header.trim().to_ascii_lowercase();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if let (Some(a), Some(b)) = (h.find(open), h.rfind(close))
            && b > a
        {
            return h[a + 1..b].trim().to_string();
        }
    }
    match h.rsplit_once('_') {
        Some((_, u)) => u.to_string(),
        None => h,
    }
}

fn header_time_scale(header: &str) -> Option<f64> {
    match unit_in(header).as_str() {
        "s" | "t" | "time" | "sec" => Some(1.0),
        "ms" => Some(1e-3),
        _ => None,
    }
}

fn header_accel_scale(header: &str) -> Option<f64> {
    match unit_in(header).as_str() {
        "g" | "a" | "accel" | "acceleration" | "pulse" | "decel" => Some(1.0),
        "mps2" | "m/s^2" | "m/s2" | "m/s²" => Some(1.0 / STANDARD_GRAVITY_MPS2),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_and_without_header() {
        let t = Tabulated::from_csv("0,0\n0.1,20\n0.2,0\n").unwrap();
        assert!((t.delta_v_gs() - 2.0).abs() < 1e-12);
        assert_eq!(t.accel_g(0.05), 10.0);
        let t =
            Tabulated::from_csv("# a pulse\ntime_ms, accel_g\n0, 0\n100, 20\n200, 0\n").unwrap();
        assert!((t.duration_s() - 0.2).abs() < 1e-12);
        assert!((t.delta_v_gs() - 2.0).abs() < 1e-12);
        let csv = format!("t [s];a [m/s^2]\n0;0\n1;{STANDARD_GRAVITY_MPS2}\n");
        let t = Tabulated::from_csv(&csv).unwrap();
        assert!((t.accel_g(1.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn csv_errors_name_the_line() {
        let e = Tabulated::from_csv("0,0\n0.1,20\n0.05,0\n").unwrap_err();
        assert_eq!(
            e,
            PulseError::Csv {
                line: 3,
                reason: "times must increase: 0.05 s after 0.1 s".into()
            }
        );
        let e = Tabulated::from_csv("0,0\n0.1,x\n").unwrap_err();
        assert!(matches!(e, PulseError::Csv { line: 2, .. }), "{e}");
        let e = Tabulated::from_csv("time_min,g\n0,0\n").unwrap_err();
        assert!(matches!(e, PulseError::Csv { line: 1, .. }), "{e}");
    }
}
