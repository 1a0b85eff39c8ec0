//! `sledctl run --rig R --test T [--yes] [--out DIR] [--json]`: one shot.
//!
//! Shows the plan (pulse, the rig's limits and margins, the command — the
//! profiler's or the one `sledctl tune` learned — the predicted peaks and
//! any warning), asks for confirmation unless `--yes`, then connects,
//! uploads, runs the pre-shot checks, arms and fires (`sled_host::runner`),
//! with a live status line; Ctrl-C or `abort` on stdin aborts. After the
//! shot: the pulse judged, the peaks measured, simulated in lockstep and
//! predicted, the report (`sledctl report`), and a summary or, with
//! `--json`, one object. Exit status 0 completed, 2 aborted, 3 declined.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use super::shot::{self, ShotOptions, Terminal};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rig file (or `mock` / `lab-can0` for the shipped rigs).
    #[arg(long)]
    pub rig: PathBuf,
    /// Test file (or `standard` / `far25-562-test2` for the shipped tests).
    #[arg(long)]
    pub test: PathBuf,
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
    let plan = shot::plan_with_learned(
        &loaded,
        &out_dir,
        !args.shot.no_learned,
        args.bus.as_deref(),
        arm_window,
    )?;
    let opts = shot::run_options(&args.shot, &out_dir, args.yes, shot::OVERRUN_ABORT_DEFAULT)?;
    shot::calibration_gate(&loaded, &opts)?;
    let mut term = Terminal::new(args.shot.json, Some(opts.abort_flag.clone()));
    let result = sled_host::runner::run_shot(&plan, &opts, &mut term)?;
    let (code, _) = shot::finish(&result, &plan, &args.shot, &mut term)?;
    Ok(code)
}
