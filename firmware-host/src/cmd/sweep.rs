//! `sledctl sweep`: Chapter 2 parameter studies — the maxima of the design
//! variables over a grid of pulses, seats, load-limiter settings, belt
//! slack, QUO and any Table II code — run in parallel with a progress bar,
//! written as CSV and JSON, with one plot per design variable.
//!
//! `--study fig43` (Figures 43–50: pulses 1–5 against the load-limiter
//! setting), `fig51` (51–58: the same runs against rise time) and `fig99`
//! (99–106: pulse 1 with 0, 2 and 5 in of belt slack against the setting)
//! set the report's grids; every flag overrides them.
//!
//! The case list, its rows, CSV and plot curves are `sled_study::sweep`;
//! here are the arguments, the progress bar and the printing.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use sled_model::RunOptions;
use sled_model::sweep::{Case, Progress};
use sled_study::input::{CodeValue, ShapePulse};
use sled_study::run::{Ran, baseline};
use sled_study::sweep::{SweepDoc, SweepRequest, SweepText, XAxis, plan, plot_curves};

use super::common;
use super::sim::{self, ImageArg, LawArg, MethodArg};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A figure group of the report: `fig43` (43–50, maxima against the
    /// load-limiter setting), `fig51` (51–58, against rise time) or `fig99`
    /// (99–106, belt slack 0/2/5 in against the setting). Any figure number
    /// of a group names it; the flags below override its grid.
    #[arg(long, value_name = "FIGURE")]
    study: Option<String>,
    /// Pulses: catalog ids or files, comma-separated; `fig17:1..5` is a range.
    #[arg(long, value_name = "LIST")]
    pulses: Option<String>,
    /// Seat presets, comma-separated: A, B, C or preset files.
    #[arg(long, value_name = "LIST")]
    seat: Option<String>,
    /// Load-limiter settings, comma-separated forces or G's of
    /// passenger-plus-seat weight (`3396lbf,5660lbf`, `15g,25g,35g`).
    #[arg(long = "load-limiter", value_name = "LIST")]
    load_limiter: Option<String>,
    /// Belt slack values, comma-separated (`0in,2in,5in`).
    #[arg(long, value_name = "LIST")]
    slack: Option<String>,
    /// Ratios of vertical to horizontal acceleration, comma-separated.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    quo: Option<String>,
    /// Any Table II code over a range: `RB=6000lbf:10000lbf:5` (STEPS
    /// values, both ends included; bare numbers in the code's unit).
    #[arg(long, value_name = "CODE=START:STOP:STEPS")]
    vary: Option<String>,
    /// Override a Table II code in every case (`CAY2F="0 lb*s/in"`). Repeatable.
    #[arg(long = "set", value_name = "CODE=VALUE", value_parser = sim::set_arg)]
    set: Vec<CodeValue>,
    /// The report's asterisk: zero seat damping (CAY2F = CAY2R = 0).
    #[arg(long = "zero-damping")]
    zero_damping: bool,
    /// Wear the shoulder harness (slack 0 in unless --harness-slack).
    #[arg(long)]
    harness: bool,
    /// Initial harness slack; implies --harness.
    #[arg(long = "harness-slack", value_name = "LENGTH", value_parser = sim::length_in_arg)]
    harness_slack: Option<f64>,
    /// The x axis of the plots (default: the first of vary, load-limiter,
    /// slack, quo, rise-time with more than one value).
    #[arg(long, value_parser = common::named(&XAxis::NAMES, |_| None))]
    x: Option<XAxis>,
    /// Write sweep.csv, sweep.json and one plot per design variable here.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Image format of the plots.
    #[arg(long, value_enum, default_value_t = ImageArg::Svg)]
    format: ImageArg,
    /// Print one JSON document (and no progress bar).
    #[arg(long)]
    json: bool,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    threads: Option<u16>,
    /// Before the sweep, time the standard case (pulse 3, seat B with zero
    /// seat damping, 5660 lbf, QUO 0.2) alone N times in this process: the
    /// baseline the sweep's wall time is compared with.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    baseline: Option<u16>,
    /// Seat routine.
    #[arg(long, value_enum, default_value_t = LawArg::Ratchet)]
    law: LawArg,
    /// Integrator.
    #[arg(long, value_enum, default_value_t = MethodArg::Pc)]
    method: MethodArg,
    /// Simulated time per case.
    #[arg(long = "t-end", value_name = "TIME", default_value = "0.3s", value_parser = sim::time_s_arg)]
    t_end: f64,
    /// A directory of the lab's own pulse files, added to the catalog.
    #[arg(long = "pulse-dir", env = "SLEDCTL_PULSES", value_name = "DIR")]
    pulse_dir: Option<PathBuf>,
}

impl Args {
    fn text(&self) -> SweepText {
        SweepText {
            study: self.study.clone(),
            pulses: self.pulses.clone(),
            seat: self.seat.clone(),
            load_limiter: self.load_limiter.clone(),
            slack: self.slack.clone(),
            quo: self.quo.clone(),
            vary: self.vary.clone(),
            set: self.set.clone(),
            zero_damping: self.zero_damping,
            harness: self.harness,
            harness_slack_in: self.harness_slack,
            seat_law: self.law.law(),
            x: self.x,
        }
    }
}

/// Runs `cases` on `threads` workers (default: one per core) with a
/// progress bar on standard error, drawn only when it is a terminal and
/// `quiet` is false.
pub fn run_cases(
    cases: &[Case<ShapePulse>],
    opts: &RunOptions,
    threads: Option<usize>,
    quiet: bool,
    what: &str,
) -> Result<Ran> {
    let bar = progress_bar(cases.len(), quiet, what);
    let ran = sled_study::run::run_cases(cases, opts, threads, &bar_callback(&bar))?;
    bar.finish_and_clear();
    Ok(ran)
}

/// A progress bar of `n` steps on standard error (hidden when `quiet` or
/// not a terminal).
pub fn progress_bar(n: usize, quiet: bool, what: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}  {wide_msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

/// The callback that moves `bar` on after each case.
pub fn bar_callback(bar: &ProgressBar) -> impl Fn(&Progress<'_>) + Sync + '_ {
    move |p: &Progress<'_>| {
        bar.set_message(p.label.to_string());
        bar.inc(1);
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let req = SweepRequest::from_text(&args.text())?;
    let catalog = common::catalog(args.pulse_dir.as_deref())?;
    let plan = plan(&req, &catalog)?;
    let opts = RunOptions {
        method: args.method.method(),
        t_end_s: args.t_end,
        output_interval_s: 0.0,
    };
    let base = match args.baseline {
        Some(n) => Some((usize::from(n), baseline(usize::from(n), &opts)?)),
        None => None,
    };
    let ran = run_cases(
        &plan.cases,
        &opts,
        args.threads.map(usize::from),
        args.json,
        "sweep",
    )?;
    let doc = SweepDoc::new(&plan, &ran, base);
    let json = serde_json::to_string_pretty(&doc)? + "\n";
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        common::write_out(&dir.join("sweep.csv"), &doc.csv())?;
        common::write_out(&dir.join("sweep.json"), &json)?;
        for p in plot_curves(&doc, &plan) {
            let path = dir.join(format!("{}.{}", p.name, args.format.ext()));
            (p.chart().save(&path)).with_context(|| format!("plot {}", path.display()))?;
        }
    }
    if args.json {
        common::print(&json)?;
    } else {
        common::print(&sled_study::text::sweep_text(&doc, args.out.as_deref()))?;
    }
    for o in doc.cases.iter().filter(|o| o.error.is_some()) {
        eprintln!(
            "error: case {}: {}",
            o.label,
            o.error.as_deref().unwrap_or("")
        );
    }
    Ok(if doc.cases_failed > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
