//! One channel as a `time_s,value` CSV table (what `sledctl filter` reads
//! and `sledctl log export` / `sledctl export` write): parsing, the value
//! column's unit from the header, and the sample rate from the time column.
//!
//! A first line that is not two numbers is a header; a unit written after
//! the value column's name in brackets or parentheses (`time_s,value
//! [lbf]`) is the channel's unit. A time column with a unit must say
//! seconds. Blank lines and lines starting with `#` are skipped. The time
//! column is kept as written, so a filtered table can repeat it exactly.
//!
//! Pure: text in, a [`ChannelCsv`] or an [`AnalysisError::ChannelCsv`]
//! naming the line out. The caller puts the file's name in front. Kept in
//! the library (not the binary) so the fuzz target `filter_csv` reaches it.

use crate::error::{AnalysisError, Result};

/// A parsed channel: the header, the time column as written, the times and
/// the values.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelCsv {
    pub header: Option<String>,
    /// The value column's unit from the header (`value [lbf]`).
    pub unit: Option<String>,
    pub time_text: Vec<String>,
    pub time_s: Vec<f64>,
    pub values: Vec<f64>,
    /// 1-based line numbers of the data rows, for messages.
    pub lines: Vec<usize>,
}

/// Steps further than this from their mean (as a fraction) are refused.
const STEP_ERROR: f64 = 0.01;
/// Steps further than this from their mean are reported.
const STEP_WARNING: f64 = 1e-4;
/// Fewer samples than this are no channel to filter.
const MIN_SAMPLES: usize = 3;

fn at_line(line: usize, problem: String) -> AnalysisError {
    AnalysisError::ChannelCsv {
        line: Some(line),
        problem,
    }
}

/// Parses a `time_s,value` table (see the module documentation).
pub fn parse(text: &str) -> Result<ChannelCsv> {
    let mut channel = ChannelCsv {
        header: None,
        unit: None,
        time_text: Vec::new(),
        time_s: Vec::new(),
        values: Vec::new(),
        lines: Vec::new(),
    };
    let mut first = true;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 2 {
            return Err(at_line(
                line_no,
                format!("expected 2 columns (time_s,value), found {}", fields.len()),
            ));
        }
        let numbers = (fields[0].parse::<f64>(), fields[1].parse::<f64>());
        if first {
            first = false;
            if numbers.0.is_err() || numbers.1.is_err() {
                let time = fields[0].to_ascii_lowercase();
                if ["ms", "us", "µs", "min"].iter().any(|u| {
                    time.ends_with(&format!("_{u}"))
                        || time.contains(&format!("[{u}]"))
                        || time.contains(&format!("({u})"))
                }) {
                    return Err(at_line(
                        line_no,
                        format!(
                            "the time column must be in seconds (time_s), its header says '{}'",
                            fields[0]
                        ),
                    ));
                }
                channel.header = Some(line.to_string());
                channel.unit = header_unit(fields[1]);
                continue;
            }
        }
        let time = numbers
            .0
            .ok()
            .filter(|t| t.is_finite())
            .ok_or_else(|| at_line(line_no, format!("time '{}' is not a number", fields[0])))?;
        let value = numbers.1.ok().filter(|v| v.is_finite()).ok_or_else(|| {
            at_line(
                line_no,
                format!("value '{}' is not a finite number", fields[1]),
            )
        })?;
        if let (Some(&prev), Some(&prev_line)) = (channel.time_s.last(), channel.lines.last())
            && time <= prev
        {
            return Err(at_line(
                line_no,
                format!("time {time} s does not follow {prev} s on line {prev_line}"),
            ));
        }
        channel.time_text.push(fields[0].to_string());
        channel.time_s.push(time);
        channel.values.push(value);
        channel.lines.push(line_no);
    }
    if channel.values.len() < MIN_SAMPLES {
        return Err(AnalysisError::ChannelCsv {
            line: None,
            problem: format!(
                "needs at least {MIN_SAMPLES} samples, found {}",
                channel.values.len()
            ),
        });
    }
    Ok(channel)
}

/// The unit in a column header: `value [lbf]`, `force (kN)`; `None` without one.
pub fn header_unit(column: &str) -> Option<String> {
    let c = column.trim();
    let (open, close) = match c.chars().last()? {
        ']' => ('[', ']'),
        ')' => ('(', ')'),
        _ => return None,
    };
    let start = c.rfind(open)?;
    let unit = c[start + open.len_utf8()..c.len() - close.len_utf8()].trim();
    (!unit.is_empty()).then(|| unit.to_string())
}

impl ChannelCsv {
    /// The sample rate in Hz from the time column, refusing uneven sampling
    /// (a step more than 1 % off the mean step); also returns a warning when
    /// steps vary by more than 0.01 %.
    pub fn sample_rate_hz(&self) -> Result<(f64, Option<String>)> {
        let t = &self.time_s;
        let n = t.len();
        if n < 2 {
            return Err(AnalysisError::ChannelCsv {
                line: None,
                problem: format!("needs at least 2 samples for a sample rate, found {n}"),
            });
        }
        let mean_step = (t[n - 1] - t[0]) / (n - 1) as f64;
        let (worst, at) = (1..n)
            .map(|i| (((t[i] - t[i - 1]) - mean_step).abs() / mean_step, i))
            .fold(
                (0.0f64, 1usize),
                |best, x| if x.0 > best.0 { x } else { best },
            );
        let step = t[at] - t[at - 1];
        if worst > STEP_ERROR {
            return Err(AnalysisError::ChannelCsv {
                line: None,
                problem: format!(
                    "is not uniformly sampled: the step to line {} is {step} s against a mean step of {mean_step} s \
                     ({:.1} % off); resample it onto a uniform time base first",
                    self.lines[at],
                    worst * 100.0
                ),
            });
        }
        let warning = (worst > STEP_WARNING).then(|| {
            format!(
                "time steps vary by up to {:.3} % of the mean step {mean_step} s (line {}); filtered as uniform",
                worst * 100.0,
                self.lines[at]
            )
        });
        Ok((1.0 / mean_step, warning))
    }
}

impl ChannelCsv {
    /// The table again with `values` in place of the value column: the
    /// header and the time column as written, each value in the shortest
    /// form that reads back to the same `f64` (with an exponent for tiny and
    /// huge magnitudes, which keeps them short).
    pub fn with_values(&self, values: &[f64]) -> String {
        use std::fmt::Write as _;
        let mut out = String::with_capacity(self.values.len() * 32);
        if let Some(h) = &self.header {
            out.push_str(h);
            out.push('\n');
        }
        for (t, v) in self.time_text.iter().zip(values) {
            _ = if *v != 0.0 && (v.abs() < 1e-4 || v.abs() >= 1e15) {
                writeln!(out, "{t},{v:e}")
            } else {
                writeln!(out, "{t},{v}")
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_comments_and_blank_lines() {
        let c = parse("# a comment\ntime_s,accel_g\n\n0.0000,1\n0.0001, 2\n0.0002,3.5\n").unwrap();
        assert_eq!(c.header.as_deref(), Some("time_s,accel_g"));
        assert_eq!(c.time_text, vec!["0.0000", "0.0001", "0.0002"]);
        assert_eq!(c.values, vec![1.0, 2.0, 3.5]);
        assert_eq!(c.lines, vec![4, 5, 6]);
        let no_header = parse("0,1\n1,2\n2,3\n").unwrap();
        assert_eq!(no_header.header, None);
    }

    #[test]
    fn a_unit_in_the_header_is_read() {
        // What `sledctl log export` and `sledctl export` write.
        let c = parse("time_s,value [lbf]\n0,1\n0.0001,2\n0.0002,3\n").unwrap();
        assert_eq!(c.header.as_deref(), Some("time_s,value [lbf]"));
        assert_eq!(c.unit.as_deref(), Some("lbf"));
        assert_eq!(c.values, vec![1.0, 2.0, 3.0]);
        let c = parse("time [s],force (kN)\n0,1\n1,2\n2,3\n").unwrap();
        assert_eq!(c.unit.as_deref(), Some("kN"));
        assert_eq!(parse("t,v\n0,1\n1,2\n2,3\n").unwrap().unit, None);
        assert_eq!(header_unit("value []"), None);
        let e = parse("time [ms],value [lbf]\n0,1\n1,2\n2,3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("seconds"), "{e}");
        // A record's non-finite sample, exported as NaN, is named.
        let e = parse("time_s,value [g]\n0,1\n0.001,NaN\n0.002,3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("NaN"), "{e}");
    }

    #[test]
    fn bad_csv_names_the_line() {
        let e = parse("time_s,v\n0,1\n1,x\n").unwrap_err().to_string();
        assert!(e.starts_with("line 3:") && e.contains("'x'"), "{e}");
        let e = parse("0,1\n1,2,3\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("2 columns"), "{e}");
        let e = parse("0,1\n1,2\n1,3\n").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("does not follow"), "{e}");
        let e = parse("time_ms,v\n0,1\n").unwrap_err().to_string();
        assert!(e.contains("seconds"), "{e}");
        let e = parse("t,v\n0,1\n1,2\n").unwrap_err().to_string();
        assert!(e.contains("at least 3 samples, found 2"), "{e}");
    }

    #[test]
    fn rate_from_the_time_column_and_uneven_steps() {
        let c = parse("0,0\n0.0001,0\n0.0002,0\n0.0003,0\n").unwrap();
        let (rate, warning) = c.sample_rate_hz().unwrap();
        assert!((rate - 10_000.0).abs() < 1e-6 && warning.is_none());
        let uneven = parse("0,0\n0.0001,0\n0.00025,0\n0.0003,0\n").unwrap();
        let e = uneven.sample_rate_hz().unwrap_err().to_string();
        assert!(
            e.contains("not uniformly sampled") && e.contains("line 3"),
            "{e}"
        );
        let jitter = parse("0,0\n0.0001001,0\n0.0002,0\n0.0003,0\n").unwrap();
        let (_, warning) = jitter.sample_rate_hz().unwrap();
        assert!(warning.unwrap().contains("vary"));
    }

    #[test]
    fn output_repeats_the_header_and_time_column() {
        let c = parse("# a comment\ntime_s,accel_g\n\n0.0000,1\n0.0001, 2\n0.0002,3.5\n").unwrap();
        assert_eq!(
            c.with_values(&[9.0, 8.0, 7.25]),
            "time_s,accel_g\n0.0000,9\n0.0001,8\n0.0002,7.25\n"
        );
        let tiny = c.with_values(&[5.551115123125783e-17, -0.0, 1e20]);
        assert_eq!(
            tiny,
            "time_s,accel_g\n0.0000,5.551115123125783e-17\n0.0001,-0\n0.0002,1e20\n"
        );
        assert_eq!(
            "5.551115123125783e-17".parse::<f64>().unwrap(),
            5.551115123125783e-17
        );
        let c = parse("time_s,value [lbf]\n0,1\n0.0001,2\n0.0002,3\n").unwrap();
        assert_eq!(
            c.with_values(&[1.0, 2.0, 3.0]),
            "time_s,value [lbf]\n0,1\n0.0001,2\n0.0002,3\n"
        );
    }
}
