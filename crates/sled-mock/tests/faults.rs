//! Each injected fault shows up on the bus as its spec says, during a
//! standard shot flown through the protocol on the rig's step function.
#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

mod common;

use std::time::Duration;

use common::*;
use sled_can::clock::Timestamp;
use sled_mock::driver::{Phase, ShotDriver};
use sled_protocol::CanMessage;
use sled_protocol::msg::{
    AbortReason, DaqDummyHeartbeat, DaqDummySamples, DaqSeatHeartbeat, DaqSeatSamples,
    RejectReason, SledMotion, SledState, SledStatus,
};

const MS: Duration = Duration::from_millis(1);

/// The standard shot with `faults`, run until the driver is done and
/// `after_ms` more; returns the sim, the driver and the fire time.
fn shot(faults: &[&str], after_ms: u64) -> (Sim, ShotDriver, Timestamp) {
    let mut sim = Sim::new(config_with(faults, 1));
    let mut d = ShotDriver::new(&profile_of("fig17:3"), 1000, b"standard").unwrap();
    sim.run_shot(&mut d, 6000);
    assert_eq!(d.phase, Phase::Done, "{:?}", d.why_failed);
    sim.run_ms(after_ms, &mut |t, rx| d.step(t, rx).unwrap());
    let fired = sim.rig.sled().fired_at().unwrap();
    (sim, d, fired)
}

/// When the rig sent frames of message `M`.
fn times_of<M: CanMessage>(sim: &Sim) -> Vec<Timestamp> {
    sim.rig_frames
        .iter()
        .filter(|(_, f)| f.id() == M::ID)
        .map(|(t, _)| *t)
        .collect()
}

fn logged(sim: &mut Sim, text: &str) -> bool {
    sim.rig.take_events().iter().any(|e| e.text.contains(text))
}

#[test]
fn a_silent_node_sends_nothing_from_its_start() {
    let (mut sim, _, fired) = shot(&["dummy_daq:silent@50ms"], 0);
    let start = fired + 50 * MS;
    for times in [
        times_of::<DaqDummySamples>(&sim),
        times_of::<DaqDummyHeartbeat>(&sim),
    ] {
        assert!(times.iter().any(|t| *t < fired), "it sent before the fire");
        let last = *times.last().unwrap();
        assert!(
            last <= start + MS,
            "dummy frame at {:?} after the fire",
            last.saturating_duration_since(fired)
        );
    }
    // The others go on.
    let seat = times_of::<DaqSeatSamples>(&sim);
    assert!(seat.iter().filter(|t| **t > start + 200 * MS).count() > 500);
    assert!(logged(&mut sim, "fault dummy_daq:silent@50ms begins"));
}

#[test]
fn dropped_frames_are_lost_at_the_given_rate() {
    let (sim, d, _) = shot(&["seat_daq:drop=20%"], 0);
    let blocks = sim.frames_of::<DaqSeatSamples>();
    // Every lost block is a gap in the 8-bit sequence counter.
    let mut lost = 0u64;
    for w in blocks.windows(2) {
        lost += u64::from(w[1].1.seq.wrapping_sub(w[0].1.seq).wrapping_sub(1));
    }
    let produced = sim.rig.daqs()[0].blocks_sent;
    assert_eq!(d.sample_blocks[0] as usize, blocks.len());
    let frac = lost as f64 / produced as f64;
    assert!(
        (0.17..0.23).contains(&frac),
        "{lost} of {produced} lost: {frac}"
    );
    // The dummy node is untouched.
    let dummy = sim.frames_of::<DaqDummySamples>();
    assert!(
        dummy
            .windows(2)
            .all(|w| w[1].1.seq == w[0].1.seq.wrapping_add(1))
    );
}

#[test]
fn delayed_frames_arrive_late_in_order() {
    let (mut sim, _, fired) = shot(&["sled:delay=3ms@0s"], 0);
    let motion = sim.frames_of::<SledMotion>();
    let (t0, m0) = motion[0];
    // SLED_Motion counts ticks: how far each frame is behind its tick.
    let lag = |(t, m): &(Timestamp, SledMotion)| {
        let ticks = (t.saturating_duration_since(t0).as_secs_f64() * 1e3).round() as i64;
        ticks - i64::from(m.seq.wrapping_sub(m0.seq))
    };
    for m in &motion {
        let want = if m.0 < fired + MS { 0 } else { 3 };
        if m.0 >= fired && m.0 < fired + 4 * MS {
            continue; // the three ticks in which the delay fills up
        }
        assert_eq!(
            lag(m),
            want,
            "motion seq {} at {:?}",
            m.1.seq,
            m.0.saturating_duration_since(fired)
        );
    }
    assert!(
        motion
            .windows(2)
            .all(|w| w[1].1.seq == w[0].1.seq.wrapping_add(1)),
        "order kept, nothing lost"
    );
    assert!(logged(&mut sim, "fault sled:delay=3ms@0s begins"));
}

#[test]
fn a_bus_off_daq_node_goes_quiet_for_its_duration_and_reports_the_overrun() {
    let (sim, _, fired) = shot(&["dummy_daq:bus_off@0.1s+50ms"], 200);
    let (from, to) = (fired + 100 * MS, fired + 150 * MS);
    let t = times_of::<DaqDummySamples>(&sim);
    assert!(
        t.iter().all(|t| *t <= from + MS || *t >= to),
        "a frame while bus-off"
    );
    assert!(t.iter().any(|t| *t > from - 5 * MS && *t <= from + MS));
    assert!(
        t.iter().any(|t| *t >= to && *t < to + 5 * MS),
        "back after it"
    );
    let hb = sim.frames_of::<DaqDummyHeartbeat>();
    assert!(
        hb.iter()
            .filter(|(t, _)| *t < from)
            .all(|(_, h)| !h.fault_overrun)
    );
    assert!(
        hb.iter()
            .filter(|(t, _)| *t > to)
            .all(|(_, h)| h.fault_overrun)
    );
}

#[test]
fn a_bus_off_sled_node_goes_to_fault_and_says_why_when_it_is_back() {
    let (sim, _, fired) = shot(&["sled:bus_off@0.3s+20ms"], 300);
    let (from, to) = (fired + 300 * MS, fired + 320 * MS);
    let t = times_of::<SledMotion>(&sim);
    assert!(t.iter().all(|t| *t <= from + MS || *t >= to));
    let st = sim.frames_of::<SledStatus>();
    let back = st.iter().find(|(t, _)| *t >= to).unwrap().1;
    assert_eq!(
        (back.state, back.safe_reason),
        (SledState::Fault, AbortReason::BusError)
    );
    assert!(back.fault_bus_error);
    assert!(sim.rig.plant().at_rest());
}

#[test]
fn a_stuck_channel_holds_its_reading() {
    let (sim, _, fired) = shot(&["belt_load:stuck@20ms"], 0);
    // belt_load is input 3 of the seat DAQ node (rig-config/rigs/mock.toml).
    assert_eq!(sim.rig.daqs()[0].channel_of(3), Some("belt_load"));
    let blocks = sim.frames_of::<DaqSeatSamples>();
    let input = |k: usize, after: Timestamp| -> Vec<i16> {
        blocks
            .iter()
            .filter(|(t, _)| *t > after)
            .flat_map(|(_, b)| b.sample.iter().map(move |s| s[k]))
            .collect()
    };
    let stuck = input(3, fired + 22 * MS);
    assert!(stuck.len() > 1000);
    assert!(
        stuck.iter().all(|c| *c == stuck[0]),
        "belt_load moved while stuck"
    );
    // Before, it read noise at least; the other inputs go on moving.
    let before: Vec<i16> = blocks
        .iter()
        .filter(|(t, _)| *t < fired)
        .flat_map(|(_, b)| b.sample.iter().map(|s| s[3]))
        .collect();
    assert!(before.iter().any(|c| *c != before[0]));
    let legs = input(0, fired + 22 * MS);
    let (lo, hi) = (legs.iter().min().unwrap(), legs.iter().max().unwrap());
    assert!(hi - lo > 1000, "front leg load during the shot: {lo}..{hi}");
}

#[test]
fn a_saturated_channel_reads_full_scale_and_the_heartbeat_flags_it() {
    let (sim, _, fired) = shot(&["head_accel_x:saturated@0.2s"], 0);
    assert_eq!(sim.rig.daqs()[1].channel_of(1), Some("head_accel_x"));
    let from = fired + 200 * MS;
    let blocks = sim.frames_of::<DaqDummySamples>();
    let head: Vec<i16> = blocks
        .iter()
        // A block (7 sets, 0.7 ms) that arrives in the first tick may
        // hold sets from before.
        .filter(|(t, _)| *t > from + 2 * MS)
        .flat_map(|(_, b)| b.sample.iter().map(|s| s[1]))
        .collect();
    let off: Vec<_> = head
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != 32767)
        .take(10)
        .collect();
    assert!(
        head.len() > 1000 && off.is_empty(),
        "{} samples, not at full scale: {off:?}",
        head.len()
    );
    let early: Vec<i16> = blocks
        .iter()
        .filter(|(t, _)| *t < from)
        .flat_map(|(_, b)| b.sample.iter().map(|s| s[1]))
        .collect();
    assert!(early.iter().all(|c| c.unsigned_abs() < 32767));
    let hb = sim.frames_of::<DaqDummyHeartbeat>();
    assert!(
        hb.iter()
            .filter(|(t, _)| *t < from)
            .all(|(_, h)| !h.saturated[1])
    );
    let late: Vec<_> = hb.iter().filter(|(t, _)| *t > from + 60 * MS).collect();
    assert!(!late.is_empty());
    for (_, h) in late {
        assert!(h.saturated[1] && !h.saturated[0], "{:?}", h.saturated);
    }
}

#[test]
fn a_failed_brake_over_travels_and_the_node_trips_to_fault() {
    let mut sim = Sim::new(config_with(&["brake:fail@0s"], 1));
    let mut d = ShotDriver::new(&profile_of("fig17:3"), 1000, b"standard").unwrap();
    sim.run_shot(&mut d, 6000);
    let st = d.status.unwrap();
    assert_eq!(
        (st.state, st.safe_reason),
        (SledState::Fault, AbortReason::OverTravel)
    );
    assert!(st.fault_over_travel);
    let limit = sim.rig.config().sled.over_travel_m;
    // The trip came as the sled passed the limit (at up to 18 m/s, 18 mm a tick).
    let statuses = sim.frames_of::<SledStatus>();
    let trip = statuses
        .iter()
        .find(|(_, s)| s.state == SledState::Fault)
        .unwrap()
        .0;
    let motion = sim.frames_of::<SledMotion>();
    let at_trip = motion.iter().rev().find(|(t, _)| *t <= trip).unwrap().1;
    assert!(
        at_trip.position_m > limit && at_trip.position_m < limit + 0.05,
        "{}",
        at_trip.position_m
    );
    // The end-stop buffer stops it.
    sim.run_ms(500, &mut |t, rx| d.step(t, rx).unwrap());
    let stroke = sim.rig.config().plant.stroke_m;
    let x_max = sim
        .frames_of::<SledMotion>()
        .iter()
        .map(|(_, m)| m.position_m)
        .fold(0.0, f64::max);
    assert!(x_max > stroke && x_max < stroke + 0.6, "{x_max}");
}

#[test]
fn a_weak_brake_stops_the_sled_later() {
    let (normal, _, _) = shot(&[], 0);
    let (weak, _, _) = shot(&["brake:weak=50%"], 0);
    let (x0, x1) = (normal.rig.plant().position_m, weak.rig.plant().position_m);
    // The sled node brakes at 8 g from about 18 m/s (2.1 m); half the
    // full brake's 10 g gives 5 g (3.3 m).
    assert!(x1 > x0 + 1.0 && x1 < x0 + 1.5, "{x0} m vs {x1} m");
    assert_eq!(weak.rig.sled().state(), SledState::Safe);
}

#[test]
fn a_short_track_ends_on_the_buffer() {
    let (sim, _, _) = shot(&["stroke:short=4m"], 0);
    let motion = sim.frames_of::<SledMotion>();
    let x_max = motion.iter().map(|(_, m)| m.position_m).fold(0.0, f64::max);
    let a_min = motion.iter().map(|(_, m)| m.accel_mps2).fold(0.0, f64::min);
    assert!(x_max > 4.0 && x_max < 4.6, "{x_max}");
    assert!(
        a_min < -30.0 * sled_units::STANDARD_GRAVITY_MPS2,
        "the buffer's deceleration: {a_min} m/s²"
    );
}

#[test]
fn an_open_interlock_refuses_the_arm_and_shows_in_the_status() {
    let mut sim = Sim::new(config_with(&["interlock:open=door"], 1));
    let mut d = ShotDriver::new(&profile_of("fig17:3"), 1000, b"standard").unwrap();
    sim.run_shot(&mut d, 3000);
    assert_eq!(d.phase, Phase::Failed);
    let st = d.status.unwrap();
    assert_eq!(st.last_reject, RejectReason::InterlockOpen);
    assert!(!st.ilk_door && st.ilk_estop && st.ilk_brake);
    assert!(sim.rig.plant().position_m == 0.0);
}

#[test]
fn an_interlock_opening_mid_shot_takes_the_sled_safe() {
    let (sim, d, fired) = shot(&["interlock:open=estop@0.6s"], 0);
    let st = d.status.unwrap();
    assert_eq!(
        (st.state, st.safe_reason),
        (SledState::Safe, AbortReason::InterlockOpen)
    );
    let safe_at = sim
        .frames_of::<SledStatus>()
        .into_iter()
        .find(|(_, s)| s.state == SledState::Safe)
        .unwrap()
        .0;
    let after = safe_at.saturating_duration_since(fired);
    assert!(after >= 600 * MS && after <= 602 * MS, "{after:?}");
}

#[test]
fn a_fault_in_the_rig_file_acts_like_one_on_the_command_line() {
    let text = sled_config::builtin::file("rig-config/rigs/mock.toml")
        .unwrap()
        .replace("faults = []", r#"faults = ["dummy_daq:silent@50ms"]"#);
    assert!(text.contains("dummy_daq:silent@50ms"));
    // The copy lives elsewhere: its sensor file by its full path.
    let sensors =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rig-config/sensors/mock.toml");
    let file = "file = \"../sensors/mock.toml\"";
    assert!(text.contains(file), "the mock rig's sensor file moved");
    let text = text.replace(file, &format!("file = {:?}", sensors.display().to_string()));
    let path = std::env::temp_dir().join(format!("mock-rig-fault-{}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let rig = sled_config::load::load_rig(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let cfg = sled_mock::MockConfig::resolve(&rig, std::path::Path::new("."), &Default::default())
        .unwrap();
    assert_eq!(cfg.faults.len(), 1);
    let mut sim = Sim::new(cfg);
    let mut d = ShotDriver::new(&profile_of("fig17:3"), 1000, b"standard").unwrap();
    sim.run_shot(&mut d, 6000);
    assert_eq!(d.phase, Phase::Done, "{:?}", d.why_failed);
    let fired = sim.rig.sled().fired_at().unwrap();
    let last = *times_of::<DaqDummyHeartbeat>(&sim).last().unwrap();
    assert!(last <= fired + 51 * MS);
    assert!(*times_of::<DaqSeatHeartbeat>(&sim).last().unwrap() > fired + 500 * MS);
}
