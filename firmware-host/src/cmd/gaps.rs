//! Missing samples for people: the lines `sledctl log info` and the run's
//! summary print from a record's `sledctl.gaps` ([`GapsMeta`]), so both say
//! the same thing in the same words.

use std::fmt::Write as _;

use sled_record::Record;
use sled_record::shot::{self as layout, GapsMeta};

/// The record's counts: `Ok(None)` for a record written before they were
/// kept, `Err` for a metadata record that does not read.
pub fn of_record(rec: &Record) -> Result<Option<GapsMeta>, String> {
    rec.metadata_as::<GapsMeta>(layout::META_GAPS)
        .map_err(|e| e.to_string())
}

/// `missing     ...` lines for `log info` (the label column is 12 wide).
pub fn info_lines(rec: &Record) -> String {
    match of_record(rec) {
        Ok(Some(g)) => lines(&g, "missing     "),
        Ok(None) => format!(
            "missing     not counted (no {} in this record: written before samples were counted)\n",
            layout::META_GAPS
        ),
        Err(e) => format!("missing     unreadable ({e})\n"),
    }
}

/// The counts, the first line after `label`, the others indented as far.
pub fn lines(g: &GapsMeta, label: &str) -> String {
    let mut o = String::new();
    let pad = " ".repeat(label.chars().count());
    let total = g.total_missing();
    let _ = writeln!(
        o,
        "{label}{} samples missing in {} of {} channels (counted by the host per node stream)",
        total,
        g.channels.iter().filter(|c| c.missing_samples > 0).count(),
        g.channels.len()
    );
    for s in &g.streams {
        let names: Vec<&str> = g
            .channels
            .iter()
            .filter(|c| c.node == s.node)
            .map(|c| c.channel.as_str())
            .collect();
        let over = g
            .channels
            .iter()
            .any(|c| c.node == s.node && c.over_limit());
        let limit = g
            .channels
            .iter()
            .find(|c| c.node == s.node)
            .map_or_else(|| "-".to_string(), |c| format!("{} %", c.limit_pct));
        let pct = if s.expected() == 0 {
            0.0
        } else {
            s.missing() as f64 * 100.0 / s.expected() as f64
        };
        let mut detail = Vec::new();
        for (n, what) in [
            (s.missing_by_sequence, "by counter"),
            (s.missing_by_time, "by node time"),
            (s.missing_at_restart, "across a restart"),
            (s.dropped_by_recorder, "dropped by the recorder"),
        ] {
            if n > 0 {
                detail.push(format!("{n} {what}"));
            }
        }
        for (n, what) in [
            (s.duplicates, "duplicate blocks"),
            (s.reordered, "reordered blocks"),
            (s.restarts, "restarts"),
            (s.clock_jumps, "clock jumps"),
        ] {
            if n > 0 {
                detail.push(format!("{n} {what}"));
            }
        }
        let _ = writeln!(
            o,
            "{pad}{:10} {} of {} samples ({pct:.2} %, limit {limit} for {} channels){}{}: {}",
            s.node,
            s.missing(),
            s.expected(),
            s.class,
            if over { " OVER" } else { "" },
            if detail.is_empty() {
                String::new()
            } else {
                format!(" [{}]", detail.join(", "))
            },
            if names.is_empty() {
                "no recorded channel".to_string()
            } else {
                names.join(", ")
            }
        );
    }
    if let Some(why) = g.invalid() {
        let _ = writeln!(o, "{pad}{why}: not valid for acceptance or scoring");
    }
    o
}
