//! `sledctl sim`: one run of the report's seat–passenger simulator
//! (Chapter 1) on a pulse, a seat preset and a scenario — the peaks of the
//! Chapter 2 design variables with their times, as a table or one JSON
//! document, the time series as CSV and plots.
//!
//! The set-up, the run and the JSON document are `sled_study::sim`; here
//! are the arguments and the printing. Also the arguments `sledctl sweep`
//! and `sledctl study` share (seat routine, integrator, image format).
//!
//! A collapsed seat ("seat failed": the front legs reached YPPSC) is a
//! result, not an error: it is said clearly and the exit code is 0.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use sled_model::sweep::DesignSample;
use sled_model::{Method, RunOptions, SeatLaw};
use sled_study::input::CodeValue;
use sled_study::sim::{RunNames, SimOut, SimRequest, seat_failed_sentence, series_csv};
use sled_study::{text, uncertainty};

use super::common;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Take pulse, seat (with its overrides), load limiter, QUO, belt slack
    /// and harness from a test definition; the flags below override it.
    /// Without it the report's standard case (rig-config/tests/standard.toml)
    /// is the starting point.
    #[arg(long, value_name = "FILE")]
    test: Option<PathBuf>,
    /// Seat preset: A, B or C (Table II columns) or a seat preset file.
    #[arg(long, value_name = "A|B|C|FILE")]
    seat: Option<String>,
    /// Pulse: catalog id (`fig17:3`) or a .csv / .toml pulse file.
    #[arg(long, value_name = "ID")]
    pulse: Option<String>,
    /// A directory of the lab's own pulse files, added to the catalog.
    #[arg(long, env = "SLEDCTL_PULSES", value_name = "DIR")]
    pulses: Option<PathBuf>,
    /// Load-limiter setting: a force (`5660lbf`, `25kN`) or G's of
    /// passenger-plus-seat weight (`25g`).
    #[arg(long = "load-limiter", value_name = "FORCE|G", value_parser = load_limiter_arg)]
    load_limiter: Option<sled_config::LoadLimiter>,
    /// Ratio of vertical to horizontal floor acceleration (Eq. 17).
    #[arg(long, value_name = "RATIO", allow_hyphen_values = true)]
    quo: Option<f64>,
    /// Initial seat-belt slack (`2in`, `50mm`).
    #[arg(long, value_name = "LENGTH", value_parser = length_in_arg)]
    slack: Option<f64>,
    /// Wear the shoulder harness (Eq. 19).
    #[arg(long)]
    harness: bool,
    /// Initial harness slack (`0in`); implies --harness.
    #[arg(long = "harness-slack", value_name = "LENGTH", value_parser = length_in_arg)]
    harness_slack: Option<f64>,
    /// Override a Table II code: `CAY2F="0 lb*s/in"`, or a bare number in
    /// the code's Table II unit (`RB=9000`). Repeatable.
    #[arg(long = "set", value_name = "CODE=VALUE", value_parser = set_arg)]
    set: Vec<CodeValue>,
    /// The report's asterisk: zero seat damping (CAY2F = CAY2R = 0).
    #[arg(long = "zero-damping")]
    zero_damping: bool,
    /// Seat routine.
    #[arg(long, value_enum, default_value_t = LawArg::Ratchet)]
    law: LawArg,
    /// Integrator: the report's predictor–corrector or Dormand–Prince 5(4).
    #[arg(long, value_enum, default_value_t = MethodArg::Pc)]
    method: MethodArg,
    /// Simulated time.
    #[arg(long = "t-end", value_name = "TIME", default_value = "0.3s", value_parser = time_s_arg)]
    t_end: f64,
    /// Sample interval of the CSV and the plots.
    #[arg(long, value_name = "TIME", default_value = "0.5ms", value_parser = time_s_arg)]
    interval: f64,
    /// Print one JSON document.
    #[arg(long)]
    json: bool,
    /// Also run N Monte Carlo samples of the uncertain Table II readings and
    /// model choices (their shipped distributions, docs/model.md "Uncertain
    /// readings", with the seat preset's and the test's `[uncertainty]`
    /// laid over them): each peak's 5–95 % band and what drives it.
    #[arg(long, value_name = "N")]
    uncertainty: Option<usize>,
    /// The seed of the Monte Carlo design (the same seed gives the same
    /// bands to the last digit).
    #[arg(long, value_name = "S", requires = "uncertainty")]
    seed: Option<u64>,
    /// Write the time series (every design variable, units in the header) to
    /// this CSV file (`-`: stdout).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write one plot per design variable against time into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Image format of --plot.
    #[arg(long, value_enum, default_value_t = ImageArg::Svg)]
    format: ImageArg,
}

/// Seat routine, as typed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LawArg {
    /// The report's: deformations never decrease.
    Ratchet,
    /// Elastic–plastic elements that unload elastically.
    ElasticPlastic,
}

impl LawArg {
    pub fn law(self) -> SeatLaw {
        match self {
            LawArg::Ratchet => SeatLaw::Ratchet,
            LawArg::ElasticPlastic => SeatLaw::ElasticPlastic,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            LawArg::Ratchet => "ratchet",
            LawArg::ElasticPlastic => "elastic-plastic",
        }
    }
}

/// Integrator, as typed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// The report's predictor–corrector (Eqs. 1–4).
    Pc,
    /// Adaptive Dormand–Prince 5(4).
    Dp,
}

impl MethodArg {
    pub fn method(self) -> Method {
        match self {
            MethodArg::Pc => Method::predictor_corrector(),
            MethodArg::Dp => Method::dormand_prince(),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            MethodArg::Pc => "predictor-corrector",
            MethodArg::Dp => "dormand-prince",
        }
    }
}

/// Plot image format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImageArg {
    Svg,
    Png,
}

impl ImageArg {
    pub fn ext(self) -> &'static str {
        match self {
            ImageArg::Svg => "svg",
            ImageArg::Png => "png",
        }
    }
}

// ---------------------------------------------------------------- values

// The parsers of values with units are the library's; clap wants a
// `Result<_, String>`, which they already return.
pub use sled_study::input::{length_in_arg, load_limiter_arg, set_arg, time_s_arg};

impl Args {
    fn request(&self) -> SimRequest {
        SimRequest {
            test: self.test.clone(),
            seat: self.seat.clone(),
            pulse: self.pulse.clone(),
            load_limiter: self.load_limiter,
            quo: self.quo,
            slack_in: self.slack,
            harness: self.harness,
            harness_slack_in: self.harness_slack,
            set: self.set.clone(),
            zero_damping: self.zero_damping,
            seat_law: self.law.law(),
        }
    }
}

fn write_plots(
    dir: &Path,
    fmt: ImageArg,
    title: &str,
    series: &[DesignSample],
    corridor: Option<&uncertainty::Uncertainty>,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for (name, chart) in text::sim_charts(title, series, corridor) {
        let path = dir.join(format!("{name}.{}", fmt.ext()));
        chart
            .save(&path)
            .with_context(|| format!("plot {}", path.display()))?;
    }
    Ok(())
}

impl Args {
    fn names(&self) -> RunNames {
        RunNames {
            seat_law: self.law.name(),
            method: self.method.name(),
            t_end_s: self.t_end,
        }
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let catalog = common::catalog(args.pulses.as_deref())?;
    let s = sled_study::sim::setup(&args.request(), &catalog)?;
    let opts = RunOptions {
        method: args.method.method(),
        t_end_s: args.t_end,
        output_interval_s: if args.csv.is_some() || args.plot.is_some() {
            args.interval
        } else {
            0.0
        },
    };
    let (trace, wall_s) = sled_study::sim::run(&s, &opts)?;
    let series: Vec<DesignSample> = trace
        .samples
        .iter()
        .map(DesignSample::from_sample)
        .collect();
    if let Some(path) = &args.csv {
        common::write_out(path, &series_csv(&series))?;
    }
    let corridors = match args.uncertainty {
        Some(n) => {
            let mut mc =
                uncertainty::Options::new(n, args.seed.unwrap_or(uncertainty::DEFAULT_SEED));
            mc.run.method = args.method.method();
            mc.run.t_end_s = args.t_end;
            // A bar on an interactive terminal; nothing in a pipe or a log.
            let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
                let pb = indicatif::ProgressBar::new(n as u64 + 1);
                pb.set_style(
                    indicatif::ProgressStyle::with_template(
                        "  corridor [{bar:30}] {pos}/{len} runs",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                pb
            });
            let progress = |done: usize, _total: usize| {
                if let Some(pb) = &bar {
                    pb.set_position(done as u64);
                }
            };
            let u = uncertainty::run(&s, &s.uncertainty, &mc, &progress);
            if let Some(pb) = &bar {
                pb.finish_and_clear();
            }
            Some(u?)
        }
        None => None,
    };
    if let Some(dir) = &args.plot {
        let title = format!("{}, seat {}", s.pulse.id, s.preset.name);
        write_plots(dir, args.format, &title, &series, corridors.as_ref())?;
    }
    let csv_to_stdout = args.csv.as_deref() == Some(Path::new("-"));
    if args.json {
        let out = SimOut::new(&s, args.names(), &trace, wall_s);
        let mut doc = serde_json::to_value(&out)?;
        if let (Some(u), Some(obj)) = (&corridors, doc.as_object_mut()) {
            obj.insert("uncertainty".into(), serde_json::to_value(u.json())?);
        }
        common::print(&(serde_json::to_string_pretty(&doc)? + "\n"))?;
    } else if !csv_to_stdout {
        let mut t = text::sim_text(&s, args.names(), &trace, wall_s);
        if let Some(u) = &corridors {
            t.push_str(&text::uncertainty_text(u));
        }
        common::print(&t)?;
    } else if let Some(t) = trace.seat_failed_s {
        eprintln!("{}", seat_failed_sentence(t, &s.params));
    }
    Ok(ExitCode::SUCCESS)
}
