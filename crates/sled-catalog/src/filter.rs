//! What `log list` filters on: seat, pulse, first day, outcome, and
//! comparisons on peaks (`belt_load > 5000 lbf`), parsed here and compared in
//! SI by the store.

use crate::error::{CatalogError, Result};

/// A comparison on one peak: `[KIND:]CHANNEL OP VALUE UNIT`, e.g.
/// `belt_load > 5000 lbf` (KIND `measured` by default) or
/// `sim.lockstep:belt_load <= 22 kN`.
#[derive(Debug, Clone, PartialEq)]
pub struct PeakCondition {
    /// As written.
    pub text: String,
    /// The signal kind (`measured`, `sim.lockstep`, ...).
    pub kind: String,
    /// The channel.
    pub channel: String,
    /// `>`, `>=`, `<`, `<=`, `=` or `!=`.
    pub op: &'static str,
    /// The value compared with, SI.
    pub value_si: f64,
    /// Whether the comparison is on the magnitude (`|belt_load| > …`).
    pub magnitude: bool,
    /// The value's dimension (must be the peak's).
    pub dimension: sled_units::Dimension,
}

/// What `log list` selects.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Filter {
    pub seat: Option<String>,
    pub pulse: Option<String>,
    /// The first day, `YYYY-MM-DD`.
    pub since: Option<String>,
    pub outcome: Option<String>,
    pub peaks: Vec<PeakCondition>,
}

impl Filter {
    /// Sets `since` from `YYYY-MM-DD`, checked.
    pub fn since(mut self, date: &str) -> Result<Filter> {
        let d = date.trim();
        let ok = d.len() == 10
            && d.chars().enumerate().all(|(i, c)| {
                if i == 4 || i == 7 {
                    c == '-'
                } else {
                    c.is_ascii_digit()
                }
            })
            && (1..=12).contains(&d[5..7].parse::<u32>().unwrap_or(0))
            && (1..=31).contains(&d[8..10].parse::<u32>().unwrap_or(0));
        if !ok {
            return Err(CatalogError::BadDate(date.to_string()));
        }
        self.since = Some(d.to_string());
        Ok(self)
    }
}

const OPS: [&str; 6] = [">=", "<=", "!=", ">", "<", "="];

/// Parses one `--where` condition. The value must have the dimension of the
/// peak (checked by the store against the peak's unit).
pub fn parse_condition(text: &str) -> Result<PeakCondition> {
    let bad = |why: &str| CatalogError::BadCondition {
        text: text.to_string(),
        why: why.to_string(),
    };
    let (at, op) = OPS
        .iter()
        .filter_map(|op| text.find(op).map(|i| (i, *op)))
        .min_by_key(|(i, op)| (*i, std::cmp::Reverse(op.len())))
        .ok_or_else(|| bad("expected `PEAK OP VALUE UNIT`, e.g. `belt_load > 5000 lbf` (OP one of >, >=, <, <=, =, !=)"))?;
    let lhs = text[..at].trim();
    let rhs = text[at + op.len()..].trim();
    let (magnitude, lhs) = match lhs.strip_prefix('|').and_then(|l| l.strip_suffix('|')) {
        Some(inner) => (true, inner.trim()),
        None => (false, lhs),
    };
    let (kind, channel) = match lhs.split_once(':') {
        Some((k, c)) => (k.trim(), c.trim()),
        None => ("measured", lhs),
    };
    let word = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' || c == '/')
    };
    if !word(channel) || !word(kind) {
        return Err(bad(
            "expected a peak name before the comparison, e.g. `belt_load` or `sim.lockstep:belt_load`",
        ));
    }
    if rhs.is_empty() {
        return Err(bad(
            "expected a value with its unit after the comparison, e.g. `5000 lbf`",
        ));
    }
    let q = sled_units::Quantity::parse(rhs).map_err(|e| bad(&format!("`{rhs}`: {e}")))?;
    if !q.value_si().is_finite() {
        return Err(bad("the value is not a finite number"));
    }
    Ok(PeakCondition {
        text: text.to_string(),
        kind: kind.to_string(),
        channel: channel.to_string(),
        op,
        value_si: q.value_si(),
        magnitude,
        dimension: q.dimension(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_parse_with_units() {
        let c = parse_condition("belt_load > 5000 lbf").unwrap();
        assert_eq!(
            (c.kind.as_str(), c.channel.as_str(), c.op),
            ("measured", "belt_load", ">")
        );
        assert!((c.value_si - 5000.0 * 4.448_221_615_260_5).abs() < 1e-6);
        let c = parse_condition("sim.lockstep:belt_load<=22 kN").unwrap();
        assert_eq!(
            (c.kind.as_str(), c.op, c.value_si),
            ("sim.lockstep", "<=", 22_000.0)
        );
        let c = parse_condition("|pelvis_accel_x| >= 20 g").unwrap();
        assert!(c.magnitude && c.op == ">=");
    }

    #[test]
    fn bad_conditions_say_why() {
        for (text, want) in [
            ("belt_load 5000 lbf", "expected `PEAK OP VALUE UNIT`"),
            ("> 5000 lbf", "expected a peak name"),
            ("belt_load >", "expected a value with its unit"),
            ("belt_load > 5000 furlongs", "`5000 furlongs`"),
        ] {
            let e = parse_condition(text).unwrap_err().to_string();
            assert!(e.contains(want) && e.starts_with("--where"), "{text}: {e}");
        }
        assert!(Filter::default().since("2026-13-01").is_err());
        assert!(Filter::default().since("2026-01-01").is_ok());
    }
}
