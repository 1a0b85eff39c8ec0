//! Throughput of the batch API (`sled_model::Batch`) in cases per second
//! per core: a Monte-Carlo-like batch of 32 parameter sets (column B with
//! zero seat damping, the load limiter spread over 4500–6800 lb and the
//! passenger's weight over ±5 %) under pulse 3, and the spectrum's shape (8
//! distinct models under 4 pulses each), on a one-thread pool. The baseline,
//! in the same process, is the same members run one by one, each building
//! its own model (`sweep::run_case`, what a caller without the batch does).
//!
//! cargo bench -p sled-model --bench batch
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use sled_model::sweep::{Case, run_case};
use sled_model::table2::Column;
use sled_model::*;

fn zero_damped_b() -> SeatParams {
    SeatParams::report_column(Column::B)
        .with_code("CAY2F", 0.0)
        .unwrap()
        .with_code("CAY2R", 0.0)
        .unwrap()
}

fn monte_carlo() -> Vec<Case<Triangle>> {
    (0..32)
        .map(|i| {
            let f = i as f64 / 31.0;
            let mut p = zero_damped_b();
            // Passenger weight ±5 %, spread over the members (not random:
            // the bench must run the same work every time).
            let scale = 0.95 + 0.1 * ((i * 7 % 32) as f64 / 31.0);
            for w in p.w.iter_mut().skip(1) {
                *w *= scale;
            }
            let sc = Scenario {
                load_limiter: LoadLimiter::Lbf(4500.0 + 2300.0 * f),
                ..Scenario::default()
            };
            Case::new(format!("mc{i}"), p, sc, Triangle::new(20.0, 0.1, 0.2))
        })
        .collect()
}

fn spectrum_shape() -> Vec<Case<Triangle>> {
    let mut out = Vec::new();
    for ra in [3396.0, 4528.0, 5660.0, 6792.0] {
        for col in [Column::A, Column::C] {
            for (g, dur) in [(15.0, 0.1), (20.0, 0.2), (25.0, 0.15), (30.0, 0.05)] {
                let sc = Scenario {
                    load_limiter: LoadLimiter::Lbf(ra),
                    ..Scenario::default()
                };
                out.push(Case::new(
                    format!("{col:?} {ra} {g}"),
                    SeatParams::report_column(col),
                    sc,
                    Triangle::new(g, dur / 2.0, dur),
                ));
            }
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let opts = RunOptions {
        t_end_s: 0.3,
        output_interval_s: 0.0,
        ..RunOptions::default()
    };
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    for (name, cases) in [
        ("monte_carlo_32", monte_carlo()),
        ("spectrum_8_models_x4", spectrum_shape()),
    ] {
        g.bench_function(format!("{name}/one_by_one"), |b| {
            b.iter(|| {
                cases
                    .iter()
                    .map(|c| run_case(c, &opts).unwrap().stats.evals)
                    .sum::<u64>()
            })
        });
        g.bench_function(format!("{name}/batch"), |b| {
            b.iter(|| {
                pool.install(|| {
                    sweep::run_parallel(&cases, &opts, &|_| {})
                        .into_iter()
                        .map(|r| r.unwrap().stats.evals)
                        .sum::<u64>()
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
