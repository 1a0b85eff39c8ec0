//! `sledctl tune --rig R --test T --shots N`: shot-to-shot pulse tuning.
//!
//! Iterative learning control (`sled_host::tune`): after each recorded
//! shot, the feedforward command is corrected from the filtered error
//! between the profiler's command and the measured sled acceleration, until
//! the measured pulse meets its acceptance rule or N shots have been fired.
//! The learned command is saved under `<out>/learned/` after every shot and
//! later `sledctl run`s of the same rig, test and profile fly it. The plan
//! is confirmed once (unless `--yes`); each shot is armed and fired on its
//! own. Exit status 0 converged, 4 not converged in N shots, 2 a shot
//! aborted.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use sled_host::runner::Observer;
use sled_host::shot_summary;
use sled_host::tune::{TuneOptions, tune};

use super::common;
use super::shot::{self, ShotOptions, Terminal};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rig file (or `mock` / `lab-can0` for the shipped rigs).
    #[arg(long)]
    pub rig: PathBuf,
    /// Test file (or `standard` / `far25-562-test2` for the shipped tests).
    #[arg(long)]
    pub test: PathBuf,
    /// At most this many shots.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=50))]
    pub shots: u32,
    /// Learning gain (0 < γ ≤ 1).
    #[arg(long, default_value_t = 0.8)]
    pub gain: f64,
    /// Start from the profiler's command even if a learned one exists.
    #[arg(long)]
    pub restart: bool,
    /// Do not ask for confirmation.
    #[arg(long)]
    pub yes: bool,
    /// Use this bus instead of the rig's [can] interface (vbus:NAME, can0).
    #[arg(long)]
    pub bus: Option<String>,
    #[command(flatten)]
    pub shot: ShotOptions,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let out_dir = args.shot.out_dir();
    let loaded = shot::load(&args.rig, &args.test)?;
    let arm_window = args.shot.arm_window_s()?;
    let bus = args.bus.clone();
    let first = shot::plan(&loaded, None, bus.as_deref(), arm_window)?;
    let path = shot::learned_path(&out_dir, &first);
    if args.restart && path.exists() {
        std::fs::remove_file(&path).map_err(|e| {
            anyhow::anyhow!("{}: removing the old learned command: {e}", path.display())
        })?;
    }
    let mut opts = shot::run_options(&args.shot, &out_dir, true, shot::OVERRUN_ABORT_DEFAULT)?;
    shot::calibration_gate(&loaded, &opts)?;
    let mut term = Terminal::new(args.shot.json, Some(opts.abort_flag.clone()));
    term.plan(&first);
    if !args.yes && !term.confirm(&first) {
        return Ok(ExitCode::from(3));
    }
    opts.yes = true;
    let tune_opts = TuneOptions {
        shots: args.shots,
        ilc: sled_host::ilc::Config {
            gain: args.gain,
            ..sled_host::ilc::Config::default()
        },
        ..TuneOptions::default()
    };
    let r = tune(
        |learned| {
            shot::plan(&loaded, learned, bus.as_deref(), arm_window)
                .map_err(|e| sled_host::HostError::Rig(format!("{e:#}")))
        },
        path,
        &opts,
        &tune_opts,
        &mut term,
    )?;
    let code = if r.stopped.is_some() {
        ExitCode::from(2)
    } else if r.converged {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(4)
    };
    if args.shot.json {
        let v = shot_summary::tune_json(&r);
        common::print(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
    } else {
        common::print(&shot_summary::tune_text(&r))?;
    }
    Ok(code)
}
