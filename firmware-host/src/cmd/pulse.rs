//! `sledctl pulse list|show`: the pulse catalog — Figure 17, the Figure 3
//! families, the regulatory pulses and a lab's own — with each pulse's peak,
//! duration, rise time, ΔV and where its values come from.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use sled_pulse::{Pulse, PulseSummary, text};

use super::common;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
    /// A directory of the lab's own pulse files (*.toml), added to the catalog.
    #[arg(long, global = true, env = "SLEDCTL_PULSES", value_name = "DIR")]
    pulses: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Every pulse of the catalog, with its numbers.
    List {
        /// Print one JSON array of pulse objects.
        #[arg(long)]
        json: bool,
    },
    /// One pulse: shape, numbers, provenance, acceptance rule.
    Show {
        /// Catalog id (`fig17:3`, `fig3:LL2(ACC1=16,T1=0.02)`,
        /// `far25.562:test2`) or a path to a .csv or .toml pulse file.
        id: String,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Write the sampled pulse (time_s, accel_g) to this CSV file (`-`: stdout).
        #[arg(long, value_name = "FILE")]
        csv: Option<PathBuf>,
        /// Sample rate of the CSV, Hz.
        #[arg(long, default_value = "1000", value_name = "HZ", value_parser = sled_units::parse_rate_hz)]
        rate: f64,
    },
}

pub fn run(args: Args) -> Result<ExitCode> {
    let catalog = common::catalog(args.pulses.as_deref())?;
    match args.command {
        Command::List { json } => {
            let mut all: Vec<Pulse> = catalog.pulses().to_vec();
            all.extend(catalog.fig3_pulses());
            let summaries: Vec<PulseSummary> = all.iter().map(Pulse::summary).collect();
            if json {
                common::print(&(serde_json::to_string_pretty(&summaries)? + "\n"))?;
            } else {
                common::print(&text::list_text(&summaries))?;
            }
        }
        Command::Show {
            id,
            json,
            csv,
            rate,
        } => {
            if !(rate.is_finite() && rate > 0.0) {
                bail!("--rate must be a positive number of Hz, got {rate}");
            }
            let pulse = common::pulse(&id, &catalog)?;
            let summary = pulse.summary();
            if let Some(path) = &csv {
                let series = pulse.shape.sample(rate)?;
                common::write_out(path, &series.to_csv())?;
            }
            let to_stdout_csv = csv.as_deref() == Some(std::path::Path::new("-"));
            if json {
                common::print(&(serde_json::to_string_pretty(&summary)? + "\n"))?;
            } else if !to_stdout_csv {
                common::print(&text::show_text(&summary))?;
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
