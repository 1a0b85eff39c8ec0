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
    Cfc, Convention, EndTreatment, Extension, FilterOptions, Filtered, PadLength, StartUp,
    filter_cfc,
};
use sled_analysis::channel_csv;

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
    #[arg(long, value_enum, default_value_t = PaddingArg::Odd)]
    padding: PaddingArg,

    /// How far each end is extended: a duration (`10 ms`, `0.02 s`) or a
    /// number of samples (`100 samples`).
    #[arg(long, value_name = "LENGTH", default_value = "10 ms")]
    pad_length: String,

    /// How each pass of the recursion is started.
    #[arg(long, value_enum, default_value_t = StartArg::Steady)]
    start: StartArg,

    /// The coefficient convention: J211-1's 2.0775·CFC or ISO 6487's 1.25·5/3·CFC.
    #[arg(long, value_enum, default_value_t = ConventionArg::J211)]
    convention: ConventionArg,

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

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum PaddingArg {
    /// Odd (point) reflection about the end sample: keeps value and slope.
    Odd,
    /// Mirror reflection.
    Even,
    /// The end sample held.
    Constant,
    /// No extension.
    None,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum StartArg {
    /// In the steady state of the first sample (scipy's filtfilt).
    Steady,
    /// From zero state.
    Rest,
    /// First two outputs at the mean of the first ten inputs (ISO 6487 example).
    MeanOfTen,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ConventionArg {
    J211,
    Iso6487,
}

fn options(args: &Args) -> anyhow::Result<FilterOptions> {
    let corner_tolerance = args.corner_tolerance_pct / 100.0;
    if !(corner_tolerance.is_finite() && corner_tolerance >= 0.0) {
        bail!(
            "--corner-tolerance-pct {}: expected a non-negative percentage",
            args.corner_tolerance_pct
        );
    }
    if args.iso6487 {
        return Ok(FilterOptions {
            convention: Convention::Iso6487,
            ends: EndTreatment::iso6487_annex_a(),
            corner_tolerance,
        });
    }
    let extension = match args.padding {
        PaddingArg::Odd => Extension::Odd,
        PaddingArg::Even => Extension::Even,
        PaddingArg::Constant => Extension::Constant,
        PaddingArg::None => Extension::None,
    };
    let start = match args.start {
        StartArg::Steady => StartUp::SteadyState,
        StartArg::Rest => StartUp::Rest,
        StartArg::MeanOfTen => StartUp::MeanOfFirstTen,
    };
    let convention = match args.convention {
        ConventionArg::J211 => Convention::SaeJ211,
        ConventionArg::Iso6487 => Convention::Iso6487,
    };
    Ok(FilterOptions {
        convention,
        ends: EndTreatment {
            extension,
            length: PadLength::parse(&args.pad_length).map_err(|e| anyhow!(e))?,
            start,
        },
        corner_tolerance,
    })
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
struct Summary<'a> {
    input: &'a Path,
    output: &'a Path,
    /// The value column's unit, when its header gives one.
    unit: Option<&'a str>,
    samples: usize,
    sample_rate_hz: f64,
    cfc: f64,
    convention: Convention,
    ends: EndTreatment,
    pad_samples: usize,
    design_frequency_hz: f64,
    minus_3db_hz: f64,
    warnings: Vec<String>,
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
        None => super::common::print(&csv)?,
        Some(path) => {
            std::fs::write(path, csv)
                .with_context(|| format!("cannot write {}", path.display()))?;
            if args.json {
                let summary = Summary {
                    input: &args.input,
                    output: path,
                    unit: channel.unit.as_deref(),
                    samples: channel.values.len(),
                    sample_rate_hz: rate_hz,
                    cfc: cfc.class(),
                    convention: options.convention,
                    ends: options.ends,
                    pad_samples: filtered.pad_samples,
                    design_frequency_hz: filtered.design.design_frequency_hz(),
                    minus_3db_hz: filtered.minus_3db_hz,
                    warnings,
                };
                super::common::print(&(serde_json::to_string_pretty(&summary)? + "\n"))?;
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
