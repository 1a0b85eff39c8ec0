//! Report generation for a full shot record (the synthetic standard shot of
//! `sled_report::fixture`: 1.56 s of data, sled 1 kHz, seat DAQ 10 kHz ×5,
//! dummy DAQ 20 kHz ×4, prediction, lockstep, 8 700 CAN frames, 4.3 MB), by
//! stage and end to end, with a baseline measured in the same process: one
//! run of the simulator's standard case (pulse 3, column B with zero seat
//! damping, 5660 lbf, 0.3 s, peaks only: sled-model's `pc_ratchet`, which
//! docs/performance.md already states).
//!
//! cargo bench -p sled-report --bench report
#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use sled_model::table2::Column;
use sled_model::*;
use sled_report::fixture::{FixtureOptions, write_shot};
use sled_report::replay::replay;
use sled_report::sim::SimSetup;
use sled_report::{ReportOptions, Shot, analyze, write_report};

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let fixture = write_shot(dir.path(), &FixtureOptions::default()).unwrap();
    let options = ReportOptions::default();
    let mut g = c.benchmark_group("report");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));

    let params = SeatParams::report_column(Column::B)
        .with_code("CAY2F", 0.0)
        .unwrap()
        .with_code("CAY2R", 0.0)
        .unwrap()
        .with_code("CAX2", 0.0)
        .unwrap();
    let model = Model::new(
        params,
        Scenario {
            load_limiter: LoadLimiter::Lbf(5660.0),
            ..Scenario::default()
        },
    )
    .unwrap();
    let pulse = Triangle::new(20.0, 0.1, 0.2);
    let peaks_only = RunOptions {
        output_interval_s: 0.0,
        ..RunOptions::default()
    };
    g.bench_function("baseline_standard_case", |b| {
        b.iter(|| run(&model, black_box(&pulse), &peaks_only).unwrap().peaks)
    });

    g.bench_function("open_record", |b| {
        b.iter(|| Shot::open(black_box(&fixture.path)).unwrap())
    });
    let shot = Shot::open(&fixture.path).unwrap();
    g.bench_function("analyze", |b| {
        b.iter(|| analyze(black_box(&shot), &options).unwrap())
    });
    let report = analyze(&shot, &options).unwrap();
    let out = dir.path().join("out");
    g.bench_function("render_and_write", |b| {
        b.iter(|| write_report(black_box(&report), &out).unwrap())
    });
    g.bench_function("full_report", |b| {
        b.iter(|| sled_report::report_file(black_box(&fixture.path), Some(&out), &options).unwrap())
    });
    let setup = SimSetup::from_shot(&shot).unwrap();
    g.bench_function("replay", |b| {
        b.iter(|| replay(black_box(&shot), &setup, &options, None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
