//! `sledctl filter --cfc CLASS IN.csv [--out OUT.csv]`: SAE J211-1 /
//! ISO 6487 filtering of one channel in a `time_s,value` CSV, with the same
//! code (`sled_analysis::filter_cfc`) the reports use.
//!
//! The sample rate comes from the time column, which must be in seconds and
//! uniformly sampled (steps within 1 % of their mean; more than 0.01 % of
//! jitter is reported). A first line that is not two numbers is a header
//! and is copied to the output; a unit written after the value column's
//! name in brackets or parentheses (`time_s,value [lbf]`, what `sledctl log
//! export` and `sledctl export` write) is the channel's unit, reported with
//! `--json`. A time column with a unit must say seconds (`time_s`,
//! `time [s]`). Blank lines and lines starting with `#` are
//! skipped. The time column is copied as written; values are written in
//! full precision. Warnings (a sample rate low for the class, a shortened
//! padding, uneven steps) go to standard error. The table is read by
//! `sled_analysis::channel_csv` (in a library, where the fuzz target
//! `filter_csv` reaches it), and written again by `ChannelCsv::with_values`;
//! this module adds the file's name and writes.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, anyhow, bail};
use serde::Serialize;
use sled_analysis::cfc::{
    Cfc, Convention, EndTreatment, Extension, FilterOptions, FilterSummary, Filtered, PadLength,
    StartUp, filter_cfc,
};
use sled_analysis::channel_csv;

use super::common;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The channel frequency class: 60, 180, 600, 1000, or any positive number.
    #[arg(long, value_name = "CLASS")]
    cfc: f64,

    /// The input CSV: `time_s,value`, optionally with a header line.
    #[arg(value_name = "IN.csv")]
    input: PathBuf,

    /// Where to write the filtered CSV (default: standard output).
    #[arg(long, value_name = "OUT.csv")]
    out: Option<PathBuf>,

    /// How each end of the record is extended before filtering.
    #[arg(long, value_parser = common::named(&Extension::NAMES, |e| Some(e.help())), default_value = "odd")]
    padding: Extension,

    /// How far each end is extended: a duration (`10 ms`, `0.02 s`) or a
    /// number of samples (`100 samples`).
    #[arg(long, value_name = "LENGTH", default_value = "10 ms")]
    pad_length: String,

    /// How each pass of the recursion is started.
    #[arg(long, value_parser = common::named(&StartUp::NAMES, |s| Some(s.help())), default_value = "steady")]
    start: StartUp,

    /// The coefficient convention: J211-1's 2.0775·CFC or ISO 6487's 1.25·5/3·CFC.
    #[arg(long, value_parser = common::named(&Convention::NAMES, |_| None), default_value = "j211")]
    convention: Convention,

    /// ISO 6487's example algorithm as pyisomme implements it (ISO
    /// coefficients, odd reflection of max(10 ms, 100 samples), each pass
    /// started from the mean of ten samples); replaces --padding, --pad-length,
    /// --start and --convention.
    #[arg(long, conflicts_with_all = ["padding", "pad_length", "start", "convention"])]
    iso6487: bool,

    /// Warn when the filter's -3 dB point is further than this (in %) from the class's F_N.
    #[arg(long, value_name = "PERCENT", default_value_t = 3.0)]
    corner_tolerance_pct: f64,

    /// Print a JSON summary on standard output (needs --out).
    #[arg(long, requires = "out")]
    json: bool,
}

fn options(args: &Args) -> anyhow::Result<FilterOptions> {
    let pct = args.corner_tolerance_pct;
    if !(pct.is_finite() && pct >= 0.0) {
        bail!("--corner-tolerance-pct {pct}: expected a non-negative percentage");
    }
    let ends = EndTreatment {
        extension: args.padding,
        length: PadLength::parse(&args.pad_length).map_err(|e| anyhow!(e))?,
        start: args.start,
    };
    Ok(FilterOptions::chosen(
        args.iso6487,
        args.convention,
        ends,
        pct,
    ))
}

/// What `--json` prints: the files, the channel's unit and the filter's
/// summary.
#[derive(Debug, Serialize)]
struct Summary<'a> {
    input: &'a Path,
    output: &'a Path,
    /// The value column's unit, when its header gives one.
    unit: Option<&'a str>,
    #[serde(flatten)]
    filter: FilterSummary,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let name = args.input.display().to_string();
    let cfc = Cfc::new(args.cfc).with_context(|| format!("--cfc {}", args.cfc))?;
    let options = options(&args)?;
    let text =
        std::fs::read_to_string(&args.input).with_context(|| format!("cannot read {name}"))?;
    // The library's messages read after the file's name: "in.csv line 3: …".
    let channel = channel_csv::parse(&text).map_err(|e| anyhow!("{name} {e}"))?;
    let (rate_hz, jitter) = channel
        .sample_rate_hz()
        .map_err(|e| anyhow!("{name} {e}"))?;
    let filtered: Filtered = filter_cfc(&channel.values, rate_hz, cfc, &options)
        .with_context(|| format!("cannot filter {name} with {cfc}"))?;
    let mut warnings: Vec<String> = jitter.into_iter().map(|w| format!("{name}: {w}")).collect();
    warnings.extend(filtered.warnings.iter().map(ToString::to_string));
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let csv = channel.with_values(&filtered.values);
    match &args.out {
        None => common::print(&csv)?,
        Some(path) => {
            std::fs::write(path, csv)
                .with_context(|| format!("cannot write {}", path.display()))?;
            if args.json {
                let n = channel.values.len();
                let summary = Summary {
                    input: &args.input,
                    output: path,
                    unit: channel.unit.as_deref(),
                    filter: FilterSummary::of(n, rate_hz, cfc, &options, &filtered, warnings),
                };
                common::print(&(serde_json::to_string_pretty(&summary)? + "\n"))?;
            } else {
                eprintln!(
                    "filtered {} samples{} at {rate_hz:.6} Hz with {cfc} (-3 dB at {:.1} Hz, {} samples of padding each end) into {}",
                    channel.values.len(),
                    channel
                        .unit
                        .as_ref()
                        .map(|u| format!(" [{u}]"))
                        .unwrap_or_default(),
                    filtered.minus_3db_hz,
                    filtered.pad_samples,
                    path.display()
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
