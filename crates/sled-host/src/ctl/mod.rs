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

mod driver;
pub use driver::*;

#[cfg(test)]
mod tests;
