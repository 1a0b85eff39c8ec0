//! `sledctl report LOG [--out DIR] [--json]`: the report of a recorded shot —
//! Figures 9–13 of TR 67-17 for this test, every other measured channel and
//! the design variables as SVG and PNG, and one self-contained HTML page
//! with the peaks, ISO/TS 18571 scores against the prediction and the
//! lockstep simulation, pulse acceptance, HIC, limits, the Chapter 4
//! head-velocity check, and how the test ended.
//!
//! Works on complete, aborted and truncated records (a `.mcap.partial`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use sled_report::{CushionChoice, ReportOptions};

use crate::cmd::common::{outln, print};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The record (`logs/<test-id>.mcap`, or a `.mcap.partial` left by a crash).
    pub log: PathBuf,
    /// Where to write the report (default: `<log dir>/<test-id>-report/`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object (the report's numbers and the files written).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub options: AnalysisArgs,
}

/// How the report is computed (shared with `sledctl replay`).
#[derive(Debug, Clone, clap::Args)]
pub struct AnalysisArgs {
    /// The seat-back cushion's foam for the head-velocity check: Table VII foam 1 to 5.
    #[arg(long, value_name = "N", default_value_t = 3,
          value_parser = clap::value_parser!(u32).range(1..=5))]
    pub cushion_foam: u32,
    /// The cushion's thickness (`6 in`, `150 mm`).
    #[arg(long, value_name = "LENGTH", default_value = "6 in")]
    pub cushion_thickness: String,
    /// The head-mass parameter k of the head-velocity check (the report uses 1.0 to 2.0).
    #[arg(long, value_name = "K", default_value_t = 1.5)]
    pub head_k: f64,
    /// Time zero: the first crossing of this level on the filtered sled acceleration.
    #[arg(long, value_name = "ACCEL", default_value = "0.5 g")]
    pub onset: String,
    /// The evaluation interval ends this long after the measured pulse.
    #[arg(long, value_name = "TIME", default_value = "100 ms")]
    pub after_pulse: String,
}

impl AnalysisArgs {
    pub fn options(&self) -> anyhow::Result<ReportOptions> {
        let quantity = |flag: &str, text: &str, unit: &str| {
            sled_units::parse_in(text, unit)
                .with_context(|| {
                    format!("--{flag} {text:?}: expected a value with a unit, e.g. {unit}")
                })
                .and_then(|v| {
                    if v.is_finite() && v > 0.0 {
                        Ok(v)
                    } else {
                        anyhow::bail!("--{flag} {text:?}: must be greater than zero")
                    }
                })
        };
        if !(self.head_k.is_finite() && self.head_k > 0.0) {
            anyhow::bail!("--head-k {}: must be a positive number", self.head_k);
        }
        Ok(ReportOptions {
            onset_g: quantity("onset", &self.onset, "g")?,
            after_pulse_s: quantity("after-pulse", &self.after_pulse, "s")?,
            cushion: CushionChoice {
                foam: self.cushion_foam,
                thickness_in: quantity("cushion-thickness", &self.cushion_thickness, "in")?,
                head_k: self.head_k,
            },
            ..ReportOptions::default()
        })
    }
}

/// The JSON object: the report's numbers plus the files written.
pub fn json(
    report: &sled_report::Report,
    written: &sled_report::Written,
) -> anyhow::Result<serde_json::Value> {
    let mut v = serde_json::to_value(report)?;
    v["files"] = serde_json::to_value(written)?;
    Ok(v)
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let options = args.options.options()?;
    let (report, written) = sled_report::report_file(&args.log, args.out.as_deref(), &options)
        .with_context(|| format!("report of {}", args.log.display()))?;
    if args.json {
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&json(&report, &written)?)?
        ))?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut out = report.summary_text();
    outln!(
        out,
        "wrote {} figures (SVG and PNG) in {}",
        written.figures.len(),
        display(&written.dir.join("figures"))
    );
    outln!(out, "report: {}", display(&written.html));
    print(&out)?;
    Ok(ExitCode::SUCCESS)
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
