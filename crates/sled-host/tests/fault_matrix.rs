//! The fault matrix of docs/safety.md with the real host: the supervisor and
//! engines of `sled_host` and the mock rig on the deterministic
//! co-simulation, a fault injected at a set time after the fire, and the
//! measured time from the fault to the sled node's Safe. On one simulated
//! clock, these never flake and give the same figures on every machine.
//!
//! A [`Probe`] node sits on the bus like a bus analyser: it sees the host's
//! `HOST_Fire`, applies its fault a set time later, and notes when the sled
//! first announces Safe in `SLED_Status`.
#![allow(clippy::unwrap_used)]

use std::sync::{Arc, Mutex};
use std::time::Duration;

use sled_can::clock::Timestamp;
use sled_can::sim::SimNode;
use sled_can::vbus::{BusConfig, BusFaults, Vbus};
use sled_can::{Frame, Transport};
mod common;

use common::{mock_config, plan, plan_with_window};
use sled_host::cosim::CoSim;
use sled_host::plan::Plan;
use sled_host::runner::{Outcome, Quiet, RunOptions, ShotResult, run_shot_cosim};
use sled_mock::runner::SimRig;
use sled_protocol::CanMessage;
use sled_protocol::msg::{HostArm, HostFire, SledState, SledStatus};
use sled_protocol::secoc::RigKey;

/// What a probe does to the world once, `after` the fire.
type Act = Box<dyn FnMut(&Vbus, &mut dyn Transport, &Seen) + Send>;

/// What a probe saw, shared with the test.
#[derive(Debug, Default, Clone)]
struct Seen {
    fire_ns: Option<u64>,
    /// When the sled first said Armed.
    armed_ns: Option<u64>,
    fault_ns: Option<u64>,
    safe_ns: Option<u64>,
    /// HOST_Fire and HOST_Arm frames seen on the wire (the host's and any
    /// other sender's).
    fires: Vec<Frame>,
    arms: Vec<Frame>,
    /// The sled's Firing announcements (rising edges).
    firing_edges: u32,
    /// Every frame seen after the fire (for a probe that resends them).
    all: Vec<Frame>,
    /// The sled's newest status.
    status: Option<SledStatus>,
    last_state: Option<SledState>,
}

struct Probe {
    bus: Arc<Vbus>,
    member: Box<dyn Transport>,
    next: Timestamp,
    after: Duration,
    /// Acts again every `repeat` after the first (a rogue host's retries).
    repeat: Option<Duration>,
    /// Counts `after` from the sled's first Armed instead of the fire.
    on_arm: bool,
    act: Act,
    seen: Arc<Mutex<Seen>>,
}

impl std::fmt::Debug for Probe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Probe").finish_non_exhaustive()
    }
}

impl SimNode for Probe {
    fn next_wake(&self) -> Timestamp {
        self.next
    }

    fn wake(&mut self, now: Timestamp) -> Result<(), String> {
        let t = now.as_nanos();
        let mut seen = self.seen.lock().unwrap();
        while let Ok(Some(r)) = self.member.try_recv() {
            let f = r.frame;
            if seen.fire_ns.is_some() || f.id() == HostFire::ID {
                seen.all.push(f);
            }
            if f.id() == HostFire::ID {
                seen.fires.push(f);
                seen.fire_ns.get_or_insert(r.timestamp.as_nanos());
            } else if f.id() == HostArm::ID {
                seen.arms.push(f);
            } else if f.id() == SledStatus::ID
                && let Ok(st) = SledStatus::from_frame(&f)
            {
                if st.state == SledState::Armed {
                    seen.armed_ns.get_or_insert(r.timestamp.as_nanos());
                }
                if st.state == SledState::Firing && seen.last_state != Some(SledState::Firing) {
                    seen.firing_edges += 1;
                }
                if st.state == SledState::Safe && seen.fire_ns.is_some() {
                    seen.safe_ns.get_or_insert(r.timestamp.as_nanos());
                }
                seen.last_state = Some(st.state);
                seen.status = Some(st);
            }
        }
        let reference = if self.on_arm {
            seen.armed_ns
        } else {
            seen.fire_ns
        };
        let due = match (reference, seen.fault_ns, self.repeat) {
            (Some(fire), None, _) => t >= fire + self.after.as_nanos() as u64,
            (Some(_), Some(last), Some(every)) => t >= last + every.as_nanos() as u64,
            _ => false,
        };
        if due {
            if seen.fault_ns.is_none() {
                seen.fault_ns = Some(t);
            } else {
                seen.fault_ns = Some(t.max(seen.fault_ns.unwrap_or(0)));
            }
            (self.act)(&self.bus, self.member.as_mut(), &seen);
        }
        self.next = Timestamp::from_nanos(t + 100_000);
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// The rig, wrapped so a test can kill it: once `kill_after` has passed
/// since the sled first said Firing, it is never woken again (its node
/// boards lose power: not a frame more, not even a Safe).
#[derive(Debug)]
struct Killable {
    rig: SimRig,
    kill_after: Option<Duration>,
    firing_since: Option<u64>,
    dead: bool,
}

impl SimNode for Killable {
    fn next_wake(&self) -> Timestamp {
        self.rig.next_wake()
    }

    fn wake(&mut self, now: Timestamp) -> Result<(), String> {
        let t = now.as_nanos();
        if let (Some(k), Some(since)) = (self.kill_after, self.firing_since)
            && t >= since + k.as_nanos() as u64
        {
            self.dead = true;
        }
        if self.dead {
            // Dead boards: the time still passes for it, nothing is sent.
            let _ = now;
            return Err("killed".into());
        }
        self.rig.wake(now)?;
        if self.firing_since.is_none() && self.rig.rig().sled().state() == SledState::Firing {
            self.firing_since = Some(t);
        }
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

struct Fault {
    /// Bus faults from before the shot on.
    from_start: BusFaults,
    /// `after` counts from the sled's first Armed, not the fire.
    on_arm: bool,
    /// The mock rig's own fault specs (`sledctl mock-rig --fault`).
    mock: Vec<&'static str>,
    after: Duration,
    repeat: Option<Duration>,
    act: Act,
    kill_rig_after: Option<Duration>,
}

impl Fault {
    fn none() -> Fault {
        Fault {
            from_start: BusFaults::default(),
            on_arm: false,
            mock: Vec::new(),
            after: Duration::from_secs(3600),
            repeat: None,
            act: Box::new(|_, _, _| {}),
            kill_rig_after: None,
        }
    }
    fn at(
        after: Duration,
        act: impl FnMut(&Vbus, &mut dyn Transport, &Seen) + Send + 'static,
    ) -> Fault {
        Fault {
            after,
            act: Box::new(act),
            ..Fault::none()
        }
    }
}

struct Flown {
    result: ShotResult,
    seen: Seen,
    world: CoSim,
    _dir: tempfile::TempDir,
}

impl Flown {
    fn rig(&self) -> &SimRig {
        &self.world.nodes()[0]
            .as_any()
            .downcast_ref::<Killable>()
            .unwrap()
            .rig
    }
    /// Fault to the sled's first Safe after it, ms.
    fn time_to_safe_ms(&self) -> f64 {
        let (f, s) = (self.seen.fault_ns.unwrap(), self.seen.safe_ns.unwrap());
        (s as f64 - f as f64) * 1e-6
    }
    fn assert_completed(&self) {
        assert_eq!(
            self.result.outcome,
            Outcome::Completed,
            "{:?}",
            self.result.warnings
        );
    }
    fn abort_reason(&self) -> String {
        match &self.result.outcome {
            Outcome::Aborted { reason } => reason.clone(),
            o => panic!("expected an abort, got {o:?}: {:?}", self.result.warnings),
        }
    }
}

/// Flies the standard test on the mock rig with `fault`; the rig is member
/// 0 of the bus, the probe member 1, the host's members 2, 3 and 4.
fn fly(seed: u64, fault: Fault) -> Flown {
    fly_with(seed, fault, |_| {})
}

/// [`fly`], with `setup` applied to the world before the shot.
fn fly_with(seed: u64, fault: Fault, setup: impl FnOnce(&mut CoSim)) -> Flown {
    fly_plan(seed, fault, setup, &plan(), 3.0)
}

/// [`fly_with`] for a given plan and countdown, s.
fn fly_plan(
    seed: u64,
    fault: Fault,
    setup: impl FnOnce(&mut CoSim),
    plan: &Plan,
    countdown_s: f64,
) -> Flown {
    let cfg = mock_config(seed, &fault.mock, true);
    let mut w = CoSim::new(BusConfig::default()).unwrap();
    w.bus().set_faults(fault.from_start);
    let member = w.join().unwrap();
    let sim_rig = SimRig::new(cfg, member, w.clock().now()).unwrap();
    w.add_node(Box::new(Killable {
        rig: sim_rig,
        kill_after: fault.kill_rig_after,
        firing_since: None,
        dead: false,
    }));
    let seen = Arc::new(Mutex::new(Seen::default()));
    let probe = Probe {
        bus: w.bus().clone(),
        member: w.join().unwrap(),
        next: w.clock().now(),
        after: fault.after,
        repeat: fault.repeat,
        on_arm: fault.on_arm,
        act: fault.act,
        seen: seen.clone(),
    };
    w.add_node(Box::new(probe));
    setup(&mut w);
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out_dir: dir.path().to_path_buf(),
        yes: true,
        record_id: Some("fault".into()),
        countdown_s,
        ..RunOptions::default()
    };
    let result = run_shot_cosim(plan, &opts, &mut w, &mut Quiet).unwrap();
    let seen = seen.lock().unwrap().clone();
    Flown {
        result,
        seen,
        world: w,
        _dir: dir,
    }
}

const HOST_MEMBERS: [usize; 3] = [2, 3, 4];

#[test]
fn a_clean_bus_completes_and_fires_once() {
    let f = fly(11, Fault::none());
    f.assert_completed();
    assert_eq!(f.seen.firing_edges, 1);
    assert_eq!(f.seen.fires.len(), 1, "one HOST_Fire on the wire");
}

#[test]
fn bus_off_on_the_host_interface_mid_pulse_takes_the_sled_safe_by_its_watchdog() {
    let f = fly(
        12,
        Fault::at(Duration::from_millis(50), |bus, _, _| {
            for m in HOST_MEMBERS {
                bus.set_bus_off(m, None).unwrap();
            }
        }),
    );
    // The host hears nothing more (its controller is off the bus): it
    // aborts on the sled's silence; the sled stops on its own watchdog.
    assert!(
        f.abort_reason().contains("heartbeat lost"),
        "{}",
        f.abort_reason()
    );
    let ms = f.time_to_safe_ms();
    // The rig's watchdog is 50 ms (rig-config/rigs/mock.toml).
    // It counts from the last host heartbeat it heard (every 10 ms), so
    // the sled is safe 40-60 ms after the fault, plus one status period.
    assert!((35.0..=75.0).contains(&ms), "safe {ms} ms after bus-off");
    assert_eq!(f.rig().rig().sled().state(), SledState::Safe);
    eprintln!("bus-off → safe in {ms:.1} ms");
}

/// Frame loss on the whole bus from the start (one-shot: a lost frame is
/// lost for every receiver). The bus's loss draws are deterministic, so
/// each loss rate gives one fixed pattern: at 5 % the pattern takes the
/// HOST_Fire frame itself, at 6 % it does not.
fn lossy(loss: f64) -> Flown {
    let f = fly(
        13,
        Fault {
            from_start: BusFaults {
                loss,
                error_rate: 0.0,
            },
            ..Fault::none()
        },
    );
    // Whatever a lost frame costs, the sled fires at most once and ends
    // safe, and the loss is counted where data came in.
    let state = f.rig().rig().sled().state();
    assert_eq!(state, SledState::Safe, "sled {state}");
    assert!(f.seen.firing_edges <= 1);
    let gaps = f.result.missing_samples.as_ref().unwrap();
    let sled = gaps.streams.iter().find(|s| s.node == "sled").unwrap();
    let lost = sled.missing_by_sequence as f64 / (sled.received + sled.missing_by_sequence) as f64;
    assert!(
        (0.5 * loss..2.0 * loss).contains(&lost),
        "sled stream {:.1} % missing at {:.0} % loss",
        lost * 100.0,
        loss * 100.0
    );
    f
}

#[test]
fn frame_loss_is_counted_a_lost_fire_aborts_and_a_lossy_pulse_is_not_accepted() {
    // 5 %: the fire is lost; the host never repeats a fire (its nonce is
    // one-use and a late fire would shift t = 0), so the shot is aborted
    // and the armed sled commanded safe.
    let f = lossy(0.05);
    assert!(
        f.seen.fires.is_empty(),
        "HOST_Fire was lost for every receiver"
    );
    assert!(
        f.abort_reason()
            .contains("did not start firing after HOST_Fire"),
        "{}",
        f.abort_reason()
    );
    assert_eq!(f.seen.firing_edges, 0);
    // 6 %: the shot flies and completes; its pulse, with 6 % of its
    // samples missing, is marked invalid and not accepted.
    let f = lossy(0.06);
    f.assert_completed();
    assert_eq!(f.seen.firing_edges, 1);
    let verdict = f.result.acceptance.as_ref().unwrap();
    assert!(!verdict.passed, "{verdict:?}");
    // Not accepted because the data are missing, whatever the checks say.
    assert!(
        verdict
            .invalid
            .as_deref()
            .is_some_and(|w| w.contains("missing")),
        "{verdict:?}"
    );
}

#[test]
fn an_error_frame_burst_of_30_ms_is_ridden_through() {
    let f = fly(
        14,
        Fault {
            from_start: BusFaults::default(),
            on_arm: false,
            mock: Vec::new(),
            after: Duration::from_millis(40),
            repeat: Some(Duration::from_millis(30)),
            act: Box::new({
                let mut n = 0;
                move |bus: &Vbus, _: &mut dyn Transport, _: &Seen| {
                    // On at the first act, off at the second.
                    n += 1;
                    bus.set_faults(BusFaults {
                        loss: 0.0,
                        error_rate: if n == 1 { 0.9 } else { 0.0 },
                    });
                }
            }),
            kill_rig_after: None,
        },
    );
    f.assert_completed();
    assert!(f.world.bus().stats().error_frames > 10);
}

#[test]
fn a_second_host_cannot_arm_or_fire_and_the_shot_fires_once() {
    // A second program on the bus: from the moment the sled is armed, every
    // 20 ms, it replays every HOST_Arm and HOST_Fire it saw and sends arms
    // and fires of its own under a wrong key; so forged fires reach an armed
    // sled in the countdown, and replayed fires a sled that has fired.
    let wrong = RigKey::from_bytes([7u8; 16]);
    let sent = Arc::new(std::sync::atomic::AtomicU32::new(0));
    let counter = sent.clone();
    let f = fly(
        15,
        Fault {
            after: Duration::from_millis(1),
            repeat: Some(Duration::from_millis(20)),
            act: Box::new(move |_bus: &Vbus, me: &mut dyn Transport, seen: &Seen| {
                let arm = HostArm::signed(&wrong, 0x92e9_03a9, 0, 30, 0).unwrap();
                let fire = HostFire::signed(&wrong, 0x92e9_03a9, 1, 0).unwrap();
                let mut frames = vec![arm.to_frame().unwrap(), fire.to_frame().unwrap()];
                frames.extend(seen.arms.iter().chain(&seen.fires).copied());
                for fr in &frames {
                    if me.send(fr).is_ok() {
                        counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                }
            }),
            kill_rig_after: None,
            from_start: BusFaults::default(),
            on_arm: true,
            mock: Vec::new(),
        },
    );
    f.assert_completed();
    assert_eq!(f.seen.firing_edges, 1, "the sled fired exactly once");
    let sent = sent.load(std::sync::atomic::Ordering::Relaxed);
    assert!(
        sent > 100,
        "the second host sent {sent} arm and fire frames"
    );
    let refused = |what: &str| {
        f.rig()
            .events()
            .iter()
            .filter(|e| e.text.contains(what))
            .count()
    };
    assert!(refused("refused arm: BadMac") > 10 && refused("refused fire: BadMac") > 10);
    assert!(
        refused("refused fire: NotArmed") > 10,
        "replayed fires after the shot's fire"
    );
    assert!(refused("refused arm: BadChallenge") > 10, "replayed arms");
}

#[test]
fn the_rig_killed_mid_pulse_is_lost_by_the_host_which_says_the_sled_is_unconfirmed() {
    let f = fly(
        16,
        Fault {
            kill_rig_after: Some(Duration::from_millis(80)),
            ..Fault::none()
        },
    );
    assert!(
        f.abort_reason().contains("heartbeat lost: sled"),
        "{}",
        f.abort_reason()
    );
    let confirmation = f.result.safe_confirmation.clone().unwrap_or_default();
    assert!(
        confirmation.starts_with("NO confirmation"),
        "{confirmation}"
    );
}

#[test]
fn a_60_ms_stall_of_the_host_control_loop_mid_pulse_trips_the_sled_watchdog_first() {
    // The stall starts 100 ms after the fire; the probe's "fault" time is
    // set to the same instant so the time to safe is measured from it.
    let mut f = {
        let mut fault = Fault::at(Duration::from_millis(100), |_, _, _| {});
        fault.repeat = None;
        fly_with(17, fault, |w| {
            w.stall_control_after_fire(Duration::from_millis(100), Duration::from_millis(60));
        })
    };
    // Without heartbeats for 60 ms the sled's own 50 ms watchdog acts
    // first; the host, back, finds the sled safe and aborts on that.
    let ms = f.time_to_safe_ms();
    assert!(
        (40.0..=60.0).contains(&ms),
        "safe {ms} ms after the stall began"
    );
    let why = f.abort_reason();
    assert!(why.contains("sled went safe"), "{why}");
    let timing = f.result.loop_timing.take().unwrap();
    assert!(timing.missed >= 50, "{timing:?}");
    eprintln!("stall → safe in {ms:.1} ms; {why}");
}

/// The supervisor's own bus member goes bus-off while the sled is armed:
/// when the arm window runs out its disarm request cannot be sent. The
/// failure is said (not dropped), and the sled, left armed, still cannot
/// fire: the host heartbeat (from the control loop's member) no longer says
/// Armed, and the sled's own arm window ends its arming.
#[test]
fn a_disarm_that_cannot_be_sent_is_said_and_the_sled_still_cannot_fire() {
    const SUPERVISOR: usize = 4;
    let plan = plan_with_window(Some(2.0));
    let token = plan.token;
    // 0.5 s after the arm the supervisor's member goes bus-off; from 2.1 s
    // after the arm (the window has run out) a correctly signed HOST_Fire
    // with the sled's current session and nonce goes out every 100 ms: a
    // host (or anyone with the key) firing after the arm window.
    let mut acts = 0u32;
    let mut fault = Fault::at(Duration::from_millis(500), move |bus, me, seen| {
        acts += 1;
        if acts == 1 {
            bus.set_bus_off(SUPERVISOR, None).unwrap();
        } else if acts >= 17
            && let Some(st) = &seen.status
        {
            let fire =
                HostFire::signed(&RigKey::TEST, token, st.arm_session, st.challenge).unwrap();
            let _ = me.send(&fire.to_frame().unwrap());
        }
    });
    fault.on_arm = true;
    fault.repeat = Some(Duration::from_millis(100));
    // Armed about 1 s into a 5 s countdown; the window is 2 s.
    let f = fly_plan(18, fault, |_| {}, &plan, 5.0);
    assert!(f.seen.fault_ns.is_some(), "the fault was applied");
    let why = f.abort_reason();
    assert!(why.contains("arm window expired"), "{why}");
    assert!(
        f.result
            .warnings
            .iter()
            .any(|w| w.contains("could not send the disarm request")),
        "{:?}",
        f.result.warnings
    );
    assert_eq!(f.seen.firing_edges, 0, "never fired");
    let refused = f
        .rig()
        .events()
        .iter()
        .filter(|e| e.text.contains("refused fire: NotArmed"))
        .count();
    assert!(
        refused >= 2,
        "the late signed fires were refused: {:?}",
        f.rig().events()
    );
    let state = f.rig().rig().sled().state();
    assert!(
        matches!(state, SledState::Idle | SledState::Safe),
        "sled {state}"
    );
}

/// A DAQ node reboots 100 ms after the fire: its heartbeat says Init, its
/// counters and clock restart. The control loop aborts in the tick that
/// heartbeat arrives; the sled is commanded safe and confirms.
#[test]
fn a_daq_node_rebooting_mid_pulse_aborts_the_shot_and_the_sled_confirms_safe() {
    let f = fly(
        19,
        Fault {
            // The probe marks the reboot's instant, 100 ms after the fire.
            after: Duration::from_millis(100),
            mock: vec!["seat_daq:reboot@100ms"],
            ..Fault::none()
        },
    );
    let why = f.abort_reason();
    assert!(
        why.contains("seat_daq") && why.contains("stopped streaming mid-shot"),
        "{why}"
    );
    assert_eq!(
        f.result.safe_confirmation.as_deref(),
        Some("the sled confirmed Safe")
    );
    let ms = f.time_to_safe_ms();
    // Seen at the node's next heartbeat, then one control tick and the
    // sled's next status.
    assert!(ms < 150.0, "safe {ms} ms after the reboot");
    eprintln!("DAQ reboot → safe in {ms:.1} ms; {why}");
}

/// A DAQ node's clock jumps 5 ms ahead mid-pulse: the samples keep coming
/// at the same pace, so it is a clock jump, not lost data. The shot
/// completes, the jump is counted, and no sample is called missing.
#[test]
fn a_node_clock_jump_mid_pulse_is_counted_as_a_jump_not_as_loss() {
    let f = fly(
        20,
        Fault {
            mock: vec!["dummy_daq:clock_jump=5ms@100ms"],
            ..Fault::none()
        },
    );
    f.assert_completed();
    let gaps = f.result.missing_samples.as_ref().unwrap();
    let dummy = gaps.streams.iter().find(|s| s.node == "dummy_daq").unwrap();
    assert!(dummy.clock_jumps >= 1, "{dummy:?}");
    assert_eq!(
        dummy.missing_by_sequence + dummy.missing_by_time,
        0,
        "{dummy:?}"
    );
    assert!(f.result.acceptance.as_ref().is_some_and(|v| v.passed));
}

/// Every frame on the bus duplicated from the fire on: a second copy of each
/// frame anyone sends (the host's arm, fire, heartbeats and setpoints, the
/// sled's status and motion, the DAQ blocks) is sent again by another
/// member 0.1-0.2 ms later, so each receiver sees it twice, out of order
/// with the frames in between. The sled fires once, the host counts the
/// duplicates and records each sample once, and the shot completes.
#[test]
fn every_frame_duplicated_fires_once_and_records_each_sample_once() {
    let f = fly(
        21,
        Fault {
            after: Duration::ZERO,
            repeat: Some(Duration::from_micros(100)),
            act: Box::new({
                let mut sent = 0usize;
                move |_bus: &Vbus, me: &mut dyn Transport, seen: &Seen| {
                    // The probe keeps what it saw; resend what is new.
                    for fr in seen.all.iter().skip(sent) {
                        let _ = me.send(fr);
                    }
                    sent = seen.all.len();
                }
            }),
            ..Fault::none()
        },
    );
    f.assert_completed();
    assert_eq!(f.seen.firing_edges, 1);
    let gaps = f.result.missing_samples.as_ref().unwrap();
    for s in &gaps.streams {
        if s.node != "sled" {
            assert!(s.duplicates > 100, "{s:?}");
        }
        assert_eq!(s.missing_by_sequence + s.missing_by_time, 0, "{s:?}");
    }
    // Each sample once in the record.
    let rec = sled_record::Record::open(f.result.record.as_ref().unwrap()).unwrap();
    let belt = rec.series("belt_load").unwrap();
    assert!(
        belt.time_s.windows(2).all(|w| w[1] > w[0]),
        "belt_load times strictly increase"
    );
}

/// The dummy DAQ node off the bus for 120 ms mid-pulse: more than half its
/// 8-bit block counter's range (about 171 blocks) goes by unseen. The hole
/// is counted as missing samples (it was once taken for duplicates and
/// dropped), and the shot is not accepted on those data.
#[test]
fn a_daq_node_off_the_bus_for_120_ms_leaves_a_counted_hole() {
    let f = fly(
        22,
        Fault {
            mock: vec!["dummy_daq:bus_off@100ms+120ms"],
            ..Fault::none()
        },
    );
    let gaps = f.result.missing_samples.as_ref().unwrap();
    let dummy = gaps.streams.iter().find(|s| s.node == "dummy_daq").unwrap();
    let missing = dummy.missing_by_sequence + dummy.missing_by_time;
    // 120 ms at 10 kHz, give or take the blocks in flight at either end.
    assert!((1100..=1300).contains(&missing), "{dummy:?}");
    assert_eq!(dummy.duplicates, 0, "{dummy:?}");
    if let Some(v) = &f.result.acceptance {
        assert!(!v.passed && v.invalid.is_some(), "{v:?}");
    }
    let state = f.rig().rig().sled().state();
    assert!(matches!(state, SledState::Safe), "sled {state}");
}
