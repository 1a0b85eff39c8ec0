//! The control engine's tests: the controller stepped by hand, and its
//! thread on a private bus.

#![allow(clippy::unwrap_used)]
use super::*;
use sled_protocol::Message;
use sled_protocol::msg::{RejectReason, SledState};

const P: u64 = 1_000_000;

fn status(state: SledState, safe_reason: WireReason) -> SledStatusLite {
    SledStatusLite {
        state,
        safe_reason,
        faults: 0,
        interlocks_closed: true,
        profile_loaded: true,
        last_reject: RejectReason::None,
        reject_count: 0,
        arm_session: 7,
        arm_remaining_s: 0.0,
        challenge: 0,
    }
}

/// A fire as the supervisor signs it.
fn test_fire(token: u32, session: u16) -> HostFire {
    HostFire::signed(
        &sled_protocol::secoc::RigKey::TEST,
        token,
        session,
        0x0123_4567,
    )
    .unwrap()
}

/// A 100-sample profile: 20 hold, 30 pulse at 50 m/s², 30 brake, 20 rest.
fn config() -> CtlConfig {
    let mut p = vec![0.0; 20];
    p.extend(std::iter::repeat_n(50.0, 30));
    p.extend(std::iter::repeat_n(-50.0, 30));
    p.extend(std::iter::repeat_n(0.0, 20));
    let mut c = CtlConfig::for_profile(P, p, 20, 50, 80);
    c.limits.max_position_m = 10.0;
    c.limits.max_velocity_mps = 5.0;
    c.watch = vec![("sled".into(), 60 * P)];
    c
}

struct Sim {
    c: Controller,
    t: u64,
    tick: u64,
    v: f64,
    x: f64,
    a: f64,
    sled: SledState,
    frames: Vec<Message>,
    events: Vec<CtlEvent>,
    /// The rig has died: nothing more from it.
    rig_dead: bool,
}

impl Sim {
    fn new(c: CtlConfig) -> Sim {
        Sim {
            c: Controller::new(c),
            t: 1_000 * P,
            tick: 0,
            v: 0.0,
            x: 0.0,
            a: 0.0,
            sled: SledState::Idle,
            frames: vec![],
            events: vec![],
            rig_dead: false,
        }
    }

    /// One tick: the sled reports, the controller decides, the sled
    /// follows the setpoint (a perfect actuator, one tick late).
    fn tick(&mut self) -> Outbox {
        if !self.rig_dead {
            self.c.on_rx(RxToCtl::SledStatus {
                rx_ns: self.t,
                status: status(self.sled, WireReason::None),
            });
            self.c.on_rx(RxToCtl::Motion {
                meas_ns: self.t,
                rx_ns: self.t,
                accel_mps2: self.a,
                velocity_mps: self.v,
                position_m: self.x,
            });
        }
        let mut out = Outbox::default();
        self.c.tick(self.tick, self.t, &mut out);
        for f in out.frames() {
            let m = Message::decode(f).unwrap();
            match m {
                Message::HostFire(_) => self.sled = SledState::Firing,
                Message::HostSetpoint(sp) => self.a = sp.accel_demand_mps2,
                Message::HostAbort(_) => self.sled = SledState::Safe,
                _ => {}
            }
            self.frames.push(m);
        }
        self.events.extend(out.events().copied());
        self.v += self.a * 1e-3;
        self.x += self.v * 1e-3;
        self.t += P;
        self.tick += 1;
        out
    }

    /// Armed, one tick, then fired at once (token 1, session 7).
    fn fired(c: CtlConfig) -> Sim {
        let mut s = Sim::new(c);
        s.command(CtlCommand::SetBaseState(HostState::Armed));
        s.tick();
        s.command(CtlCommand::Fire {
            fire: test_fire(1, 7),
            at_ns: s.t,
        });
        s
    }

    fn command(&mut self, c: CtlCommand) {
        let mut out = Outbox::default();
        self.c.on_command(c, self.t, &mut out);
        for f in out.frames() {
            self.frames.push(Message::decode(f).unwrap());
        }
    }

    fn count(&self, f: impl Fn(&Message) -> bool) -> usize {
        self.frames.iter().filter(|m| f(m)).count()
    }
}

#[test]
fn every_motion_sample_of_a_tick_goes_to_the_lockstep_simulator() {
    let mut s = Sim::new(config());
    s.command(CtlCommand::SetBaseState(HostState::Armed));
    for _ in 0..5 {
        s.tick();
    }
    let at = s.t + 2 * P;
    s.command(CtlCommand::Fire {
        fire: test_fire(0xABCD, 7),
        at_ns: at,
    });
    s.command(CtlCommand::SetBaseState(HostState::Firing));
    let mut fed: Vec<SimInput> = Vec::new();
    for _ in 0..10 {
        // A second, earlier sample arriving late in the same tick (a
        // frame held up on the bus): the simulator must get both, in order.
        s.c.on_rx(RxToCtl::Motion {
            meas_ns: s.t - P / 2,
            rx_ns: s.t,
            accel_mps2: 1.0,
            velocity_mps: 0.0,
            position_m: 0.0,
        });
        let out = s.tick();
        fed.extend(out.sim.iter().flatten().copied());
    }
    assert!(s.events.contains(&CtlEvent::Fired { t0_ns: at }));
    assert!(fed.len() >= 14, "{} inputs: {fed:?}", fed.len());
    assert_eq!(fed.len() % 2, 0, "{fed:?}");
    for pair in fed.chunks(2) {
        assert!(
            (pair[1].t_s - pair[0].t_s - 0.5e-3).abs() < 1e-9,
            "{pair:?}"
        );
    }
    assert!(fed.windows(2).all(|w| w[1].t_s > w[0].t_s), "{fed:?}");
}

#[test]
fn a_whole_shot_fires_on_its_tick_flies_the_profile_and_comes_to_rest() {
    let mut s = Sim::new(config());
    s.command(CtlCommand::SetBaseState(HostState::Armed));
    for _ in 0..5 {
        s.tick();
    }
    assert!(
        s.events
            .contains(&CtlEvent::NodesHealthy { at_ns: 1_000 * P })
    );
    // The fire is planned 13 ms ahead; the supervisor's machine says
    // Firing already, but the heartbeats until the fire must say Armed.
    let at = s.t + 13 * P;
    s.command(CtlCommand::Fire {
        fire: test_fire(0xABCD, 7),
        at_ns: at,
    });
    s.command(CtlCommand::SetBaseState(HostState::Firing));
    for _ in 0..13 {
        s.tick();
        assert_eq!(s.count(|m| matches!(m, Message::HostFire(_))), 0);
    }
    let before_fire: Vec<HostState> = s
        .frames
        .iter()
        .filter_map(|m| match m {
            Message::HostHeartbeat(h) => Some(h.host_state),
            _ => None,
        })
        .collect();
    assert_eq!(
        before_fire.last(),
        Some(&HostState::Armed),
        "{before_fire:?}"
    );
    s.tick();
    assert!(s.events.contains(&CtlEvent::Fired { t0_ns: at }));
    let fire = s
        .frames
        .iter()
        .find_map(|m| match m {
            Message::HostFire(f) => Some(*f),
            _ => None,
        })
        .unwrap();
    assert_eq!((fire.token, fire.arm_session), (0xABCD, 7));
    assert!(fire.e2e_ok());
    for _ in 0..200 {
        s.tick();
        if s.c.phase() == Phase::Done {
            break;
        }
    }
    assert_eq!(s.c.phase(), Phase::Done, "{:?}", s.events);
    for _ in 0..15 {
        s.tick();
    }
    // One setpoint per profile sample, in order, with the right modes.
    let sps: Vec<_> = s
        .frames
        .iter()
        .filter_map(|m| match m {
            Message::HostSetpoint(sp) => Some(*sp),
            _ => None,
        })
        .collect();
    assert!(sps.len() >= 100, "{}", sps.len());
    for (k, sp) in sps.iter().enumerate().take(100) {
        assert_eq!(usize::from(sp.profile_index), k);
        let mode = if k < 50 {
            SetpointMode::Track
        } else if k < 80 {
            SetpointMode::Brake
        } else {
            SetpointMode::Hold
        };
        assert_eq!(sp.mode, mode, "sample {k}");
    }
    for want in [
        |e: &CtlEvent| matches!(e, CtlEvent::FireConfirmed { .. }),
        |e: &CtlEvent| matches!(e, CtlEvent::PulseComplete { .. }),
        |e: &CtlEvent| matches!(e, CtlEvent::SledAtRest { .. }),
    ] {
        assert!(s.events.iter().any(want), "{:?}", s.events);
    }
    assert!(
        !s.events
            .iter()
            .any(|e| matches!(e, CtlEvent::Aborted { .. }))
    );
    // Heartbeats every 10 ms, saying what the host was doing.
    let states: Vec<HostState> = s
        .frames
        .iter()
        .filter_map(|m| match m {
            Message::HostHeartbeat(h) => Some(h.host_state),
            _ => None,
        })
        .collect();
    assert!(states.contains(&HostState::Armed) && states.contains(&HostState::Firing));
    assert!(states.contains(&HostState::Braking) && states.last() == Some(&HostState::Safe));
    assert!(s.count(|m| matches!(m, Message::HostTimeSync(_))) >= 2);
}

/// A shot in flight with one DAQ node whose inputs 1 and 4 are mapped
/// to channels 0 and 1 (inputs 0, 2, 3 unused); `saturated` arrives in
/// that node's heartbeat mid-pulse. Returns the abort, if any.
fn fly_with_saturation(saturated: u8) -> Option<CtlAbort> {
    let mut c = config();
    let mut map = [None; MAX_INPUTS];
    map[1] = Some(0);
    map[4] = Some(1);
    c.input_channel = vec![map];
    let mut s = Sim::fired(c);
    for k in 0..60 {
        if k == 30 {
            s.c.on_rx(RxToCtl::DaqHeartbeat {
                rx_ns: s.t,
                node: 0,
                state: DaqState::Streaming,
                faults: 0,
                saturated,
            });
        }
        s.tick();
    }
    s.events.iter().find_map(|e| match e {
        CtlEvent::Aborted { why, .. } => Some(*why),
        _ => None,
    })
}

#[test]
fn a_saturated_used_channel_aborts_even_behind_a_saturated_unused_input() {
    // Input 0 (unused) and input 4 (channel 1) saturated together: the
    // lowest set bit is the unused one, which must not hide input 4.
    assert_eq!(
        fly_with_saturation(0b1_0001),
        Some(CtlAbort::SaturatedInput { node: 0, input: 4 })
    );
    assert_eq!(
        fly_with_saturation(0b0_0010),
        Some(CtlAbort::SaturatedInput { node: 0, input: 1 })
    );
}

/// Fault matrix, host side: a DAQ node that reboots mid-shot (its
/// heartbeat says Idle again) aborts the shot at once.
#[test]
fn a_daq_node_that_stops_streaming_mid_shot_aborts_it() {
    let mut c = config();
    c.input_channel = vec![[None; MAX_INPUTS]];
    let mut s = Sim::fired(c);
    let beat = |s: &mut Sim, state| {
        s.c.on_rx(RxToCtl::DaqHeartbeat {
            rx_ns: s.t,
            node: 0,
            state,
            faults: 0,
            saturated: 0,
        })
    };
    for _ in 0..20 {
        beat(&mut s, DaqState::Streaming);
        s.tick();
    }
    assert!(
        !s.events
            .iter()
            .any(|e| matches!(e, CtlEvent::Aborted { .. }))
    );
    let rebooted_at = s.t;
    beat(&mut s, DaqState::Idle);
    s.tick();
    let (at, why) = s
        .events
        .iter()
        .find_map(|e| match e {
            CtlEvent::Aborted { at_ns, why } => Some((*at_ns, *why)),
            _ => None,
        })
        .expect("no abort");
    assert_eq!(
        why,
        CtlAbort::DaqStopped {
            node: 0,
            state: DaqState::Idle
        }
    );
    // In the tick that saw the heartbeat, with the abort on the bus.
    assert_eq!(at, rebooted_at);
    assert_eq!(
        s.count(|m| matches!(m, Message::HostAbort(a) if a.reason == WireReason::NodeFault)),
        1
    );
}

/// Fault matrix, host side: the rig dies mid-pulse (nothing more from
/// the sled node). The host's node watchdog loses it after its timeout
/// (60 ms here) and commands Safe every 10 ms from then on.
#[test]
fn a_rig_that_dies_mid_pulse_is_lost_by_the_watchdog_and_commanded_safe() {
    let mut s = Sim::fired(config());
    for _ in 0..40 {
        s.tick();
    }
    let last_heard = s.t - P;
    s.rig_dead = true;
    let mut lost_at = None;
    for _ in 0..200 {
        s.tick();
        if lost_at.is_none() {
            lost_at = s.events.iter().find_map(|e| match e {
                CtlEvent::Aborted {
                    at_ns,
                    why: CtlAbort::NodeLost { node: 0, .. },
                } => Some(*at_ns),
                _ => None,
            });
        }
    }
    let lost_at = lost_at.expect("the sled was never lost");
    let after_ms = (lost_at - last_heard) as f64 / P as f64;
    assert!(
        (59.0..=62.0).contains(&after_ms),
        "lost {after_ms} ms after last heard"
    );
    // Repeated while no confirmation comes: ~one per 10 ms.
    let aborts =
        s.count(|m| matches!(m, Message::HostAbort(a) if a.reason == WireReason::HeartbeatLost));
    assert!(aborts >= 12, "{aborts} HOST_Abort frames in 140 ms");
}

#[test]
fn saturated_unused_inputs_do_not_abort() {
    assert_eq!(fly_with_saturation(0b0110_1101), None);
    assert_eq!(fly_with_saturation(0), None);
}

#[test]
fn over_travel_aborts_at_once_and_repeats_until_the_sled_is_safe() {
    let mut c = config();
    c.limits.max_position_m = 0.02;
    let mut s = Sim::fired(c);
    let mut aborted_at = None;
    for _ in 0..100 {
        s.tick();
        if aborted_at.is_none()
            && let Some(CtlEvent::Aborted { why, .. }) = s
                .events
                .iter()
                .find(|e| matches!(e, CtlEvent::Aborted { .. }))
        {
            assert!(matches!(
                why,
                CtlAbort::Limit(crate::limits::Violation::OverTravel { .. })
            ));
            aborted_at = Some(s.tick);
            // The abort frame went out in the same tick.
            assert!(
                s.count(
                    |m| matches!(m, Message::HostAbort(a) if a.reason == WireReason::OverTravel)
                ) == 1
            );
        }
    }
    assert!(aborted_at.is_some());
    assert!(
        s.events
            .iter()
            .any(|e| matches!(e, CtlEvent::SledSafe { .. }))
    );
    // No setpoint after the abort.
    assert!(matches!(
        s.c.phase(),
        Phase::Aborting {
            confirmed: true,
            ..
        }
    ));
}

#[test]
fn an_unconfirmed_abort_is_repeated_every_10_ms() {
    let mut s = Sim::new(config());
    s.tick();
    s.command(CtlCommand::Abort {
        reason: WireReason::Operator,
    });
    // The simulated sled goes Safe on the first abort; hold it Idle to see repeats.
    for _ in 0..35 {
        s.sled = SledState::Idle;
        s.tick();
    }
    let n = s.count(|m| matches!(m, Message::HostAbort(_)));
    assert!((4..=5).contains(&n), "{n} abort frames in 35 ms");
    s.sled = SledState::Safe;
    s.tick();
    s.tick();
    let later = s.count(|m| matches!(m, Message::HostAbort(_)));
    for _ in 0..30 {
        s.tick();
    }
    assert_eq!(s.count(|m| matches!(m, Message::HostAbort(_))), later);
}

#[test]
fn a_silent_sled_while_armed_is_a_heartbeat_abort() {
    let mut s = Sim::new(config());
    s.command(CtlCommand::SetBaseState(HostState::Armed));
    s.tick();
    // Stop hearing the sled: drive ticks without its status.
    let mut out = Outbox::default();
    let mut hit = None;
    for k in 0..100u64 {
        out.clear();
        s.c.tick(s.tick + k, s.t + k * P, &mut out);
        if let Some(CtlEvent::Aborted { why, .. }) =
            out.events().find(|e| matches!(e, CtlEvent::Aborted { .. }))
        {
            hit = Some((k, *why));
            break;
        }
    }
    let (k, why) = hit.unwrap();
    assert!(matches!(why, CtlAbort::NodeLost { node: 0, .. }), "{why:?}");
    assert!((59..=62).contains(&k), "lost after {k} ms");
}

#[test]
fn a_fire_the_sled_does_not_take_is_aborted() {
    let mut s = Sim::fired(config());
    for _ in 0..200 {
        if s.sled == SledState::Firing {
            s.sled = SledState::Armed; // refused
        }
        s.tick();
    }
    assert!(
        s.events.iter().any(|e| matches!(
            e,
            CtlEvent::Aborted {
                why: CtlAbort::FireNotTaken,
                ..
            }
        )),
        "{:?}",
        s.events
    );
}

/// The thread wrapper's own abort: a loop whose every tick ends after
/// the next deadline (a 2 µs period, far below a tick's work) aborts
/// an armed shot after the configured streak, sending `HOST_Abort`
/// (ControlOverrun) on the bus, and reports its loop statistics.
#[test]
fn an_overrun_streak_aborts_an_armed_shot_from_the_thread() {
    let n = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let bus = format!("vbus:ctl-overrun-{}-{n}", std::process::id());
    let open = || -> Arc<dyn Transport> {
        Arc::from(sled_can::open(&bus, &sled_can::OpenOptions::default()).unwrap())
    };
    let (tx, listen) = (open(), open());
    let mut c = config();
    c.period_ns = 2_000;
    c.overrun_abort_streak = 5;
    c.watch = Vec::new();
    let (_rx_p, rx_c) = rtrb::RingBuffer::new(16);
    let (mut cmd_p, cmd_c) = rtrb::RingBuffer::new(16);
    let (ev_p, mut ev_c) = rtrb::RingBuffer::new(64);
    cmd_p
        .push(CtlCommand::SetBaseState(HostState::Armed))
        .unwrap();
    let h = spawn(
        Controller::new(c),
        CtlIo {
            transport: tx,
            rx: rx_c,
            commands: cmd_c,
            events: ev_p,
            sim: None,
            live: Arc::new(Live::new(0)),
            record: None,
        },
        SpawnOptions {
            rt: RtRequest {
                fifo_priority: None,
                lock_memory: false,
                cpu: None,
            },
            start_ns: rt::monotonic_ns(),
        },
    )
    .unwrap();
    let until = std::time::Instant::now() + std::time::Duration::from_secs(5);
    let mut why = None;
    while why.is_none() && std::time::Instant::now() < until {
        while let Ok(e) = ev_c.pop() {
            if let CtlEvent::Aborted { why: w, .. } = e {
                why = Some(w);
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let report = h.stop().unwrap();
    assert!(
        matches!(why, Some(CtlAbort::OverrunStreak { count: 5 })),
        "{why:?}"
    );
    assert!(report.timing.worst_overrun_streak >= 5 && report.timing.overruns >= 5);
    let mut abort_on_bus = false;
    while let Ok(Some(r)) = listen.try_recv() {
        if let Ok(Message::HostAbort(a)) = Message::decode(&r.frame) {
            abort_on_bus |= a.reason == WireReason::ControlOverrun;
        }
    }
    let _ = sled_can::vbus::Vbus::remove(bus.trim_start_matches("vbus:"));
    assert!(abort_on_bus, "no HOST_Abort(ControlOverrun) on the bus");
}

/// A control thread on a private bus with a command queue of 4, and a
/// listener on the bus.
#[allow(clippy::type_complexity)]
fn thread_on_bus(
    tag: &str,
) -> (
    String,
    Box<dyn Transport>,
    rtrb::Producer<CtlCommand>,
    rtrb::Consumer<CtlEvent>,
    Arc<Live>,
    Worker<CtlReport>,
) {
    let n = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let bus = format!("vbus:ctl-{tag}-{}-{n}", std::process::id());
    let t: Arc<dyn Transport> =
        Arc::from(sled_can::open(&bus, &sled_can::OpenOptions::default()).unwrap());
    let listen = sled_can::open(&bus, &sled_can::OpenOptions::default()).unwrap();
    let mut c = config();
    c.watch = Vec::new();
    // These threads test what ends a shot besides time (a dropped
    // supervisor, recorder loss, a stop); a paused VM's overrun streak
    // (seen: 5 in a row at load 10) must not end it first. Overruns have
    // their own test, on a thread of their own.
    c.overrun_abort_streak = 100_000;
    let (_rx_p, rx_c) = rtrb::RingBuffer::new(16);
    let (cmd_p, cmd_c) = rtrb::RingBuffer::new(4);
    let (ev_p, ev_c) = rtrb::RingBuffer::new(256);
    let live = Arc::new(Live::new(0));
    let h = spawn(
        Controller::new(c),
        CtlIo {
            transport: t,
            rx: rx_c,
            commands: cmd_c,
            events: ev_p,
            sim: None,
            live: live.clone(),
            record: None,
        },
        SpawnOptions {
            rt: RtRequest {
                fifo_priority: None,
                lock_memory: false,
                cpu: None,
            },
            start_ns: rt::monotonic_ns(),
        },
    )
    .unwrap();
    (bus, listen, cmd_p, ev_c, live, h)
}

/// Stops `w` (`ask`: with a stop request; otherwise waits for it to
/// end on its own), failing the test (instead of hanging it) if the
/// thread does not end within 10 s.
fn end_within(w: Worker<CtlReport>, ask: bool) -> CtlReport {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(if ask { w.stop() } else { w.join() });
    });
    rx.recv_timeout(std::time::Duration::from_secs(10))
        .expect("the control thread did not end")
        .unwrap()
}

fn aborts_on_bus(listen: &dyn Transport) -> Vec<WireReason> {
    let mut v = Vec::new();
    while let Ok(Some(r)) = listen.recv_timeout(std::time::Duration::ZERO) {
        if let Ok(Message::HostAbort(a)) = Message::decode(&r.frame) {
            v.push(a.reason);
        }
    }
    v
}

/// The worker's stop request ends the thread with its command queue
/// full (the drop path must never join a thread it could not tell to
/// stop).
#[test]
fn a_stop_request_ends_the_thread_without_room_in_the_queue() {
    let (bus, _listen, mut cmd_p, _ev, _live, h) = thread_on_bus("stop-full");
    // Fill what the thread does not drain between two ticks at least
    // once; whether or not it is full, the stop needs no room.
    while cmd_p.push(CtlCommand::StopHeartbeat).is_ok() {}
    end_within(h, true);
    let _ = sled_can::vbus::Vbus::remove(bus.trim_start_matches("vbus:"));
}

/// An abort through the latch reaches the bus even when the command
/// queue has no room for it.
#[test]
fn a_latched_abort_reaches_the_bus_with_the_queue_full() {
    let (bus, listen, mut cmd_p, _ev, live, h) = thread_on_bus("latch-abort");
    cmd_p
        .push(CtlCommand::SetBaseState(HostState::Armed))
        .unwrap();
    while cmd_p.push(CtlCommand::StopHeartbeat).is_ok() {}
    live.latch.request_abort(WireReason::Operator);
    // Until the abort is on the bus (a stalled machine only makes it
    // slower; 10 s is the failure, not the expectation).
    let until = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let mut seen = Vec::new();
    while !seen.contains(&WireReason::Operator) && std::time::Instant::now() < until {
        if let Ok(Some(r)) = listen.recv_timeout(std::time::Duration::from_millis(50))
            && let Ok(Message::HostAbort(a)) = Message::decode(&r.frame)
        {
            seen.push(a.reason);
        }
    }
    end_within(h, true);
    let _ = sled_can::vbus::Vbus::remove(bus.trim_start_matches("vbus:"));
    assert!(seen.contains(&WireReason::Operator), "{seen:?}");
}

/// A supervisor that is gone (its command producer dropped) ends the
/// thread, and an armed shot is aborted on the way out.
#[test]
fn a_dropped_supervisor_aborts_an_armed_shot_and_ends_the_thread() {
    let (bus, listen, mut cmd_p, mut ev_c, live, h) = thread_on_bus("gone");
    cmd_p
        .push(CtlCommand::SetBaseState(HostState::Armed))
        .unwrap();
    // Until the thread has taken it (ticks, not time).
    let until = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while live.state() != HostState::Armed && std::time::Instant::now() < until {
        std::thread::yield_now();
    }
    drop(cmd_p);
    end_within(h, false);
    let mut events = Vec::new();
    while let Ok(e) = ev_c.pop() {
        events.push(e);
    }
    let aborts = aborts_on_bus(&*listen);
    let _ = sled_can::vbus::Vbus::remove(bus.trim_start_matches("vbus:"));
    assert!(
        events.iter().any(|e| matches!(
            e,
            CtlEvent::Aborted {
                why: CtlAbort::SupervisorGone,
                ..
            }
        )),
        "{events:?}"
    );
    assert!(aborts.contains(&WireReason::Internal), "{aborts:?}");
}

/// Records lost by a full recorder queue while a shot is armed abort it
/// from the control thread (and are not an abort while idle).
#[test]
fn recorder_loss_aborts_an_armed_shot_from_the_thread() {
    let (bus, _listen, mut cmd_p, mut ev_c, live, h) = thread_on_bus("lost");
    // Waits for `ticks` more control ticks (not for a time: a stalled
    // machine only makes it slower).
    let events = |ev_c: &mut rtrb::Consumer<CtlEvent>, ticks: u64| {
        let from = live.ticks.load(Ordering::Relaxed);
        let until = std::time::Instant::now() + std::time::Duration::from_secs(10);
        while live.ticks.load(Ordering::Relaxed) < from + ticks && std::time::Instant::now() < until
        {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let mut v = Vec::new();
        while let Ok(e) = ev_c.pop() {
            v.push(e);
        }
        v
    };
    // Idle: a loss is counted, not an abort.
    live.lost_elsewhere.store(2, Ordering::Relaxed);
    let idle = events(&mut ev_c, 30);
    assert!(
        !idle.iter().any(|e| matches!(e, CtlEvent::Aborted { .. })),
        "{idle:?}"
    );
    cmd_p
        .push(CtlCommand::SetBaseState(HostState::Armed))
        .unwrap();
    live.lost_elsewhere.store(3, Ordering::Relaxed);
    let armed = events(&mut ev_c, 50);
    let _ = h.stop();
    let _ = sled_can::vbus::Vbus::remove(bus.trim_start_matches("vbus:"));
    assert!(
        armed.iter().any(|e| matches!(
            e,
            CtlEvent::Aborted {
                why: CtlAbort::RecorderOverflow { lost: 3 },
                ..
            }
        )),
        "{armed:?}"
    );
}

#[test]
fn the_tick_grid_lands_on_deadlines() {
    let g = TickGrid {
        start_ns: 1000,
        period_ns: 10,
    };
    assert_eq!(g.at_or_after(0), 1000);
    assert_eq!(g.at_or_after(1000), 1000);
    assert_eq!(g.at_or_after(1001), 1010);
    assert_eq!(g.at_or_after(1010), 1010);
}
