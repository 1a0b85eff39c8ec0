//! Codec speed: encode and decode per frame, typed (generated) and by name
//! (run-time model), against copying a 64-byte frame as the baseline.
//!
//! `cargo bench -p sled-protocol --bench codec`
#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use sled_protocol::msg::{DaqSeatSamples, HostArm, Message, SledMotion};
use sled_protocol::{CanId, CanMessage, Frame, builtin};

fn bench(c: &mut Criterion) {
    let motion = SledMotion {
        seq: 1234,
        node_time_us: 987_654_321,
        accel_mps2: -196.14,
        velocity_mps: 12.345,
        position_m: 0.987_654,
        valve_pos_pct: 55.5,
    };
    let mut seat = DaqSeatSamples {
        seq: 7,
        node_time_us: 0xABCDEF,
        ..Default::default()
    };
    for (k, set) in seat.sample.iter_mut().enumerate() {
        for (i, s) in set.iter_mut().enumerate() {
            *s = (k as i16 * 1000 - i as i16 * 333) * 7;
        }
    }
    let motion_frame = motion.to_frame().unwrap();
    let seat_frame = seat.to_frame().unwrap();
    let db = builtin().unwrap();
    let id = CanId::standard(0x180).unwrap();
    let payload = [0x5Au8; 64];

    let mut g = c.benchmark_group("codec");
    g.bench_function("baseline: build a 64-byte FD frame", |b| {
        b.iter(|| Frame::fd(black_box(id), black_box(&payload), true).unwrap())
    });
    g.bench_function("SledMotion encode", |b| {
        b.iter(|| black_box(&motion).to_frame().unwrap())
    });
    g.bench_function("SledMotion decode", |b| {
        b.iter(|| SledMotion::from_frame(black_box(&motion_frame)).unwrap())
    });
    g.bench_function("DaqSeatSamples encode (30 samples)", |b| {
        b.iter(|| black_box(&seat).to_frame().unwrap())
    });
    g.bench_function("DaqSeatSamples decode (30 samples)", |b| {
        b.iter(|| DaqSeatSamples::from_frame(black_box(&seat_frame)).unwrap())
    });
    g.bench_function("Message::decode (dispatch by id)", |b| {
        b.iter(|| Message::decode(black_box(&seat_frame)).unwrap())
    });
    g.bench_function("HostArm::signed (encode + HMAC + CRC-8)", |b| {
        let k = sled_protocol::secoc::RigKey::TEST;
        b.iter(|| {
            HostArm::signed(&k, black_box(0xDEAD_BEEF), black_box(0x1234_5678), 30, 7).unwrap()
        })
    });
    g.bench_function("Database::decode by name (run-time model)", |b| {
        b.iter(|| db.decode(black_box(&seat_frame)).unwrap().signals.len())
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    targets = bench
}
criterion_main!(benches);
