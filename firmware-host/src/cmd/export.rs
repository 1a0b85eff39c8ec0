//! `sledctl export LOG --format csv|iso-mme --out DIR`: a recorded shot as
//! one CSV per channel (`time_s,value [unit]`), or as an ISO/TS 13499
//! (ISO-MME) data-exchange folder of the measured channels that have ISO-MME
//! codes (from the rig config's `iso_mme`, kept in the record).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use sled_analysis::cfc::FilterOptions;
use sled_report::Shot;
use sled_report::export::{TimeZero, export_csv, export_iso_mme};

use crate::cmd::common::{self, print};

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Format {
    /// One `time_s,value [unit]` CSV per channel, as recorded.
    Csv,
    /// An ISO/TS 13499 (ISO-MME) folder: `.mme`, `.chn` and one file per channel.
    IsoMme,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The record (`logs/<test-id>.mcap`, or a `.mcap.partial` left by a crash).
    pub log: PathBuf,
    #[arg(long, value_enum)]
    pub format: Format,
    /// The directory to write into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// ISO-MME only: where time zero is.
    #[arg(long, value_parser = common::named(&TimeZero::NAMES, |z| Some(z.help())), default_value = "fire")]
    pub time_zero: TimeZero,
    /// Print one JSON object describing what was written.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let shot = Shot::open(&args.log).with_context(|| format!("reading {}", args.log.display()))?;
    let summary = match args.format {
        Format::Csv => export_csv(&shot, &args.out),
        Format::IsoMme => {
            export_iso_mme(&shot, &args.out, &FilterOptions::default(), args.time_zero)
        }
    }
    .with_context(|| format!("exporting {}", args.log.display()))?;
    if args.json {
        print(&format!("{}\n", serde_json::to_string_pretty(&summary)?))?;
        return Ok(ExitCode::SUCCESS);
    }
    print(&summary.text(&shot.spec.test_id))?;
    Ok(ExitCode::SUCCESS)
}
