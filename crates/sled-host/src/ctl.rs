//! The control loop: one [`Controller::tick`] per control period on its own
//! OS thread ([`spawn`]).
//!
//! Each tick the thread takes the newest sled and DAQ values from the
//! receive thread's queue, the supervisor's commands from its queue, and
//! then [`Controller::tick`] decides what goes on the bus: the host
//! heartbeat (every 10 ms), the time-sync broadcast (every 100 ms), the
//! fire command at its planned tick, a setpoint every tick while flying
//! (feedforward from the profile plus feedback on the measured sled
//! acceleration, [`crate::control`]), and `HOST_Abort` every 10 ms while an
//! abort is not yet confirmed. It checks the limits ([`crate::limits`]) and
//! the node watchdog ([`crate::watchdog`]) every tick and aborts on its own
//! the moment one trips: the abort frame goes out from this thread, in this
//! tick, and the supervisor is told afterwards.
//!
//! The controller is a step engine over explicit state (time comes in as
//! the tick's deadline), so the tests below fly whole shots against a
//! simulated sled without threads or a bus. [`spawn`] wraps it in the
//! thread: absolute deadlines ([`crate::rt::Periodic`]), SCHED_FIFO,
//! `mlockall`, CPU affinity where granted, and the hand-off to the recorder
//! and the lockstep simulator through bounded lock-free queues. Nothing on
//! this path allocates after the thread has started (a test counts).

use std::fmt::Write as _;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use sled_can::Transport;
use sled_protocol::CanMessage;
use sled_protocol::Frame;
use sled_protocol::msg::{
    AbortReason as WireReason, DaqState, HostAbort, HostFire, HostHeartbeat, HostSetpoint,
    HostState, HostTimeSync, PROTOCOL_VERSION, SetpointMode, SledState,
};
use sled_record::{Level, LoopTiming, Producer, SignalGroup};
use sled_worker::{Stop, Worker, WorkerError};

use crate::control::{self, Gains};
use crate::limits::{self, Limits, Monitor};
use crate::msg::{
    CtlAbort, CtlCommand, CtlEvent, Live, MAX_INPUTS, RxToCtl, SimInput, SledStatusLite, StackText,
};
use crate::rt::{self, LoopStats, LoopSummary, Periodic, RtGrant, RtRequest, Wake};
use crate::watchdog::Watchdog;

use sled_units::STANDARD_GRAVITY_MPS2 as G;

/// What the control loop is configured with (built by the runner from the
/// rig and the plan; allocated once, before the thread starts).
#[derive(Debug, Clone)]
pub struct CtlConfig {
    pub period_ns: u64,
    pub heartbeat_period_ns: u64,
    pub sync_period_ns: u64,
    pub abort_repeat_ns: u64,
    /// Consecutive overruns that abort a shot (while armed or flying).
    pub overrun_abort_streak: u32,
    pub gains: Gains,
    pub limits: Limits,
    /// The DAQ channels the monitor watches, in channel-map order.
    pub monitor_channels: Vec<limits::Channel>,
    /// For each DAQ node: the channel index of each input.
    pub input_channel: Vec<[Option<usize>; MAX_INPUTS]>,
    /// Watched nodes: name and heartbeat timeout, ns. Index 0 is the sled,
    /// then the DAQ nodes in channel-map order.
    pub watch: Vec<(String, u64)>,
    /// The feedforward: commanded acceleration per profile sample, m/s².
    pub profile_mps2: Vec<f64>,
    /// What the sled should do per sample, m/s²: the feedback's reference
    /// and what the off-command limit compares with. The profiler's command;
    /// the same as `profile_mps2` unless a learned command is flown (which
    /// asks a weak sled for more so that it does this).
    pub reference_mps2: Vec<f64>,
    /// Profile samples at which the pulse starts, braking starts and ends.
    pub hold_end: usize,
    pub brake_start: usize,
    pub brake_end: usize,
    /// How long after `HOST_Fire` the sled must report Firing.
    pub fire_timeout_ns: u64,
    /// How long after the profile's end the sled must be at rest.
    pub rest_timeout_ns: u64,
    /// Below this speed, after the profile, the sled is at rest.
    pub rest_velocity_mps: f64,
    /// Feedback is applied only during the pulse (hold end to brake start).
    pub feedback: bool,
    /// A tick that wakes later than this after its deadline counts as late
    /// (`Live::late_ticks`, read by the pre-shot timer check).
    pub late_tick_ns: u64,
}

impl CtlConfig {
    /// Defaults around a profile, for tests and as the runner's base.
    pub fn for_profile(
        period_ns: u64,
        profile_mps2: Vec<f64>,
        hold_end: usize,
        brake_start: usize,
        brake_end: usize,
    ) -> Self {
        CtlConfig {
            period_ns,
            heartbeat_period_ns: 10_000_000,
            sync_period_ns: 100_000_000,
            abort_repeat_ns: 10_000_000,
            overrun_abort_streak: 5,
            gains: Gains::default(),
            limits: Limits::default(),
            monitor_channels: Vec::new(),
            input_channel: Vec::new(),
            watch: vec![("sled".into(), 60_000_000)],
            reference_mps2: profile_mps2.clone(),
            profile_mps2,
            hold_end,
            brake_start,
            brake_end,
            fire_timeout_ns: 150_000_000,
            rest_timeout_ns: 3_000_000_000,
            rest_velocity_mps: 0.02,
            feedback: true,
            late_tick_ns: 1_000_000,
        }
    }
}

/// Where the shot is, as the control loop flies it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Heartbeats, time sync, watchdog; waiting for a fire.
    Standby,
    /// The fire goes out at the first tick at or after `at_ns`.
    FirePending { fire: HostFire, at_ns: u64 },
    /// Flying the profile from `fire_tick`.
    Flying {
        fire_tick: u64,
        t0_ns: u64,
        confirmed: bool,
        braking: bool,
    },
    /// The shot is over and the sled at rest.
    Done,
    /// Commanding the sled safe; `confirmed` once it says Safe.
    Aborting {
        reason: WireReason,
        next_abort_ns: u64,
        confirmed: bool,
    },
}

/// What one tick puts on the bus and hands on (fixed capacity: no
/// allocation).
/// Sled motion samples a tick hands the simulator at most (32 ms of a
/// 1 kHz node arriving in one tick: a long stall; beyond it the oldest win).
pub const MAX_SIM_PER_TICK: usize = 32;

#[derive(Debug, Clone, Copy, Default)]
pub struct Outbox {
    frames: [Option<Frame>; 6],
    events: [Option<CtlEvent>; 6],
    /// The setpoint row for the record: setpoint and feedback, g.
    pub setpoint_row: Option<[f64; 2]>,
    /// Every sled acceleration sample that arrived since the last tick, for
    /// the lockstep simulator: all of them, not only the newest, so the
    /// recorded simulation is the one a replay of the record reproduces.
    pub sim: [Option<SimInput>; MAX_SIM_PER_TICK],
    /// Receive time of the sled frame the setpoint was computed from (for
    /// the frame-to-setpoint latency), when that frame was new this tick.
    pub setpoint_from_rx_ns: Option<u64>,
}

impl Outbox {
    fn frame(&mut self, f: Frame) {
        if let Some(slot) = self.frames.iter_mut().find(|s| s.is_none()) {
            *slot = Some(f);
        }
    }
    fn event(&mut self, e: CtlEvent) {
        if let Some(slot) = self.events.iter_mut().find(|s| s.is_none()) {
            *slot = Some(e);
        }
    }
    pub fn frames(&self) -> impl Iterator<Item = &Frame> {
        self.frames.iter().flatten()
    }
    pub fn events(&self) -> impl Iterator<Item = &CtlEvent> {
        self.events.iter().flatten()
    }
    pub fn clear(&mut self) {
        *self = Outbox::default();
    }
}

#[derive(Debug, Clone, Copy)]
struct Motion {
    meas_ns: u64,
    rx_ns: u64,
    accel_mps2: f64,
    velocity_mps: f64,
    position_m: f64,
}

/// The control loop's state and logic.
#[derive(Debug)]
pub struct Controller {
    cfg: CtlConfig,
    phase: Phase,
    base_state: HostState,
    heartbeat_on: bool,
    hb_counter: u8,
    next_hb_ns: u64,
    sync_seq: u8,
    next_sync_ns: u64,
    abort_counter: u8,
    setpoint_seq: u16,
    ctl: control::State,
    monitor: Monitor,
    watchdog: Watchdog,
    healthy: Option<bool>,
    motion: Option<Motion>,
    motion_new: bool,
    /// (measured time ns, acceleration m/s²) of each motion sample since the
    /// last tick, oldest first.
    motion_pending: [(u64, f64); MAX_SIM_PER_TICK],
    motion_pending_n: usize,
    status: Option<SledStatusLite>,
    reject_count: Option<u8>,
    channel_values: Vec<Option<f64>>,
    daq_faults: Vec<u8>,
    /// Each DAQ node's state in its newest heartbeat (`None`: none yet).
    daq_state: Vec<Option<DaqState>>,
    daq_saturated: Vec<u8>,
    last_command_mps2: f64,
    settle_since_ns: Option<u64>,
    tick: u64,
    /// The last synchronisation stamp the receive thread saw, µs.
    pub last_sync_us: u64,
}

impl Controller {
    pub fn new(cfg: CtlConfig) -> Self {
        let mut watchdog = Watchdog::new();
        for (name, timeout_ns) in &cfg.watch {
            watchdog.watch(name.clone(), *timeout_ns, 1);
        }
        let n = cfg.monitor_channels.len();
        let nodes = cfg.input_channel.len();
        Controller {
            monitor: Monitor::new(cfg.limits.clone(), cfg.monitor_channels.clone()),
            watchdog,
            phase: Phase::Standby,
            base_state: HostState::Disconnected,
            heartbeat_on: true,
            hb_counter: 0,
            next_hb_ns: 0,
            sync_seq: 0,
            next_sync_ns: 0,
            abort_counter: 0,
            setpoint_seq: 0,
            ctl: control::State::default(),
            healthy: None,
            motion: None,
            motion_new: false,
            motion_pending: [(0, 0.0); MAX_SIM_PER_TICK],
            motion_pending_n: 0,
            status: None,
            reject_count: None,
            channel_values: vec![None; n],
            daq_faults: vec![0; nodes],
            daq_state: vec![None; nodes],
            daq_saturated: vec![0; nodes],
            last_command_mps2: 0.0,
            settle_since_ns: None,
            tick: 0,
            last_sync_us: 0,
            cfg,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn config(&self) -> &CtlConfig {
        &self.cfg
    }

    /// The host state the heartbeat reports now.
    pub fn host_state(&self) -> HostState {
        match self.phase {
            Phase::Flying { braking: false, .. } => HostState::Firing,
            Phase::Flying { braking: true, .. } => HostState::Braking,
            Phase::Aborting { .. } => HostState::Aborted,
            Phase::Done => HostState::Safe,
            // Until the fire goes out the host is armed, whatever the
            // supervisor's machine says already (it steps to Firing when it
            // asks for the fire, a countdown lead ahead): the sled refuses a
            // fire from a host whose last heartbeat did not say Armed.
            Phase::FirePending { .. } => HostState::Armed,
            Phase::Standby => self.base_state,
        }
    }

    fn in_shot(&self) -> bool {
        matches!(self.phase, Phase::FirePending { .. } | Phase::Flying { .. })
            || (self.base_state == HostState::Armed && matches!(self.phase, Phase::Standby))
    }

    /// Takes one message from the receive thread.
    pub fn on_rx(&mut self, msg: RxToCtl) {
        match msg {
            RxToCtl::Motion {
                meas_ns,
                rx_ns,
                accel_mps2,
                velocity_mps,
                position_m,
            } => {
                self.motion = Some(Motion {
                    meas_ns,
                    rx_ns,
                    accel_mps2,
                    velocity_mps,
                    position_m,
                });
                self.motion_new = true;
                if self.motion_pending_n < MAX_SIM_PER_TICK {
                    self.motion_pending[self.motion_pending_n] = (meas_ns, accel_mps2);
                    self.motion_pending_n += 1;
                }
            }
            RxToCtl::SledStatus { rx_ns, status } => {
                self.watchdog.heard(0, rx_ns, None);
                self.status = Some(status);
            }
            RxToCtl::DaqHeartbeat {
                rx_ns,
                node,
                state,
                faults,
                saturated,
            } => {
                let node = usize::from(node);
                self.watchdog.heard(1 + node, rx_ns, None);
                if let Some(s) = self.daq_state.get_mut(node) {
                    *s = Some(state);
                }
                if let Some(f) = self.daq_faults.get_mut(node) {
                    *f = if state == DaqState::Fault {
                        faults | 0x80
                    } else {
                        faults
                    };
                }
                if let Some(s) = self.daq_saturated.get_mut(node) {
                    *s |= saturated;
                }
            }
            RxToCtl::DaqValues { node, values, .. } => {
                if let Some(map) = self.cfg.input_channel.get(usize::from(node)) {
                    for (input, ch) in map.iter().enumerate() {
                        if let (Some(ch), Some(v)) = (ch, values.get(input))
                            && let Some(slot) = self.channel_values.get_mut(*ch)
                            && v.is_finite()
                        {
                            *slot = Some(*v);
                        }
                    }
                }
            }
        }
    }

    /// Takes one command from the supervisor.
    pub fn on_command(&mut self, cmd: CtlCommand, now_ns: u64, out: &mut Outbox) {
        match cmd {
            CtlCommand::SetBaseState(s) => self.base_state = s,
            CtlCommand::Fire { fire, at_ns } => {
                if matches!(self.phase, Phase::Standby) {
                    self.phase = Phase::FirePending { fire, at_ns };
                }
            }
            CtlCommand::Abort { reason } => self.begin_abort(reason, now_ns, out),
            CtlCommand::StopHeartbeat => self.heartbeat_on = false,
        }
    }

    fn begin_abort(&mut self, reason: WireReason, now_ns: u64, out: &mut Outbox) {
        if let Phase::Aborting { .. } = self.phase {
            // Already aborting: one more frame at once (a lost abort frame
            // must not leave the sled powered).
            self.send_abort(reason, out);
            return;
        }
        self.phase = Phase::Aborting {
            reason,
            next_abort_ns: now_ns + self.cfg.abort_repeat_ns,
            confirmed: false,
        };
        self.send_abort(reason, out);
    }

    fn send_abort(&mut self, reason: WireReason, out: &mut Outbox) {
        let m = HostAbort {
            reason,
            counter: self.abort_counter,
        };
        self.abort_counter = self.abort_counter.wrapping_add(1);
        if let Ok(f) = m.to_frame() {
            out.frame(f);
        }
    }

    fn self_abort(&mut self, why: CtlAbort, now_ns: u64, out: &mut Outbox) {
        if matches!(self.phase, Phase::Aborting { .. }) {
            return;
        }
        self.begin_abort(why.wire(), now_ns, out);
        out.event(CtlEvent::Aborted { at_ns: now_ns, why });
    }

    /// Aborts from outside the logic (the thread wrapper: overrun streaks,
    /// recorder overflow), but only while a shot is armed or flying.
    pub fn fault(&mut self, why: CtlAbort, now_ns: u64, out: &mut Outbox) {
        if self.in_shot() {
            self.self_abort(why, now_ns, out);
        }
    }

    /// Whether overruns and recorder loss matter now (armed or flying).
    pub fn shot_active(&self) -> bool {
        self.in_shot()
    }

    /// One control period. `deadline_ns` is this tick's deadline (the time
    /// base of the shot); `tick` counts periods since the loop started
    /// (missed ones included).
    pub fn tick(&mut self, tick: u64, deadline_ns: u64, out: &mut Outbox) {
        self.tick = tick;
        let now = deadline_ns;

        // Node watchdog.
        let lost = self.watchdog.first_lost(now);
        let healthy = self.watchdog.all_heard(now);
        if self.healthy != Some(healthy) {
            if healthy {
                out.event(CtlEvent::NodesHealthy { at_ns: now });
            } else if let Some((node, silent_ns)) = lost {
                out.event(CtlEvent::NodeLost {
                    at_ns: now,
                    node,
                    silent_ns,
                });
            }
            if healthy || lost.is_some() {
                self.healthy = Some(healthy);
            }
        }
        if let Some((node, silent_ns)) = lost
            && self.in_shot()
        {
            self.self_abort(CtlAbort::NodeLost { node, silent_ns }, now, out);
        }

        // The sled's own view.
        if let Some(st) = self.status {
            if let Some(prev) = self.reject_count
                && prev != st.reject_count
            {
                out.event(CtlEvent::SledRejected {
                    at_ns: now,
                    reason: st.last_reject,
                });
            }
            self.reject_count = Some(st.reject_count);
        }

        // Fire at the planned tick.
        if let Phase::FirePending { fire, at_ns } = self.phase
            && deadline_ns >= at_ns
        {
            match fire.to_frame() {
                Ok(f) => {
                    out.frame(f);
                    self.phase = Phase::Flying {
                        fire_tick: tick,
                        t0_ns: deadline_ns,
                        confirmed: false,
                        braking: false,
                    };
                    self.ctl = control::State::default();
                    self.settle_since_ns = None;
                    out.event(CtlEvent::Fired { t0_ns: deadline_ns });
                }
                Err(_) => self.self_abort(CtlAbort::FireNotTaken, now, out),
            }
        }

        match self.phase {
            Phase::Flying { .. } => self.fly(tick, now, out),
            Phase::Aborting {
                reason,
                next_abort_ns,
                confirmed,
            } => {
                let safe = self
                    .status
                    .is_some_and(|s| matches!(s.state, SledState::Safe | SledState::Fault));
                if !confirmed && safe {
                    let why = self.status.map_or(WireReason::None, |s| s.safe_reason);
                    out.event(CtlEvent::SledSafe {
                        at_ns: now,
                        reason: why,
                    });
                    self.phase = Phase::Aborting {
                        reason,
                        next_abort_ns,
                        confirmed: true,
                    };
                } else if !confirmed && now >= next_abort_ns {
                    self.send_abort(reason, out);
                    self.phase = Phase::Aborting {
                        reason,
                        next_abort_ns: now + self.cfg.abort_repeat_ns,
                        confirmed,
                    };
                }
            }
            _ => {}
        }

        // Periodic frames.
        if self.heartbeat_on && now >= self.next_hb_ns {
            let hb = HostHeartbeat {
                counter: self.hb_counter,
                host_state: self.host_state(),
                protocol_version: PROTOCOL_VERSION,
            };
            self.hb_counter = self.hb_counter.wrapping_add(1);
            if let Ok(f) = hb.to_frame() {
                out.frame(f);
            }
            self.next_hb_ns = now + self.cfg.heartbeat_period_ns;
        }
        if now >= self.next_sync_ns {
            let ts = HostTimeSync {
                sync_seq: self.sync_seq,
                prev_sync_host_time_us: self.last_sync_us.min((1 << 56) - 1),
            };
            self.sync_seq = self.sync_seq.wrapping_add(1);
            if let Ok(f) = ts.to_frame() {
                out.frame(f);
            }
            self.next_sync_ns = now + self.cfg.sync_period_ns;
        }
        self.motion_new = false;
        self.motion_pending_n = 0;
        for v in self.channel_values.iter_mut() {
            *v = None;
        }
        for s in self.daq_saturated.iter_mut() {
            *s = 0;
        }
    }

    /// The lowest input of DAQ node `node` that reached its range since the
    /// last tick and is mapped to a channel of the shot, if any.
    fn saturated_used_input(&self, node: usize) -> Option<usize> {
        let sat = self.daq_saturated.get(node).copied().unwrap_or(0);
        let map = self.cfg.input_channel.get(node)?;
        (0..u8::BITS as usize)
            .filter(|&input| sat & (1 << input) != 0)
            .find(|&input| map.get(input).copied().flatten().is_some())
    }

    fn fly(&mut self, tick: u64, now: u64, out: &mut Outbox) {
        let Phase::Flying {
            fire_tick,
            t0_ns,
            mut confirmed,
            braking,
        } = self.phase
        else {
            return;
        };
        let k = (tick - fire_tick) as usize;
        let t_s = (now - t0_ns) as f64 * 1e-9;
        let n = self.cfg.profile_mps2.len();

        // The sled's state during the shot.
        if let Some(st) = self.status {
            match st.state {
                SledState::Firing | SledState::Braking if !confirmed => {
                    confirmed = true;
                    out.event(CtlEvent::FireConfirmed { at_ns: now });
                }
                SledState::Safe
                    if st.safe_reason == WireReason::ShotComplete && k >= self.cfg.brake_start =>
                {
                    out.event(CtlEvent::SledAtRest { at_ns: now });
                    self.phase = Phase::Done;
                    return;
                }
                SledState::Safe | SledState::Fault if confirmed => {
                    self.self_abort(
                        CtlAbort::SledWentSafe {
                            reason: st.safe_reason,
                            faults: st.faults,
                        },
                        now,
                        out,
                    );
                    return;
                }
                _ => {}
            }
        }
        if !confirmed && (now - t0_ns > self.cfg.fire_timeout_ns || k + 1 >= n) {
            self.self_abort(CtlAbort::FireNotTaken, now, out);
            return;
        }

        // The setpoint.
        let ff = self.cfg.profile_mps2.get(k).copied().unwrap_or(0.0);
        let reference = self.cfg.reference_mps2.get(k).copied().unwrap_or(ff);
        let mode = if k < self.cfg.brake_start {
            SetpointMode::Track
        } else if k < self.cfg.brake_end.min(n) {
            SetpointMode::Brake
        } else {
            SetpointMode::Hold
        };
        let in_pulse = k >= self.cfg.hold_end && k < self.cfg.brake_start;
        let measured = self.motion.map(|m| control::Measured {
            accel_mps2: m.accel_mps2,
            age_s: now.saturating_sub(m.meas_ns) as f64 * 1e-9,
        });
        let command = if in_pulse && self.cfg.feedback {
            control::step(
                &mut self.ctl,
                &self.cfg.gains,
                control::Input {
                    t_s,
                    feedforward_mps2: ff,
                    reference_mps2: reference,
                    measured,
                },
            )
            .command_mps2
        } else {
            ff
        };
        let command = command.clamp(-655.0, 655.0);
        let sp = HostSetpoint {
            seq: self.setpoint_seq,
            profile_index: k.min(usize::from(u16::MAX)) as u16,
            accel_demand_mps2: command,
            mode,
        };
        self.setpoint_seq = self.setpoint_seq.wrapping_add(1);
        if let Ok(f) = sp.to_frame() {
            out.frame(f);
        }
        out.setpoint_row = Some([command / G, (command - ff) / G]);
        if self.motion_new {
            out.setpoint_from_rx_ns = self.motion.map(|m| m.rx_ns);
            let pending = &self.motion_pending[..self.motion_pending_n];
            for (slot, (meas_ns, accel_mps2)) in out.sim.iter_mut().zip(pending) {
                *slot = Some(SimInput {
                    t_s: (*meas_ns as f64 - t0_ns as f64) * 1e-9,
                    accel_g: accel_mps2 / G,
                });
            }
        }
        self.last_command_mps2 = command;

        // Limits, while the sled moves.
        if let Some(m) = self.motion {
            let sample = limits::Sample {
                t_s,
                position_m: m.position_m,
                velocity_mps: m.velocity_mps,
                accel_mps2: m.accel_mps2,
                // Off-command checks only while tracking the pulse: the
                // brake is the sled's own.
                // Against what the sled should do (a learned feedforward
                // deliberately asks a weak sled for more).
                command_mps2: if in_pulse { reference } else { m.accel_mps2 },
                channels: &self.channel_values,
            };
            if let Some(v) = self.monitor.check_violation(&sample) {
                self.self_abort(CtlAbort::Limit(v), now, out);
                return;
            }
        }
        for node in 0..self.daq_saturated.len() {
            // Every set bit counts: a saturated unused input must not hide
            // a saturated used channel behind it.
            if let Some(input) = self.saturated_used_input(node) {
                self.self_abort(CtlAbort::SaturatedInput { node, input }, now, out);
                return;
            }
            // A node that stops streaming mid-shot (rebooted, reset by
            // someone else) records nothing more: the shot cannot be judged.
            if let Some(state) = self.daq_state[node]
                && state != DaqState::Streaming
                && state != DaqState::Fault
            {
                self.self_abort(CtlAbort::DaqStopped { node, state }, now, out);
                return;
            }
            let faults = self.daq_faults[node];
            if faults != 0 {
                self.self_abort(CtlAbort::DaqFault { node, faults }, now, out);
                return;
            }
        }

        // Phases of the profile.
        let mut braking = braking;
        if !braking && k >= self.cfg.brake_start {
            braking = true;
            out.event(CtlEvent::PulseComplete { at_ns: now });
        }
        self.phase = Phase::Flying {
            fire_tick,
            t0_ns,
            confirmed,
            braking,
        };
        if k + 1 >= n {
            let since = *self.settle_since_ns.get_or_insert(now);
            let at_rest = self
                .motion
                .is_some_and(|m| m.velocity_mps.abs() < self.cfg.rest_velocity_mps);
            if at_rest {
                out.event(CtlEvent::SledAtRest { at_ns: now });
                self.phase = Phase::Done;
            } else if now - since > self.cfg.rest_timeout_ns {
                self.self_abort(CtlAbort::NoRest, now, out);
            }
        }
    }
}

/// The bounded queues and shared values the control thread works with.
pub struct CtlIo {
    pub transport: Arc<dyn Transport>,
    pub rx: rtrb::Consumer<RxToCtl>,
    pub commands: rtrb::Consumer<CtlCommand>,
    pub events: rtrb::Producer<CtlEvent>,
    pub sim: Option<rtrb::Producer<SimInput>>,
    pub live: Arc<Live>,
    /// The control thread's own recorder producer and its groups.
    pub record: Option<CtlRecord>,
}

impl std::fmt::Debug for CtlIo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CtlIo").finish_non_exhaustive()
    }
}

/// The control thread's part of the record.
#[derive(Debug)]
pub struct CtlRecord {
    pub producer: Producer,
    pub setpoint: SignalGroup,
    pub timing: SignalGroup,
}

/// Frame-arrival-to-setpoint latency, 1 µs bins up to 10 ms, no allocation
/// after construction.
#[derive(Debug, Clone, Default)]
pub struct LatencyStats {
    stats: LoopStats,
}

impl LatencyStats {
    pub fn record(&mut self, from_ns: u64, to_ns: u64) {
        let w = Wake {
            tick: 0,
            deadline_ns: from_ns,
            woke_ns: to_ns,
            missed: 0,
        };
        self.stats.record(&w, to_ns, u64::MAX / 4);
    }
    /// p50/p99/max and count, µs (the lateness fields of a [`LoopSummary`]).
    pub fn summary(&self) -> LoopSummary {
        self.stats.summary()
    }
}

/// What the control thread reports when it ends.
#[derive(Debug, Clone)]
pub struct CtlReport {
    pub grant: RtGrant,
    pub timing: LoopSummary,
    pub latency: LoopSummary,
    pub send_failures: u64,
    pub final_phase: Phase,
    pub allocations_after_start: Option<u64>,
}

/// How the thread is started.
#[derive(Debug, Clone)]
pub struct SpawnOptions {
    pub rt: RtRequest,
    /// Tick 0 of the loop, ns on CLOCK_MONOTONIC (the runner plans the fire
    /// on this grid).
    pub start_ns: u64,
}

/// The tick grid of a loop: tick `n` is due at `start_ns + n·period_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickGrid {
    pub start_ns: u64,
    pub period_ns: u64,
}

impl TickGrid {
    /// The first tick deadline at or after `t_ns`.
    pub fn at_or_after(&self, t_ns: u64) -> u64 {
        if t_ns <= self.start_ns {
            return self.start_ns;
        }
        let n = (t_ns - self.start_ns).div_ceil(self.period_ns);
        self.start_ns + n * self.period_ns
    }
}

/// Starts the control thread: a worker that runs one period per wake-up
/// of the OS timer until it is asked to stop (or its supervisor is gone),
/// and returns its timing report.
pub fn spawn(
    controller: Controller,
    mut io: CtlIo,
    opts: SpawnOptions,
) -> Result<Worker<CtlReport>, WorkerError> {
    Worker::spawn("sled-control", move |stop| {
        let grant = rt::apply(&opts.rt);
        run_loop(controller, &mut io, opts.start_ns, grant, &stop)
    })
}

fn run_loop(
    c: Controller,
    io: &mut CtlIo,
    start_ns: u64,
    grant: RtGrant,
    stop: &Stop,
) -> CtlReport {
    let mut timer = Periodic::starting_at(c.cfg.period_ns, start_ns);
    let mut lp = CtlLoop::new(c);
    loop {
        let wake = timer.wait();
        if !lp.period(io, &wake, rt::monotonic_ns, stop.requested()) {
            break;
        }
    }
    lp.report(grant)
}

/// One control period after another: what the control thread does at every
/// wake-up of its timer, as a step function over explicit state, so the
/// threaded driver ([`spawn`]) and the deterministic co-simulation
/// (`crate::cosim`) run the same code. Time comes in as the [`Wake`] and
/// the `now_ns` clock (the OS clock on a thread, the simulated one in the
/// co-simulation); nothing here sleeps.
#[derive(Debug)]
pub struct CtlLoop {
    c: Controller,
    stats: LoopStats,
    latency: LatencyStats,
    out: Outbox,
    send_failures: u64,
    prev_woke: Option<u64>,
    alloc_start: Option<u64>,
}

impl CtlLoop {
    pub fn new(c: Controller) -> Self {
        CtlLoop {
            c,
            stats: LoopStats::new(),
            latency: LatencyStats::default(),
            out: Outbox::default(),
            send_failures: 0,
            prev_woke: None,
            alloc_start: crate::alloc_count::count(),
        }
    }

    /// The controller, as it stands.
    pub fn controller(&self) -> &Controller {
        &self.c
    }

    /// Runs the period of `wake`; false when the loop is to end: its
    /// owner asked it to `stop` (this period is still run in full), or the
    /// supervisor is gone.
    pub fn period(
        &mut self,
        io: &mut CtlIo,
        wake: &Wake,
        now_ns: impl Fn() -> u64,
        stop: bool,
    ) -> bool {
        let period = self.c.cfg.period_ns;
        let c = &mut self.c;
        let out = &mut self.out;
        let mut stopping = stop;
        out.clear();
        // Commands first (an abort is never delayed by data).
        while let Ok(cmd) = io.commands.pop() {
            c.on_command(cmd, wake.deadline_ns, out);
        }
        // Then the must-deliver request, which needs no room in the queue.
        if let Some(reason) = io.live.latch.take_abort() {
            c.on_command(CtlCommand::Abort { reason }, wake.deadline_ns, out);
        }
        // A supervisor that is gone cannot confirm anything: a shot it left
        // armed or flying is aborted, and the thread ends.
        if io.commands.is_abandoned() {
            if c.shot_active() {
                c.fault(CtlAbort::SupervisorGone, wake.deadline_ns, out);
            }
            stopping = true;
        }
        while let Ok(m) = io.rx.pop() {
            c.on_rx(m);
        }
        c.last_sync_us = io.live.last_sync_us.load(Ordering::Relaxed);
        // Recorder loss while a shot is on is an abort.
        let lost = io.record.as_ref().map_or(0, |r| r.producer.lost())
            + io.live.lost_elsewhere.load(Ordering::Relaxed);
        if lost > 0 {
            c.fault(CtlAbort::RecorderOverflow { lost }, wake.deadline_ns, out);
        }
        c.tick(wake.tick, wake.deadline_ns, out);

        for f in out.frames() {
            if io.transport.send(f).is_err() {
                self.send_failures += 1;
                let id = (f.id().raw() & 0x7FF) as u16;
                let _ = io.events.push(CtlEvent::SendFailed {
                    at_ns: wake.deadline_ns,
                    id,
                });
            }
        }
        let sent_ns = now_ns();
        if let Some(rx_ns) = out.setpoint_from_rx_ns {
            self.latency.record(rx_ns, sent_ns);
        }
        for e in out.events() {
            let _ = io.events.push(*e);
        }
        if let Some(sim) = io.sim.as_mut() {
            for x in out.sim.iter().flatten() {
                let _ = sim.push(*x);
            }
        }

        // Live values for the terminal.
        let live = &io.live;
        live.host_state
            .store(c.host_state() as u8, Ordering::Relaxed);
        if let Phase::Flying { t0_ns, .. } = c.phase {
            live.t_since_fire_ns
                .store(wake.deadline_ns as i64 - t0_ns as i64, Ordering::Relaxed);
            live.fired.store(true, Ordering::Relaxed);
        }
        if let Some(m) = c.motion {
            live.set_motion(m.accel_mps2, m.velocity_mps, m.position_m);
        }
        live.ticks.store(wake.tick, Ordering::Relaxed);

        let work_end = now_ns();
        let streak = self.stats.record(wake, work_end, period);
        live.overruns
            .store(self.stats.overruns(), Ordering::Relaxed);
        let lateness = wake.lateness_ns();
        if lateness > c.cfg.late_tick_ns {
            live.late_ticks.fetch_add(1, Ordering::Relaxed);
        }
        live.max_lateness_ns.fetch_max(lateness, Ordering::Relaxed);
        if streak >= c.cfg.overrun_abort_streak {
            let mut extra = Outbox::default();
            c.fault(
                CtlAbort::OverrunStreak { count: streak },
                wake.deadline_ns,
                &mut extra,
            );
            for f in extra.frames() {
                let _ = io.transport.send(f);
            }
            for e in extra.events() {
                let _ = io.events.push(*e);
            }
        }
        if let Some(rec) = io.record.as_mut() {
            let t = wake.deadline_ns;
            if let Some(row) = out.setpoint_row {
                let _ = rec.producer.push_row(rec.setpoint, t, &row);
            }
            let timing = LoopTiming {
                period_s: self
                    .prev_woke
                    .map_or(period as f64, |p| (wake.woke_ns - p) as f64)
                    * 1e-9,
                jitter_s: wake.lateness_ns() as f64 * 1e-9,
                compute_s: (work_end - wake.woke_ns) as f64 * 1e-9,
                overruns: self.stats.overruns(),
            };
            let _ = rec.producer.push_timing(rec.timing, t, &timing);
            for e in out.events() {
                let mut text = StackText::default();
                let level = describe_event(e, &mut text);
                let _ = rec.producer.push_event(t, level, "control", text.as_str());
            }
        }
        self.prev_woke = Some(wake.woke_ns);
        !stopping
    }

    /// The loop's report, at its end.
    pub fn report(self, grant: RtGrant) -> CtlReport {
        let allocs = crate::alloc_count::count().map(|n| n - self.alloc_start.unwrap_or(n));
        CtlReport {
            grant,
            timing: self.stats.summary(),
            latency: self.latency.summary(),
            send_failures: self.send_failures,
            final_phase: self.c.phase,
            allocations_after_start: allocs,
        }
    }
}

/// Writes an event's text for `/events`; returns its level.
fn describe_event(e: &CtlEvent, t: &mut StackText) -> Level {
    let ms = |ns: u64| ns as f64 * 1e-6;
    match e {
        CtlEvent::NodesHealthy { .. } => {
            let _ = write!(t, "every node heard");
            Level::Info
        }
        CtlEvent::NodeLost {
            node, silent_ns, ..
        } => {
            let _ = write!(t, "node #{node} silent for {:.1} ms", ms(*silent_ns));
            Level::Warning
        }
        CtlEvent::Fired { .. } => {
            let _ = write!(t, "HOST_Fire sent: t = 0");
            Level::Info
        }
        CtlEvent::FireConfirmed { .. } => {
            let _ = write!(t, "the sled reports Firing");
            Level::Info
        }
        CtlEvent::PulseComplete { .. } => {
            let _ = write!(t, "pulse complete: braking");
            Level::Info
        }
        CtlEvent::SledAtRest { .. } => {
            let _ = write!(t, "the sled is at rest");
            Level::Info
        }
        CtlEvent::SledSafe { reason, .. } => {
            let _ = write!(t, "the sled confirms Safe (reason {reason})");
            Level::Info
        }
        CtlEvent::Aborted { why, .. } => {
            let _ = write!(t, "control loop abort: {why:?}");
            Level::Error
        }
        CtlEvent::SledRejected { reason, .. } => {
            let _ = write!(t, "the sled refused a command: {reason}");
            Level::Warning
        }
        CtlEvent::SendFailed { id, .. } => {
            let _ = write!(t, "could not send frame 0x{id:03x}");
            Level::Warning
        }
    }
}

#[cfg(test)]
mod tests {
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
        let aborts = s
            .count(|m| matches!(m, Message::HostAbort(a) if a.reason == WireReason::HeartbeatLost));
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
            while live.ticks.load(Ordering::Relaxed) < from + ticks
                && std::time::Instant::now() < until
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
}
