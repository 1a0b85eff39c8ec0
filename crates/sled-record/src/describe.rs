//! A record for people: what `sledctl log info` and `log list` print (as
//! text and as JSON), a channel as CSV (`log export`), and the missing-sample
//! lines that `log info` and a shot's summary share, so both say the same
//! thing in the same words.
//!
//! Works on complete, aborted and truncated records alike (a crash leaves a
//! `<test-id>.mcap.partial` file, which is all the lab has of that shot).
//! Pure text: the caller prints.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::json;

use crate::shot::{self as layout, GapsMeta};
use crate::{Ending, Listing, Peak, Record, Result, Series, SignalKind};

/// What `log info --json` prints: the record's identity, how it ended, its
/// integrity, losses, channels, topics, metadata, attachments and summary.
pub fn info_json(rec: &Record) -> serde_json::Value {
    let spec = rec.spec();
    let integrity = rec.integrity();
    json!({
        "path": rec.path(),
        "test_id": spec.test_id,
        "rig": spec.rig,
        "pulse": spec.pulse,
        "seat": spec.seat,
        "software": spec.software,
        "started_utc": rec.metadata(crate::names::META_RECORD).and_then(|m| m.get("started_utc")),
        "time_origin_ns": spec.time_origin_ns,
        "ending": ending_json(rec.ending()),
        "integrity": integrity,
        "lost_messages": rec.lost_messages(),
        "losses": rec.losses(),
        "missing_samples": gaps_of(rec).unwrap_or(None),
        "channels": rec.signals(),
        "topics": rec.topics().iter().map(|t| json!({
            "topic": t.topic, "schema": t.schema, "kind": t.kind,
            "messages": t.messages, "first_s": t.first_s, "last_s": t.last_s,
        })).collect::<Vec<_>>(),
        "metadata": rec.metadata_records().iter().map(|(n, _)| n).collect::<Vec<_>>(),
        "attachments": rec.attachments().iter().map(|a| json!({
            "name": a.name, "media_type": a.media_type, "bytes": a.data.len(),
        })).collect::<Vec<_>>(),
        "summary": rec.summary(),
        "sensors": rec.metadata_as::<layout::SensorsMeta>(layout::META_SENSORS).ok().flatten(),
    })
}

/// The `sensors` lines of `log info`: each channel's sensor and calibration as the shot was
/// judged, and any override (nothing for a record written before sensors were kept).
pub fn sensors_lines(rec: &Record) -> String {
    let mut out = String::new();
    let Ok(Some(m)) = rec.metadata_as::<layout::SensorsMeta>(layout::META_SENSORS) else {
        return out;
    };
    let _ = writeln!(
        out,
        "\nsensors     calibrations judged on {} ({})",
        m.checked_on,
        if m.sensor_file.is_empty() {
            "no sensor file"
        } else {
            &m.sensor_file
        }
    );
    if !m.sensors.is_empty() {
        let _ = writeln!(
            out,
            "  {:20} {:10} {:12} {:10} {:10} {:9} certificate",
            "channel", "serial", "sensitivity", "calibrated", "due", "status"
        );
    }
    for s in &m.sensors {
        let _ = writeln!(
            out,
            "  {:20} {:10} {:12} {:10} {:10} {:9} {}",
            s.channel, s.serial, s.sensitivity, s.calibrated, s.due, s.status, s.certificate
        );
    }
    if let Some(r) = &m.override_reason {
        let _ = writeln!(out, "  calibration override: {r}");
    }
    for c in &m.unchecked_channels {
        let _ = writeln!(out, "  {c}: no sensor named, calibration not checked");
    }
    out
}

/// What `log info` prints: the same as [`info_json`], as tables for people.
pub fn info_text(rec: &Record) -> String {
    let spec = rec.spec();
    let integrity = rec.integrity();
    let mut out = String::new();
    let _ = writeln!(out, "record      {}", rec.path().display());
    let _ = writeln!(
        out,
        "test        {}   rig {}   pulse {}   seat {}",
        spec.test_id,
        or_dash(&spec.rig),
        or_dash(&spec.pulse),
        or_dash(&spec.seat)
    );
    if let Some(started) = rec
        .metadata(crate::names::META_RECORD)
        .and_then(|m| m.get("started_utc"))
    {
        let _ = writeln!(
            out,
            "started     {started}   software {}",
            or_dash(&spec.software)
        );
    }
    let _ = writeln!(out, "outcome     {}", rec.ending());
    let _ = writeln!(out, "file        {}", integrity.describe());
    if rec.losses().is_empty() {
        let _ = writeln!(out, "losses      none");
    } else {
        let _ = writeln!(
            out,
            "losses      {} messages lost to recorder queue overflow",
            rec.lost_messages()
        );
        for l in rec.losses() {
            let _ = writeln!(
                out,
                "            {} from '{}': {} (t = {:.4} s to {:.4} s)",
                l.topic, l.producer, l.lost, l.first_s, l.last_s
            );
        }
    }
    out.push_str(&gaps_info_lines(rec));
    out.push_str(&sensors_lines(rec));
    let signals = rec.signals();
    if !signals.is_empty() {
        let _ = writeln!(
            out,
            "\nchannels (engineering units; time in s from the time origin)"
        );
        let w = signals
            .iter()
            .map(|s| s.name.len())
            .max()
            .unwrap_or(4)
            .max(7);
        let wt = signals
            .iter()
            .map(|s| s.topic.len())
            .max()
            .unwrap_or(5)
            .max(5);
        let _ = writeln!(
            out,
            "  {:w$}  {:8}  {:14}  {:wt$}  {:>9}  {:>9}  {:>9}",
            "channel", "unit", "kind", "topic", "samples", "from", "to"
        );
        for s in &signals {
            let _ = writeln!(
                out,
                "  {:w$}  {:8}  {:14}  {:wt$}  {:>9}  {:>9}  {:>9}",
                s.name,
                s.unit,
                s.kind.name(),
                s.topic,
                s.messages,
                secs(s.first_s),
                secs(s.last_s)
            );
        }
    }
    let _ = writeln!(out, "\ntopics");
    let wt = rec
        .topics()
        .iter()
        .map(|t| t.topic.len())
        .max()
        .unwrap_or(5)
        .max(5);
    let ws = rec
        .topics()
        .iter()
        .map(|t| t.schema.len())
        .max()
        .unwrap_or(6)
        .max(6);
    let _ = writeln!(
        out,
        "  {:wt$}  {:ws$}  {:>9}  {:>9}  {:>9}",
        "topic", "schema", "messages", "from", "to"
    );
    for t in rec.topics() {
        let _ = writeln!(
            out,
            "  {:wt$}  {:ws$}  {:>9}  {:>9}  {:>9}",
            t.topic,
            t.schema,
            t.messages,
            secs(t.first_s),
            secs(t.last_s)
        );
    }
    let names: Vec<&str> = rec
        .metadata_records()
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    let _ = writeln!(
        out,
        "\nmetadata    {}",
        if names.is_empty() {
            "-".into()
        } else {
            names.join(", ")
        }
    );
    if rec.attachments().is_empty() {
        let _ = writeln!(out, "attachments -");
    } else {
        for (k, a) in rec.attachments().iter().enumerate() {
            let _ = writeln!(
                out,
                "{}{} ({}, {} bytes)",
                if k == 0 {
                    "attachments "
                } else {
                    "            "
                },
                a.name,
                a.media_type,
                a.data.len()
            );
        }
    }
    if let Some(summary) = rec.summary().filter(|s| !s.peaks.is_empty()) {
        let _ = writeln!(out, "peaks");
        for p in &summary.peaks {
            let _ = writeln!(
                out,
                "  {:14} {} at {:.4} s",
                p.kind.name(),
                peak_text(p),
                p.time_s
            );
        }
    }
    out
}

/// What `log list --json` prints: one object per record, or why it is not listed.
pub fn list_json(entries: &[Result<Listing>]) -> Vec<serde_json::Value> {
    entries
        .iter()
        .map(|e| match e {
            Ok(l) => {
                let mut v = serde_json::to_value(l).unwrap_or_default();
                if let Some(obj) = v.as_object_mut() {
                    obj.insert("ending".into(), ending_json(&l.ending));
                }
                v
            }
            Err(err) => json!({"error": err.to_string()}),
        })
        .collect()
}

/// What `log list` prints: one line per recorded test in `dir`, then the
/// files that could not be listed and why.
pub fn list_text(dir: &Path, entries: &[Result<Listing>]) -> String {
    let ok: Vec<&Listing> = entries.iter().filter_map(|e| e.as_ref().ok()).collect();
    let mut out = String::new();
    if ok.is_empty() {
        _ = writeln!(out, "no recorded tests in {}", dir.display());
    } else {
        let rows: Vec<[String; 6]> = ok
            .iter()
            .map(|l| {
                [
                    l.test_id.clone(),
                    l.started_utc
                        .get(..19)
                        .map(|d| d.replace('T', " "))
                        .unwrap_or_else(|| "-".into()),
                    or_dash(&l.pulse).to_string(),
                    or_dash(&l.seat).to_string(),
                    outcome_cell(l),
                    peaks_cell(l),
                ]
            })
            .collect();
        let head = ["TEST", "STARTED (UTC)", "PULSE", "SEAT", "OUTCOME", "PEAKS"];
        let mut width = head.map(str::len);
        for r in &rows {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.chars().count());
            }
        }
        let line = |cells: [&str; 6]| {
            let mut s = String::new();
            for (k, c) in cells.iter().enumerate() {
                if k == 5 {
                    s.push_str(c);
                } else {
                    let _ = write!(s, "{c:w$}  ", w = width[k]);
                }
            }
            s
        };
        _ = writeln!(out, "{}", line(head));
        for r in &rows {
            _ = writeln!(out, "{}", line([&r[0], &r[1], &r[2], &r[3], &r[4], &r[5]]));
        }
    }
    for e in entries.iter().filter_map(|e| e.as_ref().err()) {
        _ = writeln!(out, "not listed: {e}");
    }
    out
}

/// One channel as `log export` writes it: `time_s,value [unit]`, a
/// non-finite value as `NaN`.
pub fn series_csv(series: &Series) -> String {
    let mut text = String::with_capacity(series.values.len() * 24 + 32);
    let _ = writeln!(text, "time_s,value [{}]", series.unit);
    for (t, v) in series.time_s.iter().zip(&series.values) {
        if v.is_finite() {
            let _ = writeln!(text, "{t},{v}");
        } else {
            let _ = writeln!(text, "{t},NaN");
        }
    }
    text
}

fn secs(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |s| format!("{s:.4}"))
}

/// `v` with 4 significant digits, no exponent for everyday magnitudes.
fn sig4(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 9) as usize;
    format!("{v:.digits$}")
}

fn peak_text(p: &Peak) -> String {
    format!("{} {} {}", p.channel, sig4(p.value), p.unit)
}

fn ending_json(e: &Ending) -> serde_json::Value {
    match e {
        Ending::Completed => json!({"outcome": "completed", "reason": null}),
        Ending::Aborted { reason } => json!({"outcome": "aborted", "reason": reason}),
        Ending::Truncated => json!({"outcome": "truncated", "reason": null}),
    }
}

fn or_dash(s: &str) -> &str {
    if s.is_empty() { "-" } else { s }
}

fn outcome_cell(l: &Listing) -> String {
    let mut s = l.ending.to_string();
    if let Some(n) = l.lost_messages.filter(|n| *n > 0) {
        let _ = write!(s, " ({n} lost)");
    }
    s
}

fn peaks_cell(l: &Listing) -> String {
    let measured: Vec<String> = l
        .peaks
        .iter()
        .filter(|p| p.kind == SignalKind::Measured)
        .take(3)
        .map(peak_text)
        .collect();
    if measured.is_empty() {
        "-".into()
    } else {
        measured.join(", ")
    }
}

// ---------------------------------------------------------------- missing samples

/// The record's counts: `Ok(None)` for a record written before they were
/// kept, `Err` for a metadata record that does not read.
pub fn gaps_of(rec: &Record) -> Result<Option<GapsMeta>, String> {
    rec.metadata_as::<GapsMeta>(layout::META_GAPS)
        .map_err(|e| e.to_string())
}

/// `missing     ...` lines for `log info` (the label column is 12 wide).
pub fn gaps_info_lines(rec: &Record) -> String {
    match gaps_of(rec) {
        Ok(Some(g)) => gaps_lines(&g, "missing     "),
        Ok(None) => format!(
            "missing     not counted (no {} in this record: written before samples were counted)\n",
            layout::META_GAPS
        ),
        Err(e) => format!("missing     unreadable ({e})\n"),
    }
}

/// The counts, the first line after `label`, the others indented as far.
pub fn gaps_lines(g: &GapsMeta, label: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_writes_non_finite_values_as_nan() {
        let series = Series {
            name: "belt_load".into(),
            unit: "lbf".into(),
            kind: SignalKind::Measured,
            topic: "/measured/loads".into(),
            time_s: vec![0.0, 0.5, 1.0],
            values: vec![1.5, f64::INFINITY, -2.0],
        };
        assert_eq!(
            series_csv(&series),
            "time_s,value [lbf]\n0,1.5\n0.5,NaN\n1,-2\n"
        );
    }

    #[test]
    fn values_keep_four_significant_digits() {
        assert_eq!(sig4(1234.5678), "1235");
        assert_eq!(sig4(12.345678), "12.35");
        assert_eq!(sig4(0.012345678), "0.01235");
        assert_eq!(sig4(0.0), "0");
        assert_eq!(sig4(f64::NAN), "NaN");
    }

    #[test]
    fn an_empty_directory_says_so_and_names_what_was_not_listed() {
        let not_listed = crate::RecordError::Limit {
            what: "topics",
            max: 3,
        };
        let text = list_text(Path::new("logs"), &[Err(not_listed)]);
        assert_eq!(
            text,
            "no recorded tests in logs\nnot listed: too many topics: at most 3\n"
        );
    }

    #[test]
    fn gaps_lines_indent_under_their_label() {
        let empty = GapsMeta::default();
        assert_eq!(
            gaps_lines(&empty, "  missing: "),
            "  missing: 0 samples missing in 0 of 0 channels (counted by the host per node stream)\n"
        );
    }
}
