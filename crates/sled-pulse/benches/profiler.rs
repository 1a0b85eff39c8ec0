//! The profiler's cost for a pulse, against a baseline in the same process:
//! sampling the same target at the same rate (the least work any profile
//! does). The profile is built before arming, not in the control loop.
//!
//! `cargo bench -p sled-pulse --bench profiler`

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use sled_pulse::{RigLimits, Shape, profile};

use sled_units::STANDARD_GRAVITY_MPS2 as G;

/// The mock rig's limits (rig-config/rigs/mock.toml) at a given control rate.
fn mock(rate_hz: f64) -> RigLimits {
    RigLimits {
        max_accel_mps2: 40.0 * G,
        max_jerk_mps3: Some(5000.0 * G),
        actuator_bandwidth_hz: Some(100.0),
        max_velocity_mps: 25.0,
        stroke_m: 10.0,
        stroke_margin_m: 0.2,
        moving_mass_kg: 650.0,
        max_thrust_n: Some(300e3),
        braking_decel_mps2: 8.0 * G,
        control_rate_hz: rate_hz,
        pre_shot_hold_s: 0.5,
        coast_s: 0.1,
        post_hold_s: 0.2,
    }
}

fn bench(c: &mut Criterion) {
    let pulses = [
        ("fig17:3 triangle", Shape::triangle(20.0, 0.2)),
        (
            "fig17:15 half-sine",
            Shape::half_sine(40.0, std::f64::consts::PI / 40.0),
        ),
        (
            "rectangle 10 g 0.2 s",
            Shape::Rectangle {
                peak_g: 10.0,
                duration_s: 0.2,
            },
        ),
    ];
    let mut g = c.benchmark_group("profile");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for rate in [1000.0, 10_000.0] {
        for (name, shape) in &pulses {
            let id = format!("{name} @ {rate} Hz");
            g.bench_with_input(
                BenchmarkId::new("baseline: sample the target", &id),
                shape,
                |b, s| b.iter(|| black_box(s.sample(rate))),
            );
            let limits = mock(rate);
            g.bench_with_input(BenchmarkId::new("profile", &id), shape, |b, s| {
                b.iter(|| black_box(profile(s, &limits)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
