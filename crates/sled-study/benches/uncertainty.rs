//! 500 samples of the standard case (`sledctl sim`'s default set-up:
//! fig17:3, seat B, 5660 lbf, QUO 0.2) with the shipped distributions, on a
//! pool of 2 threads (issue 15's target: ≤ 3 s on this machine's 2 cores).
//! A plain harness: one Monte Carlo is long enough to time by itself.
//!
//! `cargo bench -p sled-study --bench uncertainty [-- SAMPLES THREADS REPEATS]`

use std::time::Instant;

use sled_study::sim::{SimRequest, setup};
use sled_study::uncertainty::{DEFAULT_SEED, Options, default_spec, run};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let arg = |i: usize, d: usize| args.get(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let (samples, threads, repeats) = (arg(0, 500), arg(1, 2), arg(2, 3));
    let catalog = sled_config::builtin::catalog()?;
    let s = setup(&SimRequest::default(), &catalog)?;
    let spec = default_spec(&s.params, &s.scenario);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let opts = Options::new(samples, DEFAULT_SEED);
    let mut walls = Vec::new();
    for k in 0..repeats {
        let t = Instant::now();
        let u = pool.install(|| run(&s, &spec, &opts, &|_, _| {}))?;
        let wall = t.elapsed().as_secs_f64();
        walls.push(wall);
        let belt = u.peak("belt_load_lbf").ok_or("no belt load")?;
        println!(
            "run {k}: {samples} samples + nominal, {} inputs, {threads} threads: {wall:.3} s wall ({:.2} ms per run); failed {}; belt load p05/p50/p95 {:.0}/{:.0}/{:.0} lb (nominal {:.0})",
            spec.inputs.len(),
            wall * 1e3 / (samples + 1) as f64,
            u.failed,
            belt.band.p05,
            belt.band.p50,
            belt.band.p95,
            belt.nominal
        );
    }
    // The last run's corridors, for docs/model.md and docs/performance.md.
    let u = pool.install(|| run(&s, &spec, &opts, &|_, _| {}))?;
    for c in &u.peaks {
        let top: Vec<String> = c
            .sensitivity
            .iter()
            .take(3)
            .map(|x| format!("{} {:+.2}", x.code, x.index))
            .collect();
        println!(
            "  {:<24} nominal {:>10.2}  p05 {:>10.2}  p50 {:>10.2}  p95 {:>10.2} {:<6} drivers: {}",
            c.key,
            c.nominal,
            c.band.p05,
            c.band.p50,
            c.band.p95,
            c.unit,
            top.join(", ")
        );
    }
    walls.sort_by(f64::total_cmp);
    println!(
        "uncertainty/{samples} on {threads} threads: median {:.3} s, fastest {:.3} s over {repeats} runs",
        walls[walls.len() / 2],
        walls[0]
    );
    Ok(())
}
