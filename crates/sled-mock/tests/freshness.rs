//! Fresh, authenticated arming on the rig's step function: a record of a
//! real shot played into a rig never arms or fires it (another boot, or the
//! same rig later); a second host without the rig key cannot arm or fire;
//! forged arm and fire frames never fire; the right host still fires.
//!
//! The challenges come from the OS random source here, as on a real rig:
//! the rig's seed (noise, clocks) is the same for both boots and must not
//! make the challenges repeat.
#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

mod common;

use common::*;
use sled_can::Frame;
use sled_can::clock::Timestamp;
use sled_mock::driver::{Host, ShotDriver};
use sled_protocol::CanMessage;
use sled_protocol::integrity::{e2e_crc8, test_token};
use sled_protocol::msg::{
    AbortReason, HostArm, HostFire, HostState, RejectReason, ResetScope, SledState, SledStatus,
};
use sled_protocol::profile::ProfileUpload;
use sled_protocol::secoc::RigKey;

/// Runs the standard shot with a driver and returns every frame the host
/// sent, with the millisecond step it went out in.
fn recorded_shot(sim: &mut Sim) -> Vec<(u64, Frame)> {
    let mut d = ShotDriver::new(&profile_of("fig17:3"), 1000, b"standard").unwrap();
    let mut sent = Vec::new();
    for step in 0..6000u64 {
        sim.step(&mut |t, rx| {
            let out = d.step(t, rx).unwrap();
            sent.extend(out.iter().map(|f| (step, *f)));
            out
        });
        if matches!(d.phase, sled_mock::driver::Phase::Done) {
            break;
        }
    }
    assert_eq!(
        d.phase,
        sled_mock::driver::Phase::Done,
        "{:?}",
        d.why_failed
    );
    sent
}

/// Plays `frames` into `sim` at their recorded steps (as `replay --to-bus
/// --include-host-commands` would, host heartbeats saying Armed included).
fn play(sim: &mut Sim, frames: &[(u64, Frame)]) {
    let last = frames.last().map_or(0, |(s, _)| *s);
    let mut i = 0;
    for step in 0..=last + 500 {
        sim.step(&mut |_, _| {
            let mut out = Vec::new();
            while i < frames.len() && frames[i].0 == step {
                out.push(frames[i].1);
                i += 1;
            }
            out
        });
    }
}

fn statuses(sim: &Sim, after: Timestamp) -> Vec<SledStatus> {
    sim.frames_of::<SledStatus>()
        .into_iter()
        .filter(|(t, _)| *t > after)
        .map(|(_, s)| s)
        .collect()
}

fn count<M: CanMessage>(frames: &[(u64, Frame)]) -> usize {
    frames.iter().filter(|(_, f)| f.id() == M::ID).count()
}

/// Asserts the sled never armed or moved after `after`, and refused an arm
/// as stale.
fn assert_never_armed(sim: &Sim, after: Timestamp) {
    let st = statuses(sim, after);
    assert!(!st.is_empty());
    assert!(
        st.iter().all(|s| !matches!(
            s.state,
            SledState::Armed | SledState::Firing | SledState::Braking
        )),
        "the replay armed the sled"
    );
    assert!(
        st.iter()
            .any(|s| s.last_reject == RejectReason::BadChallenge),
        "no stale-challenge refusal: {:?}",
        st.last().map(|s| s.last_reject)
    );
    assert!(sim.rig.plant().at_rest() && sim.rig.plant().position_m == 0.0);
}

#[test]
fn a_recorded_shot_replayed_into_a_fresh_rig_never_arms_or_fires() {
    let mut first = Sim::new(config_with(&[], 1));
    let record = recorded_shot(&mut first);
    // The record holds a real arm and fire, and they fired the first rig.
    assert_eq!(
        (count::<HostArm>(&record), count::<HostFire>(&record)),
        (1, 1)
    );
    assert!(first.rig.sled().fired_at().is_some());

    // Another boot of the same rig, same seed: the whole record, played
    // with its timing, upload, heartbeats saying Armed and all.
    let mut fresh = Sim::new(config_with(&[], 1));
    play(&mut fresh, &record);
    assert_eq!(fresh.rig.sled().fired_at(), None);
    assert_never_armed(&fresh, T0);
    // The profile upload is not a command that moves anything: it loaded.
    assert!(fresh.rig.sled().profile().is_some());

    // And another seed.
    let mut other = Sim::new(config_with(&[], 7));
    play(&mut other, &record);
    assert_eq!(other.rig.sled().fired_at(), None);
    assert_never_armed(&other, T0);
}

#[test]
fn a_record_played_back_into_the_rig_it_came_from_never_arms_it_again() {
    let mut sim = Sim::new(config_with(&[], 1));
    let record = recorded_shot(&mut sim);
    assert!(sim.rig.sled().fired_at().is_some());
    // The shot is over; someone resets the sled to Idle (the same boot).
    let mut h = ScriptHost::default();
    let reset = h.host.reset(ResetScope::ClearFaults).unwrap();
    h.send(reset);
    assert!(sim.run_host_until(&mut h, 200, |h| {
        h.status.is_some_and(|s| s.state == SledState::Idle)
    }));
    let from = sim.now;
    play(&mut sim, &record);
    // The reset dropped the shot: a fire would start a new one.
    assert_eq!(sim.rig.sled().fired_at(), None, "fired again");
    assert_never_armed(&sim, from);
}

/// A sled with the standard profile, Idle, and the host `h` heartbeating.
fn idle_with_profile(sim: &mut Sim, h: &mut ScriptHost) -> ProfileUpload {
    let upload = ProfileUpload::new(&profile_of("fig17:3"), 1000).unwrap();
    assert!(sim.run_host_until(h, 500, |h| {
        h.status.is_some_and(|s| s.state == SledState::Idle)
    }));
    h.upload(&upload);
    assert!(sim.run_host_until(h, 1000, |h| h.status.is_some_and(|s| s.profile_loaded)));
    upload
}

fn intruder(key: RigKey) -> Host {
    let mut h = Host::default();
    h.key = key;
    h
}

#[test]
fn a_host_without_the_rig_key_can_neither_arm_nor_fire() {
    let wrong = intruder(RigKey::from_bytes(*b"not the rig key!"));
    let mut sim = Sim::new(config_with(&[], 1));
    let mut h = ScriptHost::default();
    let upload = idle_with_profile(&mut sim, &mut h);
    let token = test_token(b"standard", upload.crc());
    // Arm with everything right but the key: refused, nothing armed.
    let st = h.status.unwrap();
    h.send(wrong.arm(token, upload.crc(), 30, st.challenge).unwrap());
    sim.run_host(&mut h, 50);
    let after = h.status.unwrap();
    assert_eq!(
        (after.state, after.last_reject),
        (SledState::Idle, RejectReason::BadMac)
    );
    // The intruder did not use the challenge up: the live host still arms.
    assert_eq!(after.challenge, st.challenge);
    h.send(
        h.host
            .arm(token, upload.crc(), 30, after.challenge)
            .unwrap(),
    );
    assert!(sim.run_host_until(&mut h, 100, |h| {
        h.status.is_some_and(|s| s.state == SledState::Armed)
    }));
    h.state = HostState::Armed;
    sim.run_host(&mut h, 20);
    // The armed sled: a fire with the right token, session and nonce but
    // the wrong key, then one signed with no key at all (a made-up code).
    let st = h.status.unwrap();
    h.send(wrong.fire(token, st.arm_session, st.challenge).unwrap());
    let mut unsigned =
        HostFire::signed(&RigKey::TEST, token, st.arm_session, st.challenge).unwrap();
    unsigned.mac ^= 0x1;
    h.send(with_e2e(unsigned).to_frame().unwrap());
    sim.run_host(&mut h, 50);
    let after = h.status.unwrap();
    assert_eq!(
        (after.state, after.last_reject),
        (SledState::Armed, RejectReason::BadMac)
    );
    assert_eq!(after.reject_count, st.reject_count.wrapping_add(2));
    assert_eq!(sim.rig.sled().fired_at(), None);
    assert!(sim.rig.plant().position_m == 0.0);
    // The live host, with the key, still fires.
    h.send(h.host.fire(token, st.arm_session, after.challenge).unwrap());
    assert!(sim.run_host_until(&mut h, 50, |h| {
        h.status.is_some_and(|s| s.state == SledState::Firing)
    }));
}

/// `m` with its E2E CRC made right (a forger can always do that).
fn with_e2e<M: CanMessage + Copy>(m: M) -> M {
    let f = m.to_frame().unwrap();
    let mut data = f.data().to_vec();
    let n = data.len();
    data[n - 1] = e2e_crc8(M::ID, &data);
    let f = Frame::fd(M::ID, &data, false).unwrap();
    M::from_frame(&f).unwrap()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]

    /// An armed sled, a host that says Armed, and forged arm and fire
    /// frames: well-formed, right E2E CRC, the announced challenge, session
    /// and token (or arbitrary ones), any code but the right one. Nothing
    /// fires, and the sled stays armed for the live host.
    #[test]
    fn forged_arm_and_fire_frames_never_fire(
        forged in proptest::collection::vec(
            (
                proptest::prelude::any::<bool>(),
                proptest::prelude::any::<bool>(),
                proptest::prelude::any::<u32>(),
                proptest::prelude::any::<u16>(),
                proptest::prelude::any::<u32>(),
                0u64..(1 << 48),
            ),
            1..40,
        )
    ) {
        let mut sim = Sim::new(config_with(&[], 1));
        let mut h = ScriptHost::default();
        let upload = idle_with_profile(&mut sim, &mut h);
        let token = test_token(b"standard", upload.crc());
        h.send(h.host.arm(token, upload.crc(), 30, h.status.unwrap().challenge).unwrap());
        let armed = sim.run_host_until(&mut h, 100, |h| h.status.is_some_and(|s| s.state == SledState::Armed));
        proptest::prop_assert!(armed);
        h.state = HostState::Armed;
        sim.run_host(&mut h, 20);
        let st = h.status.unwrap();
        for (is_fire, echo, tok, session, nonce, mac) in &forged {
            let (tok, session, nonce) = if *echo {
                (token, st.arm_session, st.challenge)
            } else {
                (*tok, *session, *nonce)
            };
            let f = if *is_fire {
                let m = HostFire { token: tok, arm_session: session, fire_nonce: nonce, mac: *mac, e2e_crc: 0 };
                if m.mac_ok(&RigKey::TEST) { continue; }
                with_e2e(m).to_frame().unwrap()
            } else {
                let m = HostArm { token: tok, profile_crc: upload.crc(), arm_window_s: 30, challenge: nonce, mac: *mac, e2e_crc: 0 };
                if m.mac_ok(&RigKey::TEST) { continue; }
                with_e2e(m).to_frame().unwrap()
            };
            h.send(f);
        }
        sim.run_host(&mut h, forged.len() as u64 + 50);
        proptest::prop_assert_eq!(sim.rig.sled().fired_at(), None);
        proptest::prop_assert!(sim.rig.plant().position_m == 0.0);
        let after = h.status.unwrap();
        proptest::prop_assert_eq!(after.state, SledState::Armed);
        proptest::prop_assert_eq!(after.last_reject, RejectReason::BadMac);
        proptest::prop_assert_eq!(after.challenge, st.challenge);
        // The live host fires.
        h.send(h.host.fire(token, st.arm_session, st.challenge).unwrap());
        let fired = sim.run_host_until(&mut h, 50, |h| h.status.is_some_and(|s| s.state == SledState::Firing));
        proptest::prop_assert!(fired);
        let abort = h.host.abort(AbortReason::Operator).unwrap();
        h.send(abort);
        sim.run_host(&mut h, 10);
    }
}

#[test]
fn challenges_differ_between_boots_of_the_same_rig() {
    let status_of = |sim: &mut Sim| {
        let mut h = ScriptHost::default();
        assert!(sim.run_host_until(&mut h, 500, |h| h.status.is_some()));
        h.status.unwrap()
    };
    let a = status_of(&mut Sim::new(config_with(&[], 1)));
    let b = status_of(&mut Sim::new(config_with(&[], 1)));
    assert_ne!(a.challenge, 0);
    // 2^-32 by chance; the same seed must not make them repeat.
    assert_ne!(a.challenge, b.challenge);
}
