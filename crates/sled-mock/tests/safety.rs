//! The sled node's safety on the rig's step function: its watchdog on a
//! silent (or stuck) host, and the arming checks — no fire without an arm,
//! with a stale token or session, or after the arm window.
#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

mod common;

use std::time::Duration;

use common::*;
use sled_can::clock::Timestamp;
use sled_mock::driver::ShotDriver;
use sled_protocol::CanMessage;
use sled_protocol::integrity::test_token;
use sled_protocol::msg::{
    AbortReason, HostHeartbeat, HostState, RejectReason, SledState, SledStatus,
};
use sled_protocol::profile::ProfileUpload;

/// The mock rig's watchdog timeout (rig-config/rigs/mock.toml, host node).
const WATCHDOG: Duration = Duration::from_millis(50);

/// The first status the rig sent saying Safe or Fault, and when.
fn first_safe(sim: &Sim, after: Timestamp) -> Option<(Timestamp, SledStatus)> {
    sim.frames_of::<SledStatus>()
        .into_iter()
        .find(|(t, s)| *t > after && matches!(s.state, SledState::Safe | SledState::Fault))
}

/// A sled with the standard profile uploaded and armed by `h`.
fn armed(sim: &mut Sim, h: &mut ScriptHost, upload: &ProfileUpload, token: u32) {
    assert!(sim.run_host_until(h, 500, |h| {
        h.status.is_some_and(|s| s.state == SledState::Idle)
    }));
    h.upload(upload);
    assert!(sim.run_host_until(h, 1000, |h| h.status.is_some_and(|s| s.profile_loaded)));
    h.send(
        h.host
            .arm(token, upload.crc(), 30, h.status.unwrap().challenge)
            .unwrap(),
    );
    assert!(
        sim.run_host_until(h, 100, |h| h
            .status
            .is_some_and(|s| s.state == SledState::Armed)),
        "not armed: {:?}",
        h.status
    );
    h.state = HostState::Armed;
    sim.run_host(h, 20);
}

/// Asserts that the sled went safe for a lost heartbeat, said so, and did it
/// within the watchdog timeout of the last heartbeat (and not much earlier).
fn assert_watchdog_trip(sim: &Sim, last_hb: Timestamp) -> Timestamp {
    let (t, st) = first_safe(sim, last_hb).expect("the sled never went safe");
    assert_eq!(st.safe_reason, AbortReason::HeartbeatLost);
    assert!(st.fault_watchdog, "FaultWatchdog not set: {st:?}");
    // The status leaves the rig at the tick of the trip (the Sim stamps it
    // 100 µs later).
    let after = t.saturating_duration_since(last_hb);
    assert!(
        after <= WATCHDOG + Duration::from_micros(100),
        "safe {after:?} after the last heartbeat"
    );
    assert!(
        after >= WATCHDOG - Duration::from_millis(2),
        "tripped early: {after:?}"
    );
    t
}

#[test]
fn watchdog_takes_an_armed_sled_safe_when_the_host_goes_silent() {
    let mut sim = Sim::new(config_with(&[], 1));
    let mut h = ScriptHost::default();
    let upload = ProfileUpload::new(&profile_of("fig17:3"), 1000).unwrap();
    let token = test_token(b"standard", upload.crc());
    armed(&mut sim, &mut h, &upload, token);
    h.heartbeat = false;
    let last = h.last_hb_rx.unwrap();
    sim.run_host(&mut h, 100);
    assert_watchdog_trip(&sim, last);
    assert_eq!(sim.rig.sled().state(), SledState::Safe);
    // The host comes back and fires with the right token and session: refused.
    h.heartbeat = true;
    let session = h.status.unwrap().arm_session;
    h.send(
        h.host
            .fire(token, session, h.status.unwrap().challenge)
            .unwrap(),
    );
    sim.run_host(&mut h, 300);
    assert_eq!(h.status.unwrap().state, SledState::Safe);
    assert_eq!(h.status.unwrap().last_reject, RejectReason::NotArmed);
    assert!(sim.rig.plant().at_rest() && sim.rig.plant().position_m == 0.0);
}

#[test]
fn watchdog_stops_a_shot_when_the_host_goes_silent_mid_pulse() {
    let mut sim = Sim::new(config_with(&[], 1));
    let profile = profile_of("fig17:3");
    let mut d = ShotDriver::new(&profile, 1000, b"standard").unwrap();
    let mut last_hb = None;
    let mut silent_from = None;
    for _ in 0..4000 {
        sim.step(&mut |t, rx| {
            let out = d.step(t, rx).unwrap();
            if out
                .iter()
                .any(|f| f.id() == <HostHeartbeat as CanMessage>::ID)
            {
                last_hb = Some(t + Duration::from_micros(100));
            }
            out
        });
        // 640 ms into the shot (the pulse begins after the 500 ms hold):
        // the host dies; nothing more from it.
        if silent_from.is_none()
            && d.fired_at()
                .is_some_and(|f| sim.now.saturating_duration_since(f) >= Duration::from_millis(640))
        {
            d.heartbeat = false;
            d.stream_setpoints = false;
            silent_from = Some(sim.now);
        }
        if sim.rig.settled() && silent_from.is_some() {
            break;
        }
    }
    let v_at_silence = d
        .motion
        .iter()
        .rev()
        .find(|(t, _)| *t <= silent_from.unwrap())
        .unwrap()
        .1
        .velocity_mps;
    assert!(
        v_at_silence > 10.0,
        "the sled was moving: {v_at_silence} m/s"
    );
    assert_watchdog_trip(&sim, last_hb.unwrap());
    // Braked from there with the full brake, stopped short of over-travel.
    assert!(sim.rig.plant().at_rest());
    assert!(sim.rig.plant().position_m < sim.rig.config().sled.over_travel_m);
    assert_eq!(sim.rig.sled().state(), SledState::Safe);
    assert!(!sim.rig.sled().faults().over_travel);
}

#[test]
fn watchdog_in_idle_once_a_host_was_heard_and_never_before() {
    // No host at all: the sled waits in Idle, as a rig does before the host starts.
    let mut sim = Sim::new(config_with(&[], 2));
    let mut nobody = ScriptHost::default();
    nobody.heartbeat = false;
    sim.run_host(&mut nobody, 1000);
    assert_eq!(sim.rig.sled().state(), SledState::Idle);
    // A host that heartbeats for a while, then stops.
    let mut h = ScriptHost::default();
    sim.run_host(&mut h, 300);
    assert_eq!(sim.rig.sled().state(), SledState::Idle);
    h.heartbeat = false;
    let last = h.last_hb_rx.unwrap();
    sim.run_host(&mut h, 100);
    assert_watchdog_trip(&sim, last);
}

#[test]
fn a_stuck_heartbeat_counter_counts_as_no_heartbeat() {
    let mut sim = Sim::new(config_with(&[], 3));
    let mut h = ScriptHost::default();
    sim.run_host(&mut h, 300);
    // From now on every heartbeat repeats the last counter.
    h.stuck_counter = true;
    let first_repeat = h.last_hb_rx.unwrap();
    sim.run_host(&mut h, 120);
    assert!(
        h.last_hb_rx.unwrap() > first_repeat + Duration::from_millis(50),
        "still sending"
    );
    assert_watchdog_trip(&sim, first_repeat);
}

#[test]
fn fire_without_arm_is_refused_and_nothing_moves() {
    let mut sim = Sim::new(config_with(&[], 1));
    let mut h = ScriptHost::default();
    let upload = ProfileUpload::new(&profile_of("fig17:3"), 1000).unwrap();
    let token = test_token(b"standard", upload.crc());
    assert!(sim.run_host_until(&mut h, 500, |h| {
        h.status.is_some_and(|s| s.state == SledState::Idle)
    }));
    h.upload(&upload);
    assert!(sim.run_host_until(&mut h, 1000, |h| h.status.is_some_and(|s| s.profile_loaded)));
    // The host even says Armed; the sled was never armed.
    h.state = HostState::Armed;
    sim.run_host(&mut h, 20);
    let before = h.status.unwrap();
    h.send(
        h.host
            .fire(token, before.arm_session, h.status.unwrap().challenge)
            .unwrap(),
    );
    sim.run_host(&mut h, 1000);
    let st = h.status.unwrap();
    assert_eq!(st.state, SledState::Idle);
    assert_eq!(st.last_reject, RejectReason::NotArmed);
    assert_eq!(st.reject_count, before.reject_count.wrapping_add(1));
    assert_eq!(sim.rig.sled().fired_at(), None);
    assert!(sim.rig.plant().at_rest() && sim.rig.plant().position_m == 0.0);
    assert_eq!(sim.rig.plant_input().valve_cmd, 0.0);
}

#[test]
fn a_stale_token_or_session_is_refused_and_the_right_one_fires() {
    let mut sim = Sim::new(config_with(&[], 1));
    let mut h = ScriptHost::default();
    let upload = ProfileUpload::new(&profile_of("fig17:3"), 1000).unwrap();
    let token = test_token(b"standard", upload.crc());
    armed(&mut sim, &mut h, &upload, token);
    let session = h.status.unwrap().arm_session;
    // The token of the previous test definition (another test, same profile).
    let stale = test_token(b"yesterday's test", upload.crc());
    assert_ne!(stale, token);
    h.send(
        h.host
            .fire(stale, session, h.status.unwrap().challenge)
            .unwrap(),
    );
    sim.run_host(&mut h, 200);
    let st = h.status.unwrap();
    assert_eq!(
        (st.state, st.last_reject),
        (SledState::Armed, RejectReason::BadToken)
    );
    // The right token with the previous arming's session.
    h.send(
        h.host
            .fire(token, session.wrapping_sub(1), h.status.unwrap().challenge)
            .unwrap(),
    );
    sim.run_host(&mut h, 200);
    let st = h.status.unwrap();
    assert_eq!(
        (st.state, st.last_reject),
        (SledState::Armed, RejectReason::BadSession)
    );
    assert_eq!(sim.rig.sled().fired_at(), None);
    assert!(sim.rig.plant().position_m == 0.0);
    // Both right: it fires (so the refusals above were about the token and session).
    h.send(
        h.host
            .fire(token, session, h.status.unwrap().challenge)
            .unwrap(),
    );
    assert!(sim.run_host_until(&mut h, 50, |h| {
        h.status.is_some_and(|s| s.state == SledState::Firing)
    }));
    assert!(sim.rig.sled().fired_at().is_some());
}

#[test]
fn no_fire_after_the_arm_window() {
    let mut sim = Sim::new(config_with(&[], 1));
    let mut h = ScriptHost::default();
    let upload = ProfileUpload::new(&profile_of("fig17:3"), 1000).unwrap();
    let token = test_token(b"standard", upload.crc());
    assert!(sim.run_host_until(&mut h, 500, |h| {
        h.status.is_some_and(|s| s.state == SledState::Idle)
    }));
    h.upload(&upload);
    assert!(sim.run_host_until(&mut h, 1000, |h| h.status.is_some_and(|s| s.profile_loaded)));
    h.send(
        h.host
            .arm(token, upload.crc(), 1, h.status.unwrap().challenge)
            .unwrap(),
    );
    assert!(sim.run_host_until(&mut h, 100, |h| {
        h.status.is_some_and(|s| s.state == SledState::Armed)
    }));
    let session = h.status.unwrap().arm_session;
    h.state = HostState::Armed;
    // The window closes by itself: back to Idle.
    assert!(sim.run_host_until(&mut h, 1100, |h| {
        h.status.is_some_and(|s| s.state == SledState::Idle)
    }));
    h.send(
        h.host
            .fire(token, session, h.status.unwrap().challenge)
            .unwrap(),
    );
    sim.run_host(&mut h, 500);
    let st = h.status.unwrap();
    assert_eq!(st.state, SledState::Idle);
    assert_eq!(st.last_reject, RejectReason::NotArmed);
    assert_eq!(sim.rig.sled().fired_at(), None);
    assert!(sim.rig.plant().position_m == 0.0);
}

/// The host frame ids of the DBC.
const HOST_IDS: [u16; 10] = [
    0x010, 0x020, 0x021, 0x022, 0x023, 0x030, 0x040, 0x050, 0x060, 0x1F0,
];

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]

    /// An armed sled, a host that says Armed, and arbitrary frames on every
    /// host id (malformed, wrong length, random E2E, tokens and sessions):
    /// nothing fires and nothing panics.
    #[test]
    fn arbitrary_host_frames_never_fire_an_armed_sled(
        junk in proptest::collection::vec(
            (0usize..HOST_IDS.len(), proptest::collection::vec(proptest::prelude::any::<u8>(), 0..=64)),
            1..80,
        )
    ) {
        let mut sim = Sim::new(config_with(&[], 1));
        let mut h = ScriptHost::default();
        let upload = ProfileUpload::new(&profile_of("fig17:3"), 1000).unwrap();
        armed(&mut sim, &mut h, &upload, test_token(b"standard", upload.crc()));
        for (i, data) in &junk {
            let id = sled_can::CanId::standard(HOST_IDS[*i]).unwrap();
            let f = if data.len() <= 8 {
                sled_can::Frame::classic(id, data).unwrap()
            } else {
                sled_can::Frame::fd_padded(id, data, true).unwrap()
            };
            h.send(f);
        }
        sim.run_host(&mut h, junk.len() as u64 + 50);
        proptest::prop_assert_eq!(sim.rig.sled().fired_at(), None);
        proptest::prop_assert!(sim.rig.plant().position_m == 0.0);
        proptest::prop_assert!(sim.rig.plant_input().valve_cmd == 0.0);
    }
}
