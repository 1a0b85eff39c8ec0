//! Running cases on a pool of worker threads, and the standard case alone
//! as the baseline a sweep's wall time is compared with.
//!
//! The engine (`sled_model::sweep::run_parallel`) runs on whatever rayon
//! pool it is called in; here the pool is made with the asked number of
//! threads. Progress goes to a callback so the caller draws it (or not).

use std::time::{Duration, Instant};

use sled_model::sweep::{Case, CaseResult, Progress, run_case, run_parallel};
use sled_model::{ModelError, RunOptions, Scenario};

use crate::error::{Context, Result};
use crate::input::{self, ShapePulse, ZERO_DAMPING};

/// What [`run_cases`] returns.
#[derive(Debug)]
pub struct Ran {
    /// One result per case, in case order.
    pub results: Vec<Result<CaseResult, ModelError>>,
    /// Wall time of the runs.
    pub wall: Duration,
    /// Worker threads used.
    pub threads: usize,
}

/// Runs `cases` on a pool of `threads` workers (default: one per core),
/// calling `progress` after each case. Returns the results in case order
/// and the wall time.
pub fn run_cases(
    cases: &[Case<ShapePulse>],
    opts: &RunOptions,
    threads: Option<usize>,
    progress: &(dyn Fn(&Progress<'_>) + Sync),
) -> Result<Ran> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    let pool = builder.build().context("starting the worker threads")?;
    let start = Instant::now();
    let results = pool.install(|| run_parallel(cases, opts, progress));
    let wall = start.elapsed();
    Ok(Ran {
        results,
        wall,
        threads: pool.current_num_threads(),
    })
}

/// What the baseline runs, in words.
pub const BASELINE_WHAT: &str =
    "standard case alone: fig17:3, seat B with CAY2F = CAY2R = 0, 5660 lbf, QUO 0.2, 0.3 s";

/// The standard case (pulse 3, seat B with zero seat damping, 5660 lbf, QUO
/// 0.2) alone, `n` times on this thread: the median wall time, s.
/// The shipped pulse is used, whatever a lab's directory holds.
pub fn baseline(n: usize, opts: &RunOptions) -> Result<f64> {
    let catalog = sled_config::builtin::catalog()?;
    let pulse = ShapePulse::new(&input::pulse("fig17:3", &catalog)?.shape);
    let mut params = input::seat_params(&input::seat_preset("B")?)?;
    input::zero_codes(&mut params, &ZERO_DAMPING)?;
    let case = Case::new("baseline", params, Scenario::default(), pulse);
    let mut times = Vec::with_capacity(n.max(1));
    for _ in 0..n.max(1) {
        let t = Instant::now();
        run_case(&case, opts)?;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}
