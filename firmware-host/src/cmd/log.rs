//! `sledctl log info|list|export`: the recorded tests, one record's contents, a channel to CSV.
//! What is printed is `sled_record::describe`'s; here are the arguments and the files.
//!
//! Works on complete, aborted and truncated records alike (a crash leaves a
//! `<test-id>.mcap.partial` file, which is all the lab has of that shot).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use sled_record::{Record, describe};

use super::common;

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

fn info(path: &Path, as_json: bool) -> anyhow::Result<ExitCode> {
    let rec = Record::open(path)?;
    if as_json {
        let doc = describe::info_json(&rec);
        common::print(&(serde_json::to_string_pretty(&doc)? + "\n"))?;
    } else {
        common::print(&describe::info_text(&rec))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn list(dir: &Path, as_json: bool) -> anyhow::Result<ExitCode> {
    let entries = sled_record::list_dir(dir)?;
    if as_json {
        let doc = describe::list_json(&entries);
        common::print(&(serde_json::to_string_pretty(&doc)? + "\n"))?;
    } else {
        common::print(&describe::list_text(dir, &entries))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn export(path: &Path, channel: &str, csv: &Path) -> anyhow::Result<ExitCode> {
    let rec = Record::open(path)?;
    let series = rec.series(channel)?;
    let text = describe::series_csv(&series);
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
