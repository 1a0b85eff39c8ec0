//! `sledctl log info|list|export`: the recorded tests, one record's contents, a channel to CSV.
//!
//! Works on complete, aborted and truncated records alike (a crash leaves a
//! `<test-id>.mcap.partial` file, which is all the lab has of that shot).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use serde_json::json;
use sled_record::{Ending, Listing, Peak, Record, SignalKind};

use super::common::{self, outln};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// What one record holds: the test, how it ended, its channels with message counts and
    /// time ranges, and anything lost.
    Info {
        /// The record (`logs/<test-id>.mcap`, or a `.mcap.partial` left by a crash).
        log: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// One line per recorded test: id, date, pulse, seat, outcome, peak values.
    List {
        /// The directory of records.
        #[arg(default_value = "logs")]
        dir: PathBuf,
        /// Print one JSON array instead of text.
        #[arg(long)]
        json: bool,
    },
    /// One channel as CSV: `time_s,value [unit]`, time in s from the record's time origin.
    Export {
        /// The record.
        log: PathBuf,
        /// The channel: its name (`belt_load`) or `<topic>.<field>`
        /// (`/sim/lockstep/loads.belt_load`); see `sledctl log info`.
        #[arg(long)]
        channel: String,
        /// Where to write the CSV (`-` for standard output).
        #[arg(long)]
        csv: PathBuf,
    },
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    match args.command {
        Command::Info { log, json } => info(&log, json),
        Command::List { dir, json } => list(&dir, json),
        Command::Export { log, channel, csv } => export(&log, &channel, &csv),
    }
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

fn info(path: &Path, as_json: bool) -> anyhow::Result<ExitCode> {
    let rec = Record::open(path)?;
    let spec = rec.spec();
    let integrity = rec.integrity();
    if as_json {
        let doc = json!({
            "path": rec.path(),
            "test_id": spec.test_id,
            "rig": spec.rig,
            "pulse": spec.pulse,
            "seat": spec.seat,
            "software": spec.software,
            "started_utc": rec.metadata(sled_record::names::META_RECORD).and_then(|m| m.get("started_utc")),
            "time_origin_ns": spec.time_origin_ns,
            "ending": ending_json(rec.ending()),
            "integrity": integrity,
            "lost_messages": rec.lost_messages(),
            "losses": rec.losses(),
            "missing_samples": super::gaps::of_record(&rec).unwrap_or(None),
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
        });
        common::print(&(serde_json::to_string_pretty(&doc)? + "\n"))?;
        return Ok(ExitCode::SUCCESS);
    }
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
        .metadata(sled_record::names::META_RECORD)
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
    out.push_str(&super::gaps::info_lines(&rec));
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
            "channel", "unit", "kind", "topic", "messages", "from", "to"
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
    common::print(&out)?;
    Ok(ExitCode::SUCCESS)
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

fn list(dir: &Path, as_json: bool) -> anyhow::Result<ExitCode> {
    let entries = sled_record::list_dir(dir)?;
    if as_json {
        let doc: Vec<serde_json::Value> = entries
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
            .collect();
        common::print(&(serde_json::to_string_pretty(&doc)? + "\n"))?;
        return Ok(ExitCode::SUCCESS);
    }
    let ok: Vec<&Listing> = entries.iter().filter_map(|e| e.as_ref().ok()).collect();
    let mut out = String::new();
    if ok.is_empty() {
        outln!(out, "no recorded tests in {}", dir.display());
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
        outln!(out, "{}", line(head));
        for r in &rows {
            outln!(out, "{}", line([&r[0], &r[1], &r[2], &r[3], &r[4], &r[5]]));
        }
    }
    for e in entries.iter().filter_map(|e| e.as_ref().err()) {
        outln!(out, "not listed: {e}");
    }
    common::print(&out)?;
    Ok(ExitCode::SUCCESS)
}

fn export(path: &Path, channel: &str, csv: &Path) -> anyhow::Result<ExitCode> {
    let rec = Record::open(path)?;
    let series = rec.series(channel)?;
    let mut text = String::with_capacity(series.values.len() * 24 + 32);
    let _ = writeln!(text, "time_s,value [{}]", series.unit);
    for (t, v) in series.time_s.iter().zip(&series.values) {
        if v.is_finite() {
            let _ = writeln!(text, "{t},{v}");
        } else {
            let _ = writeln!(text, "{t},NaN");
        }
    }
    if csv.as_os_str() == "-" {
        common::print(&text).context("writing the CSV to standard output")?;
    } else {
        std::fs::write(csv, &text).with_context(|| format!("writing {}", csv.display()))?;
        eprintln!(
            "wrote {} samples of {} [{}] ({}) to {}",
            series.values.len(),
            series.name,
            series.unit,
            series.topic,
            csv.display()
        );
    }
    if !rec.integrity().is_whole() {
        eprintln!("note: {}", rec.integrity().describe());
    }
    Ok(ExitCode::SUCCESS)
}
