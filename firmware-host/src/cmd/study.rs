//! `sledctl study chapter2`: every curve group of the report's Chapter 2
//! (Figures 18–123) run in parallel, with each group's data sheet, figures
//! and the report's written observations checked against our numbers, in
//! one self-contained HTML atlas (and a JSON summary).
//!
//! The groups, runs, observations and criteria are `sled_model::study`
//! (pure); running them and assembling the atlas is
//! `sled_study::chapter2`; here are the arguments, the progress bar, the
//! files and the printing.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use sled_model::study;
use sled_report::atlas::render_html;
use sled_study::chapter2::{self, Chapter2Out, Chapter2Request};

use super::common;
use super::sim::{self, MethodArg};
use super::sweep::{bar_callback, progress_bar};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    which: Which,
}

#[derive(Debug, clap::Subcommand)]
enum Which {
    /// Chapter 2: every curve group (Figures 18–123) with its data sheet,
    /// figures and the report's observations checked against our numbers.
    Chapter2(Chapter2Args),
}

#[derive(Debug, clap::Args)]
struct Chapter2Args {
    /// Directory for chapter2-atlas.html and chapter2.json.
    #[arg(long, value_name = "DIR", default_value = "chapter2-atlas")]
    out: PathBuf,
    /// Print the JSON summary on standard output (and no progress bar).
    #[arg(long)]
    json: bool,
    /// Run only these groups (ids like `fig115-123` or any figure number in
    /// a group, comma-separated); the others appear as not run.
    #[arg(long, value_name = "GROUPS")]
    only: Option<String>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    threads: Option<u16>,
    /// Integrator.
    #[arg(long, value_enum, default_value_t = MethodArg::Pc)]
    method: MethodArg,
    /// Simulated time per run.
    #[arg(long = "t-end", value_name = "TIME", default_value = "0.3s", value_parser = sim::time_s_arg)]
    t_end: f64,
    /// Sample interval of the time histories.
    #[arg(long, value_name = "TIME", default_value = "0.5ms", value_parser = sim::time_s_arg)]
    interval: f64,
    /// A directory of the lab's own pulse files, added to the catalog.
    #[arg(long = "pulse-dir", env = "SLEDCTL_PULSES", value_name = "DIR")]
    pulse_dir: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    match args.which {
        Which::Chapter2(a) => chapter2(a),
    }
}

fn chapter2(args: Chapter2Args) -> Result<ExitCode> {
    let started = std::time::Instant::now();
    let groups = study::chapter2();
    let sel = chapter2::selected(&groups, args.only.as_deref())?;
    let catalog = common::catalog(args.pulse_dir.as_deref())?;
    let req = Chapter2Request {
        method: args.method.method(),
        method_name: args.method.name(),
        t_end_s: args.t_end,
        interval_s: args.interval,
        threads: args.threads.map(usize::from),
    };
    let n_runs =
        study::unique_runs(groups.iter().zip(&sel).filter_map(|(g, s)| s.then_some(g))).len();
    let bar = progress_bar(n_runs, args.json, "chapter 2");
    let run = chapter2::run(groups, sel, &req, &catalog, &bar_callback(&bar))?;
    bar.finish_and_clear();
    let (atlas, summaries) = chapter2::atlas(&run, &req);
    let html = render_html(&atlas).context("drawing the atlas")?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let html_path = args.out.join("chapter2-atlas.html");
    common::write_out(&html_path, &html)?;
    let doc = Chapter2Out::new(
        html_path.display().to_string(),
        &run,
        &atlas,
        &summaries,
        started.elapsed().as_secs_f64(),
    );
    let json = serde_json::to_string_pretty(&doc)? + "\n";
    common::write_out(&args.out.join("chapter2.json"), &json)?;
    if args.json {
        common::print(&json)?;
    } else {
        common::print(&sled_study::text::chapter2_text(&doc, &args.out))?;
    }
    for f in &run.failures {
        eprintln!("error: run {f}");
    }
    Ok(if run.failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
