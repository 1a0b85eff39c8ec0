//! The shot runner: one shot from plan to closed record.
//!
//! ```text
//!  plan ─► confirm ─► record opened (t = 0 planned one countdown ahead)
//!       ─► threads: receive, control (SCHED_FIFO), lockstep simulator
//!       ─► connect (watchdog: Disconnected → Idle) ─► reset a Safe sled
//!       ─► profile upload (CRC) ─► DAQ streams ─► pre-shot window: zero,
//!          noise, range ─► arm blockers ─► HOST_Arm (token, profile CRC)
//!       ─► countdown ─► HOST_Fire at t = 0 (from the control thread, on
//!          its tick) ─► fly, brake, at rest ─► Safe
//!       ─► post-shot: pulse acceptance, peaks, summary, record closed
//! ```
//!
//! The supervisor (the caller's thread) owns the shot's state machine
//! ([`crate::state::Machine`]) and steps it with what the control thread
//! reports (pulse complete, at rest, its own aborts, the sled's safe
//! confirmation), with the operator's abort (Ctrl-C or `abort` on stdin,
//! through an `AtomicBool`), and with time (the arm window; the wait for a
//! safe sled). Every action the machine returns is carried out here:
//! commanding the sled safe goes to the control thread, which sends
//! `HOST_Abort` every 10 ms until the sled says Safe; if it never does, the
//! host heartbeat stops so the sled's own watchdog takes it safe.
//!
//! **Why t = 0 is planned.** The record's time origin is the fire command
//! (`sled_record::shot`), and a record's origin is fixed when it is created.
//! So the runner creates the record once the operator has confirmed, with
//! t = 0 one countdown ahead (3 s by default) on the control loop's tick
//! grid; connecting, the upload, the pre-shot window and arming happen in
//! the countdown (all of them are in the record, at negative times), and
//! the control thread sends `HOST_Fire` on exactly that tick. If the rig is
//! not armed by then, the shot is aborted.
//!
//! Files: this one holds the supervisor (`Shot`: start, its engines, the
//! sequence, the state machine's actions); `checks` its steps before the
//! arm, `finish` the post-shot work, `meta` what the record says besides the
//! data, `types` the options, the observer and the result.

mod checks;
mod finish;
mod meta;
mod types;

use meta::*;
pub use meta::{node_channels, record_id, sled_signals};
pub use types::*;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use serde::Serialize;
use sled_can::clock::{Clock, MonotonicClock};
use sled_can::{OpenOptions, Transport};
use sled_protocol::CanMessage;
use sled_protocol::msg::{
    AbortReason as WireReason, DaqState, HostArm, HostFire, HostProfileBegin, HostReset, HostState,
    HostStateRequest, NodeTarget, ProfileState, RejectReason, ResetScope, SledProfileStatus,
    SledState, SledStatus, StateRequestKind,
};
use sled_protocol::secoc::RigKey;
use sled_record::{
    Backpressure, Level, Outcome as RecordOutcome, Peak, Producer, RecordSpec, RecordSummary,
    Recorder, Signal, SignalKind, shot,
};

use crate::acceptance::{self, Verdict};
use crate::channels::ChannelMap;
use crate::cosim::{self, CoSim, HostWorld};
use crate::ctl::{
    self, Controller, CtlConfig, CtlIo, CtlLoop, CtlRecord, CtlReport, SpawnOptions, TickGrid,
};
use crate::error::{HostError, Result};
use crate::lockstep::{self, Lockstep, LockstepSummary, SimRecord, design_signals};
use crate::msg::{
    CtlAbort, CtlCommand, CtlEvent, Live, MAX_INPUTS, daq_fault_text, sled_fault_text,
};
use crate::plan::Plan;
use crate::preshot::{self, ChannelSpec, ChannelZero};
use crate::rt::{LoopSummary, RtRequest};
use crate::rx::{self, DaqBeat, Rx, RxCommand, RxIo, RxRecord, RxReport, RxSummary};
use crate::state::{
    AbortReason, Action, ArmBlocker, Event, Machine, Nanos, SafeConfirmation, State, StateKind,
    TestToken, Timing,
};
use crate::timer_check;

use sled_units::STANDARD_GRAVITY_MPS2 as G;
const MS: u64 = 1_000_000;

/// Runs one shot of `plan` in real time: the engines on threads of their
/// own (control at SCHED_FIFO where granted), on the OS clock, on the bus
/// the options or the rig file name.
pub fn run_shot(plan: &Plan, opts: &RunOptions, obs: &mut dyn Observer) -> Result<ShotResult> {
    run_shot_on(plan, opts, None, obs)
}

/// Runs one shot of `plan` on the deterministic co-simulation `world`
/// ([`crate::cosim`]): the same supervisor and engines as [`run_shot`],
/// stepped in this thread on the world's simulated clock with the world's
/// rig nodes, on its in-process bus ([`cosim::BUS_NAME`]). The same plan,
/// options and world give the same shot on any machine.
pub fn run_shot_cosim(
    plan: &Plan,
    opts: &RunOptions,
    world: &mut CoSim,
    obs: &mut dyn Observer,
) -> Result<ShotResult> {
    run_shot_on(plan, opts, Some(world), obs)
}

fn run_shot_on(
    plan: &Plan,
    opts: &RunOptions,
    world: Option<&mut CoSim>,
    obs: &mut dyn Observer,
) -> Result<ShotResult> {
    obs.plan(plan);
    if !opts.yes && !obs.confirm(plan) {
        return Ok(ShotResult::declined());
    }
    let mut shot = Shot::start(plan, opts, world)?;
    let end = shot.sequence(obs);
    shot.finish(end, obs)
}

/// How the sequence ended before the post-shot work.
enum SeqEnd {
    /// The machine reached a final state (Safe, or Aborted confirmed or not).
    Final,
    /// The sequence stopped before arming, or could not go on: the reason.
    Stopped(String),
}

struct Shot<'p> {
    plan: &'p Plan,
    opts: &'p RunOptions,
    rec: Option<Recorder>,
    sup_prod: Producer,
    plan_prod: Producer,
    sup_tx: Box<dyn Transport>,
    ctl_cmd: rtrb::Producer<CtlCommand>,
    ctl_events: rtrb::Consumer<CtlEvent>,
    rx_cmd: mpsc::Sender<RxCommand>,
    rx_reports: mpsc::Receiver<RxReport>,
    live: Arc<Live>,
    engines: Engines<'p>,
    /// The one clock of the shot: the OS's, or the co-simulation's.
    clock: Arc<dyn Clock>,
    machine: Machine,
    base_sent: Option<HostState>,
    t0_ns: u64,
    status: Option<(u64, SledStatus)>,
    profile_status: Option<SledProfileStatus>,
    daq_beats: Vec<Option<(u64, DaqBeat)>>,
    collected: Vec<(usize, u64, [f64; MAX_INPUTS])>,
    daq_recording: bool,
    locked: Vec<bool>,
    last_reject: Option<RejectReason>,
    reject_events: u64,
    last_live: u64,
    operator_abort_seen: bool,
    notes: Vec<String>,
    preshot: Vec<ChannelZero>,
    fired_at: Option<u64>,
    ended_by: Option<AbortReason>,
    /// The rig key HOST_Arm and HOST_Fire are signed with.
    key: RigKey,
}

/// How often [`Shot::command`] tries a full queue, 0.5 ms apart.
const COMMAND_TRIES: u32 = 200;

/// Where the receive, control and lockstep engines run.
enum Engines<'p> {
    /// Each on a thread of its own, in real time.
    Threads {
        ctl: Option<std::thread::JoinHandle<CtlReport>>,
        rx: Option<std::thread::JoinHandle<RxSummary>>,
        sim: Option<std::thread::JoinHandle<LockstepSummary>>,
        sim_stop: Arc<AtomicBool>,
    },
    /// Stepped by the supervisor on a co-simulation's clock.
    CoSim(Box<HostWorld<'p>>),
}

impl Engines<'_> {
    /// Stops the engines and returns their reports. The control loop is
    /// stopped through the latch, which needs no room in a queue, so no
    /// join waits on a Stop that was not delivered; the receive thread's
    /// channel is unbounded (and a gone thread makes the send fail and the
    /// join return at once).
    fn stop(
        &mut self,
        live: &Live,
        rx_cmd: &mpsc::Sender<RxCommand>,
    ) -> (Option<CtlReport>, RxSummary, LockstepSummary) {
        live.latch.request_stop();
        match self {
            Engines::Threads {
                ctl,
                rx,
                sim,
                sim_stop,
            } => {
                // The control loop first: the simulator is told to stop only
                // once the last input it will be handed is in its queue.
                let ctl_report = ctl.take().and_then(|h| h.join().ok());
                sim_stop.store(true, Ordering::Release);
                let _ = rx_cmd.send(RxCommand::Stop);
                let rx_sum = rx.take().and_then(|h| h.join().ok()).unwrap_or_default();
                let sim_sum = sim.take().and_then(|h| h.join().ok()).unwrap_or_default();
                (ctl_report, rx_sum, sim_sum)
            }
            Engines::CoSim(world) => world.finish(),
        }
    }
}

impl<'p> Shot<'p> {
    fn start(
        plan: &'p Plan,
        opts: &'p RunOptions,
        mut world: Option<&'p mut CoSim>,
    ) -> Result<Shot<'p>> {
        let rig = &plan.req.rig;
        // A co-simulated shot is on the world's own bus, whatever the
        // options and the rig file name.
        let iface = if world.is_some() {
            cosim::BUS_NAME.to_string()
        } else {
            opts.bus
                .clone()
                .unwrap_or_else(|| rig.can.interface.clone())
        };
        let clock: Arc<dyn Clock> = match &world {
            Some(w) => w.clock(),
            None => Arc::new(MonotonicClock),
        };
        let now_ns = || clock.now().as_nanos();
        // The key first: a missing or bad key stops here, before the bus.
        let key = sled_config::key::key_for_interface(rig, &iface)
            .map_err(|e| HostError::Rig(e.to_string()))?;
        let mut open = || -> Result<Box<dyn Transport>> {
            match world.as_deref_mut() {
                Some(w) => w.join(),
                None => Ok(sled_can::open(&iface, &OpenOptions::default())?),
            }
        };
        let rx_tx: Arc<dyn Transport> = Arc::from(open()?);
        let ctl_tx: Arc<dyn Transport> = Arc::from(open()?);
        let sup_tx = open()?;

        // The tick grid and t = 0.
        let period = plan.period_ns;
        let start_ns = (now_ns() / period + 20) * period;
        let grid = TickGrid {
            start_ns,
            period_ns: period,
        };
        let t0_ns = grid.at_or_after(start_ns + (opts.countdown_s.max(0.5) * 1e9) as u64);

        // The record.
        let id = opts
            .record_id
            .clone()
            .unwrap_or_else(|| record_id(&opts.out_dir, &plan.req.test.id));
        let mut spec = RecordSpec::new(id, t0_ns);
        spec.rig = rig.name.clone();
        spec.pulse = plan.req.pulse.id.clone();
        spec.seat = format!(
            "{} (load limiter {})",
            plan.req.seat.name,
            limiter_text(plan)
        );
        spec.software = opts.software.clone();
        // Refused here, before arming, when the directory has not the room for the record.
        let record_options = crate::room::record_options(plan, opts)?;
        let queue = record_options.queue_capacity;
        let mut rec = Recorder::create(&opts.out_dir, &spec, record_options)?;
        let bus = rec.add_can_bus(&bus_topic(&iface))?;
        let sled_group = rec.add_group(
            SignalKind::Measured,
            shot::GROUP_SLED,
            &sled_signals(&plan.channels),
        )?;
        let profile_group = rec.add_group(
            SignalKind::Command,
            shot::GROUP_PROFILE,
            &[
                Signal::new(shot::TARGET_ACCEL, "g"),
                Signal::new(shot::COMMAND_ACCEL, "g"),
                Signal::new(shot::COMMAND_VELOCITY, "m/s"),
                Signal::new(shot::COMMAND_POSITION, "m"),
            ],
        )?;
        let setpoint_group = rec.add_group(
            SignalKind::Command,
            shot::GROUP_SETPOINT,
            &[
                Signal::new(shot::SETPOINT_ACCEL, "g"),
                Signal::new(shot::FEEDBACK_ACCEL, "g"),
            ],
        )?;
        let timing_group = rec.add_loop_timing()?;
        let design: Vec<Signal> = design_signals()
            .into_iter()
            .map(|(n, u)| Signal::new(n, u))
            .collect();
        let pred_group =
            rec.add_group(SignalKind::SimPrediction, shot::GROUP_SIM_DESIGN, &design)?;
        let lock_group = rec.add_group(SignalKind::SimLockstep, shot::GROUP_SIM_DESIGN, &design)?;
        let mut plan_prod = rec.producer_with("plan", 1 << 14, Backpressure::Wait)?;
        let sup_prod = rec.producer_with("supervisor", 1 << 14, Backpressure::Wait)?;
        // The real-time threads never wait for the writer (a full queue is
        // counted loss, which aborts the shot); a co-simulated shot runs
        // faster than real time, so its engines wait for room instead and
        // the result never depends on how fast the disk is.
        let engine_bp = if world.is_some() {
            Backpressure::Wait
        } else {
            Backpressure::Drop
        };
        let ctl_prod = rec.producer_with("control", queue, engine_bp)?;
        let rx_prod = rec.producer_with("can-rx", 1 << 18, engine_bp)?;
        let sim_prod = rec.producer_with("lockstep", queue, engine_bp)?;
        write_metadata(&rec, plan, opts, &iface, world.is_some(), t0_ns)?;

        // The command trajectory and the prediction, on the fire time base.
        let traj = &plan.profile.trajectory;
        let (mut v, mut x) = (0.0f64, 0.0f64);
        for (k, a) in plan.command_mps2.iter().enumerate() {
            let t = t0_ns + k as u64 * period;
            let target = traj.target_accel_mps2.get(k).copied().unwrap_or(0.0);
            let _ = plan_prod.push_row(profile_group, t, &[target / G, a / G, v, x]);
            let v_next = v + a * traj.dt_s;
            x += 0.5 * (v + v_next) * traj.dt_s;
            v = v_next;
        }
        for (t, row) in plan.prediction.times_s.iter().zip(&plan.prediction.design) {
            let _ = plan_prod.push_row(pred_group, (t0_ns as f64 + t * 1e9) as u64, row);
        }
        let created = now_ns();
        for w in &plan.warnings {
            let _ = plan_prod.push_event(created, Level::Warning, "plan", w);
        }

        // The threads and their queues.
        let live = Arc::new(Live::new(plan.channels.channels.len()));
        let (rx_ctl_p, rx_ctl_c) = rtrb::RingBuffer::new(4096);
        let (cmd_p, cmd_c) = rtrb::RingBuffer::new(64);
        let (ev_p, ev_c) = rtrb::RingBuffer::new(1024);
        let (sim_p, sim_c) = rtrb::RingBuffer::new(1 << 13);
        let (rx_cmd_tx, rx_cmd_rx) = mpsc::channel();
        let (rx_rep_tx, rx_rep_rx) = mpsc::channel();
        let rx_io = RxIo {
            transport: rx_tx,
            to_ctl: rx_ctl_p,
            to_sup: rx_rep_tx,
            commands: rx_cmd_rx,
            live: live.clone(),
            record: Some(RxRecord {
                producer: rx_prod,
                bus,
                sled: sled_group,
            }),
        };
        let _ = rx_cmd_tx.send(RxCommand::SetT0(t0_ns));
        let sim_record = SimRecord {
            producer: sim_prod,
            group: lock_group,
            t0_ns,
        };
        let controller = Controller::new(ctl_config(plan, opts));
        let ctl_io = CtlIo {
            transport: ctl_tx,
            rx: rx_ctl_c,
            commands: cmd_c,
            events: ev_p,
            sim: Some(sim_p),
            live: live.clone(),
            record: Some(CtlRecord {
                producer: ctl_prod,
                setpoint: setpoint_group,
                timing: timing_group,
            }),
        };
        let engines = match world {
            // The same engines, stepped by the supervisor on the world's clock.
            Some(world) => Engines::CoSim(Box::new(HostWorld::new(
                world,
                Rx::new(plan.channels.clone(), rx_io),
                (CtlLoop::new(controller), ctl_io),
                (
                    Lockstep::new(
                        plan.stream(),
                        Some(sim_record),
                        plan.sim_end_s(),
                        live.clone(),
                    ),
                    sim_c,
                ),
                grid,
            ))),
            None => {
                let rx = rx::spawn(
                    plan.channels.clone(),
                    rx_io,
                    opts.rt.fifo_priority.map(|p| (p - 10).max(1)),
                )
                .map_err(|source| HostError::Thread {
                    what: "receive",
                    source,
                })?;
                let sim_stop = Arc::new(AtomicBool::new(false));
                let sim = lockstep::spawn(
                    plan.stream(),
                    sim_c,
                    Some(sim_record),
                    plan.sim_end_s(),
                    sim_stop.clone(),
                    live.clone(),
                )
                .map_err(|source| HostError::Thread {
                    what: "lockstep simulator",
                    source,
                })?;
                let ctl = ctl::spawn(
                    controller,
                    ctl_io,
                    SpawnOptions {
                        rt: opts.rt,
                        start_ns,
                    },
                )
                .map_err(|source| HostError::Thread {
                    what: "control",
                    source,
                })?;
                Engines::Threads {
                    ctl: Some(ctl),
                    rx: Some(rx),
                    sim: Some(sim),
                    sim_stop,
                }
            }
        };

        let sled_timeout = rig
            .node_of_kind(sled_config::NodeKind::Sled)
            .map_or(0.06, |n| n.heartbeat_timeout_s);
        let machine = Machine::new(Timing {
            arm_window: u64::from(plan.arm_window_s) * 1_000_000_000,
            safe_confirm_timeout: 500 * MS,
            sled_watchdog_timeout: (sled_timeout * 1e9) as u64 + 250 * MS,
        });
        let n_daq = plan.channels.daq.len();
        Ok(Shot {
            plan,
            opts,
            rec: Some(rec),
            sup_prod,
            plan_prod,
            sup_tx,
            ctl_cmd: cmd_p,
            ctl_events: ev_c,
            rx_cmd: rx_cmd_tx,
            rx_reports: rx_rep_rx,
            live,
            engines,
            clock,
            machine,
            base_sent: None,
            t0_ns,
            status: None,
            profile_status: None,
            daq_beats: vec![None; n_daq],
            collected: Vec::new(),
            daq_recording: false,
            locked: vec![false; 1 + n_daq],
            last_reject: None,
            reject_events: 0,
            last_live: 0,
            operator_abort_seen: false,
            notes: Vec::new(),
            preshot: Vec::new(),
            fired_at: None,
            ended_by: None,
            key,
        })
    }

    /// The shot's clock, ns: the OS's monotonic clock, or the co-simulation's.
    fn now_ns(&self) -> u64 {
        self.clock.now().as_nanos()
    }

    /// Lets `d` pass: a sleep in real time; on the co-simulation, every
    /// event of the next `d` of simulated time.
    fn pause(&mut self, d: Duration) {
        match &mut self.engines {
            Engines::Threads { .. } => std::thread::sleep(d),
            Engines::CoSim(world) => world.advance(d),
        }
    }

    /// Whether the shot runs on a co-simulation's clock.
    fn virtual_time(&self) -> bool {
        matches!(self.engines, Engines::CoSim(_))
    }

    fn event(&mut self, level: Level, text: &str, obs: &mut dyn Observer) {
        tracing::debug!(?level, text, "shot event");
        let _ = self.sup_prod.push_event(self.now_ns(), level, "host", text);
        obs.note(level, text);
        if level >= Level::Warning {
            self.notes.push(text.to_string());
        }
    }

    fn node_name(&self, watch_index: usize) -> String {
        if watch_index == 0 {
            "sled".into()
        } else {
            self.plan
                .channels
                .daq
                .get(watch_index - 1)
                .map_or_else(|| format!("node #{watch_index}"), |d| d.name.clone())
        }
    }

    /// Hands `c` to the control thread. An abort goes through the latch,
    /// which needs no room; other commands wait a bounded time for room in
    /// the queue (64 commands, drained every period). A control thread that
    /// takes nothing for that long is stalled or gone: the shot is aborted
    /// through the latch and the failure is said, once, by the caller.
    fn command(&mut self, c: CtlCommand) -> Result<()> {
        if let CtlCommand::Abort { reason } = c {
            self.live.latch.request_abort(reason);
            return Ok(());
        }
        if c == CtlCommand::Stop {
            self.live.latch.request_stop();
            return Ok(());
        }
        let mut c = c;
        for _ in 0..COMMAND_TRIES {
            match self.ctl_cmd.push(c) {
                Ok(()) => return Ok(()),
                Err(rtrb::PushError::Full(back)) => {
                    c = back;
                    self.pause(Duration::from_micros(500));
                }
            }
        }
        self.live.latch.request_abort(WireReason::Internal);
        Err(HostError::Rig(format!(
            "the control thread took no command for {} ms ({c:?} not delivered): the sled is commanded safe",
            COMMAND_TRIES / 2
        )))
    }

    /// [`Shot::command`] from a place that cannot return the error: it is
    /// said as an error event (and kept for the summary).
    fn command_or_say(&mut self, c: CtlCommand, obs: &mut dyn Observer) {
        if let Err(e) = self.command(c) {
            self.event(Level::Error, &e.to_string(), obs);
        }
    }

    /// Sends a frame the sequence does not depend on at once (a disarm, a
    /// reset after an abort); a failure is said, not dropped.
    fn send_or_say(&mut self, what: &str, m: &impl CanMessage, obs: &mut dyn Observer) {
        if let Err(e) = self.send(m) {
            self.event(Level::Error, &format!("could not send {what}: {e}"), obs);
        }
    }

    fn send(&mut self, m: &impl CanMessage) -> Result<()> {
        let f = m.to_frame()?;
        let mut last = None;
        for _ in 0..50 {
            match self.sup_tx.send(&f) {
                Ok(()) => return Ok(()),
                Err(e) if e.is_transient() => {
                    last = Some(e);
                    self.pause(Duration::from_millis(1));
                }
                Err(e) => return Err(e.into()),
            }
        }
        Err(last.map_or_else(
            || HostError::Rig("the bus refused a frame".into()),
            HostError::from,
        ))
    }

    /// Steps the machine and carries out its actions.
    fn step(&mut self, now: Nanos, ev: Event, obs: &mut dyn Observer) -> crate::state::Step {
        let step = self.machine.step(now, ev);
        if let Some((from, to)) = step.transition {
            tracing::info!(from = from.name(), to = to.name(), "state transition");
            let _ = self.sup_prod.push_state(now, from.name(), to.name());
            obs.step(&format!("state {from} → {to}"));
        }
        for a in step.actions.clone() {
            match a {
                Action::CommandSafe { reason } => {
                    tracing::info!(%reason, "abort: commanding the sled safe");
                    self.ended_by.get_or_insert(reason.clone());
                    self.command_or_say(
                        CtlCommand::Abort {
                            reason: wire_reason(&reason),
                        },
                        obs,
                    );
                    let text = format!("abort: {reason}: commanding the sled safe");
                    self.event(Level::Error, &text, obs);
                }
                Action::StopHeartbeat => {
                    self.command_or_say(CtlCommand::StopHeartbeat, obs);
                    self.event(
                        Level::Error,
                        "no safe confirmation from the sled: host heartbeat stopped so its own watchdog acts",
                        obs,
                    );
                }
                Action::SendDisarm => {
                    // If it cannot go out the sled stays armed but cannot
                    // fire: the host's heartbeat no longer says Armed, and
                    // the arm window runs out.
                    let m = HostStateRequest {
                        target: NodeTarget::Sled,
                        request: StateRequestKind::Idle,
                    };
                    self.send_or_say("the disarm request", &m, obs);
                }
                Action::SendReset => {
                    let m = HostReset {
                        scope: ResetScope::ClearFaults,
                        counter: 0,
                    };
                    self.send_or_say("the reset", &m, obs);
                }
                // Arm and fire are sent by the sequence itself.
                Action::SendArm { .. } | Action::SendFire { .. } => {}
            }
        }
        let base = match self.machine.state().kind() {
            StateKind::Disconnected => HostState::Disconnected,
            StateKind::Idle => HostState::Idle,
            StateKind::Armed => HostState::Armed,
            StateKind::Firing => HostState::Firing,
            StateKind::Braking => HostState::Braking,
            StateKind::Safe => HostState::Safe,
            StateKind::Aborted => HostState::Aborted,
        };
        if self.base_sent != Some(base) {
            self.base_sent = Some(base);
            self.command_or_say(CtlCommand::SetBaseState(base), obs);
        }
        step
    }

    /// Takes everything the threads reported and keeps the machine moving.
    fn pump(&mut self, obs: &mut dyn Observer) {
        let now = self.now_ns();
        while let Ok(r) = self.rx_reports.try_recv() {
            match r {
                RxReport::Status { rx_ns, status } => self.status = Some((rx_ns, status)),
                RxReport::Profile { status, .. } => self.profile_status = Some(status),
                RxReport::DaqBeat { rx_ns, beat } => {
                    if let Some(slot) = self.daq_beats.get_mut(beat.node) {
                        *slot = Some((rx_ns, beat));
                    }
                }
                RxReport::DaqSet { node, t_ns, values } => {
                    if !self.daq_recording {
                        self.collected.push((node, t_ns, values));
                    }
                }
                RxReport::DaqRecording => self.daq_recording = true,
                RxReport::ClockLocked { node } => {
                    if let Some(l) = self.locked.get_mut(node) {
                        *l = true;
                    }
                }
            }
        }
        while let Ok(e) = self.ctl_events.pop() {
            self.on_ctl_event(e, obs);
        }
        if self.opts.abort_flag.load(Ordering::Relaxed) && !self.operator_abort_seen {
            self.operator_abort_seen = true;
            self.event(Level::Error, "operator abort", obs);
            self.step(now, Event::Abort(AbortReason::Operator), obs);
        }
        self.step(now, Event::Tick, obs);
        if now >= self.last_live + 100 * MS {
            self.last_live = now;
            obs.live(&self.live_status(now));
        }
    }

    fn live_status(&self, now: u64) -> LiveStatus {
        let l = &self.live;
        let peaks = self
            .plan
            .channels
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.config.sim.is_some())
            .take(4)
            .map(|(i, c)| (c.config.name.clone(), l.peak(i), c.config.unit.clone()))
            .collect();
        LiveStatus {
            state: l.state(),
            t_s: (now as f64 - self.t0_ns as f64) * 1e-9,
            velocity_mps: l.velocity_mps(),
            position_m: l.position_m(),
            accel_g: l.accel_mps2() / G,
            peaks,
            overruns: l.overruns.load(Ordering::Relaxed),
        }
    }

    fn on_ctl_event(&mut self, e: CtlEvent, obs: &mut dyn Observer) {
        let now = self.now_ns();
        match e {
            CtlEvent::NodesHealthy { at_ns } => {
                self.step(at_ns, Event::NodesHealthy, obs);
            }
            CtlEvent::NodeLost {
                at_ns,
                node,
                silent_ns,
            } => {
                let name = self.node_name(node);
                let text = format!("node {name} silent for {:.0} ms", silent_ns as f64 * 1e-6);
                self.event(Level::Warning, &text, obs);
                self.step(at_ns, Event::NodeLost { node: name }, obs);
            }
            CtlEvent::Fired { t0_ns } => {
                self.fired_at = Some(t0_ns);
                if t0_ns != self.t0_ns {
                    let text = format!(
                        "HOST_Fire went out {:.3} ms after the planned t = 0",
                        (t0_ns as f64 - self.t0_ns as f64) * 1e-6
                    );
                    self.event(Level::Warning, &text, obs);
                }
                obs.step("fired");
            }
            CtlEvent::FireConfirmed { .. } => obs.step("the sled is firing"),
            CtlEvent::PulseComplete { at_ns } => {
                self.step(at_ns, Event::PulseComplete, obs);
            }
            CtlEvent::SledAtRest { at_ns } => {
                self.step(at_ns, Event::SledAtRest, obs);
            }
            CtlEvent::SledSafe { at_ns, reason } => {
                let text = format!("the sled confirms Safe (its reason: {reason})");
                self.event(Level::Info, &text, obs);
                self.step(at_ns, Event::SledSafe, obs);
            }
            CtlEvent::Aborted { at_ns, why } => {
                let _ = at_ns;
                let reason = self.abort_reason(why);
                self.step(now, Event::Abort(reason), obs);
            }
            CtlEvent::SledRejected { reason, .. } => {
                self.last_reject = Some(reason);
                self.reject_events += 1;
                let text = format!("the sled refused a command: {reason}");
                self.event(Level::Warning, &text, obs);
            }
            CtlEvent::SendFailed { id, .. } => {
                let text = format!("the control loop could not send frame 0x{id:03x}");
                self.event(Level::Warning, &text, obs);
            }
        }
    }

    fn abort_reason(&self, why: CtlAbort) -> AbortReason {
        match why {
            CtlAbort::Limit(v) => v.reason(&self.plan.monitor_channels()),
            CtlAbort::NodeLost { node, .. } => AbortReason::HeartbeatLost {
                node: self.node_name(node),
            },
            CtlAbort::SaturatedInput { node, input } => {
                let channel = self
                    .plan
                    .channels
                    .daq
                    .get(node)
                    .and_then(|n| n.input_channel.get(input).copied().flatten())
                    .map_or_else(
                        || format!("input {input} of {}", self.node_name(node + 1)),
                        |c| self.plan.channels.channels[c].config.name.clone(),
                    );
                AbortReason::ChannelSaturated { channel }
            }
            CtlAbort::DaqFault { node, faults } => AbortReason::NodeFault {
                node: self.node_name(node + 1),
                text: if faults & 0x80 != 0 {
                    format!("state Fault ({})", daq_fault_text(faults & 0x7f))
                } else {
                    daq_fault_text(faults)
                },
            },
            CtlAbort::DaqStopped { node, state } => AbortReason::NodeFault {
                node: self.node_name(node + 1),
                text: format!("it stopped streaming mid-shot (now {state}: rebooted or reset)"),
            },
            CtlAbort::OverrunStreak { count } => AbortReason::OverrunStreak { count },
            CtlAbort::RecorderOverflow { lost } => AbortReason::RecorderOverflow {
                channel: format!("{lost} message(s) dropped by a full recorder queue"),
            },
            CtlAbort::SledWentSafe { reason, faults } => AbortReason::SledWentSafe {
                text: format!(
                    "its reason {reason}, latched faults: {}",
                    sled_fault_text(faults)
                ),
            },
            CtlAbort::FireNotTaken => AbortReason::Sequence {
                text: format!(
                    "the sled did not start firing after HOST_Fire (its last refusal: {})",
                    self.last_reject.map_or("none".into(), |r| r.to_string())
                ),
            },
            CtlAbort::NoRest => AbortReason::Sequence {
                text: "the sled did not come to rest after the profile".into(),
            },
            CtlAbort::SupervisorGone => AbortReason::Sequence {
                text: "the supervisor stopped taking part in the shot".into(),
            },
        }
    }

    /// Pumps until `done` holds or `timeout_ns` passes; false on timeout.
    fn wait_for(
        &mut self,
        timeout_ns: u64,
        obs: &mut dyn Observer,
        mut done: impl FnMut(&Shot<'_>) -> bool,
    ) -> bool {
        let until = self.now_ns() + timeout_ns;
        loop {
            self.pump(obs);
            if done(self) {
                return true;
            }
            if self.now_ns() >= until {
                return false;
            }
            self.pause(Duration::from_millis(2));
        }
    }

    fn aborted(&self) -> bool {
        self.machine.state().kind() == StateKind::Aborted
    }

    /// The sequence up to the end of the shot.
    fn sequence(&mut self, obs: &mut dyn Observer) -> SeqEnd {
        let end = match self.sequence_inner(obs) {
            Ok(end) => end,
            Err(e) => SeqEnd::Stopped(e.to_string()),
        };
        // A sequence that stops with the sled armed or moving commands it
        // safe first.
        if let SeqEnd::Stopped(why) = &end
            && matches!(
                self.machine.state().kind(),
                StateKind::Armed | StateKind::Firing | StateKind::Braking
            )
        {
            let text = why.clone();
            self.step(
                self.now_ns(),
                Event::Abort(AbortReason::Sequence { text }),
                obs,
            );
            return self.wait_final(obs);
        }
        end
    }

    fn sequence_inner(&mut self, obs: &mut dyn Observer) -> Result<SeqEnd> {
        macro_rules! stop_if_aborted {
            () => {
                if self.aborted() {
                    return Ok(self.wait_final(obs));
                }
            };
        }
        // 1. Connect.
        obs.step("connecting: waiting for every node's heartbeat");
        let timeout = (self.opts.connect_timeout_s * 1e9) as u64;
        let ok = self.wait_for(timeout, obs, |s| {
            s.machine.state().kind() != StateKind::Disconnected
        });
        stop_if_aborted!();
        if !ok {
            return Ok(SeqEnd::Stopped(format!(
                "no answer from {} within {:.1} s",
                self.silent_nodes().join(", "),
                self.opts.connect_timeout_s
            )));
        }

        // 2. The sled must be Idle; a Safe sled from an earlier shot is reset.
        self.sled_to_idle(obs)?;
        stop_if_aborted!();

        // 3. Node clocks.
        let locked = self.wait_for(1_500 * MS, obs, |s| s.locked.iter().all(|l| *l));
        if !locked {
            let names: Vec<String> = (0..self.locked.len())
                .filter(|i| !self.locked[*i])
                .map(|i| self.node_name(i))
                .collect();
            let text = format!(
                "time sync has no drift estimate yet for {}: its stamps are mapped on the offset alone",
                names.join(", ")
            );
            self.event(Level::Warning, &text, obs);
        }
        stop_if_aborted!();

        // 4. Upload.
        self.upload(obs)?;
        stop_if_aborted!();

        // 5. DAQ streams, the pre-shot window, zeroing.
        let blockers_preshot = self.preshot(obs)?;
        stop_if_aborted!();

        // 6. Arm.
        let mut blockers = self.arm_blockers();
        blockers.extend(blockers_preshot);
        if let Some(b) = self.timer_check(obs) {
            blockers.push(b);
        }
        let token = TestToken(self.plan.token);
        let step = self.step(self.now_ns(), Event::ArmRequest { token, blockers }, obs);
        if let Some(refusal) = step.refusal {
            return Ok(SeqEnd::Stopped(refusal.to_string()));
        }
        obs.step("arming");
        let session_before = self.status.as_ref().map(|(_, s)| s.arm_session);
        let rejects_before = self.reject_events;
        // Echo the challenge the sled announces now (docs/protocol.md).
        let challenge = self.status.as_ref().map_or(0, |(_, s)| s.challenge);
        let arm = HostArm::signed(
            &self.key,
            self.plan.token,
            self.plan.upload.crc(),
            self.plan.arm_window_s,
            challenge,
        )?;
        // The heartbeat says Armed before the sled needs it (at fire).
        self.send(&arm)?;
        let armed = self.wait_for(1_000 * MS, obs, |s| {
            s.reject_events > rejects_before
                || s.status.as_ref().is_some_and(|(_, st)| {
                    st.state == SledState::Armed && Some(st.arm_session) != session_before
                })
        });
        stop_if_aborted!();
        let (session, fire_nonce) = match &self.status {
            Some((_, st)) if armed && st.state == SledState::Armed => {
                (st.arm_session, st.challenge)
            }
            _ => {
                let why = if self.reject_events > rejects_before {
                    format!(
                        "the sled refused HOST_Arm: {}",
                        self.last_reject.map_or("?".into(), |r| r.to_string())
                    )
                } else {
                    "the sled did not confirm the arm within 1 s".into()
                };
                self.step(
                    self.now_ns(),
                    Event::Abort(AbortReason::Sequence { text: why }),
                    obs,
                );
                return Ok(self.wait_final(obs));
            }
        };
        let text = format!("armed: session {session}, token {:08x}", self.plan.token);
        self.event(Level::Info, &text, obs);

        // 7. Countdown to t = 0.
        let fire_lead = 30 * MS;
        let t0 = self.t0_ns;
        if self.now_ns() + fire_lead > t0 {
            self.step(
                self.now_ns(),
                Event::Abort(AbortReason::Sequence {
                    text: format!(
                        "the rig was not armed before t = 0: the countdown ({:.1} s) is too short for this rig",
                        self.opts.countdown_s
                    ),
                }),
                obs,
            );
            return Ok(self.wait_final(obs));
        }
        obs.step(&format!(
            "armed: firing at t = 0, in {:.1} s",
            (t0 - self.now_ns()) as f64 * 1e-9
        ));
        let remaining = (t0 - fire_lead).saturating_sub(self.now_ns());
        self.wait_for(remaining, obs, |s| {
            s.machine.state().kind() != StateKind::Armed
        });
        if self.machine.state().kind() != StateKind::Armed {
            if let State::Idle = self.machine.state() {
                return Ok(SeqEnd::Stopped(
                    "the arm window expired before the fire: the sled was disarmed".into(),
                ));
            }
            return Ok(self.wait_final(obs));
        }
        let step = self.step(t0, Event::FireRequest { token }, obs);
        if step.arm_expired {
            return Ok(SeqEnd::Stopped(
                "the arm window expired before the fire: the sled was disarmed".into(),
            ));
        }
        if let Some(r) = step.refusal {
            return Ok(SeqEnd::Stopped(r.to_string()));
        }
        if step
            .actions
            .iter()
            .any(|a| matches!(a, Action::SendFire { .. }))
        {
            let fire = HostFire::signed(&self.key, self.plan.token, session, fire_nonce)?;
            self.command(CtlCommand::Fire { fire, at_ns: t0 })?;
        }

        // 8. The shot.
        let profile_s = self.plan.command_mps2.len() as f64 * self.plan.period_ns as f64 * 1e-9;
        let budget = ((profile_s + 8.0) * 1e9) as u64 + (t0.saturating_sub(self.now_ns()));
        let done = self.wait_for(budget, obs, |s| s.machine.state().is_final());
        if !done && !self.machine.state().is_final() {
            self.step(
                self.now_ns(),
                Event::Abort(AbortReason::Sequence {
                    text: "the shot did not end in time".into(),
                }),
                obs,
            );
            return Ok(self.wait_final(obs));
        }
        Ok(SeqEnd::Final)
    }

    /// After an abort: waits for the sled's confirmation (or the machine's
    /// watchdog fallback).
    fn wait_final(&mut self, obs: &mut dyn Observer) -> SeqEnd {
        let t = self.machine.timing();
        let budget = t.safe_confirm_timeout + t.sled_watchdog_timeout + 500 * MS;
        self.wait_for(budget, obs, |s| s.machine.state().is_final());
        SeqEnd::Final
    }
}

impl Drop for Shot<'_> {
    fn drop(&mut self) {
        // Engines still running (an error path) are stopped; after
        // `finish` this finds them stopped already.
        let _ = self.engines.stop(&self.live, &self.rx_cmd);
    }
}

/// The wire reason of an abort.
pub fn wire_reason(r: &AbortReason) -> WireReason {
    match r {
        AbortReason::Operator => WireReason::Operator,
        AbortReason::HeartbeatLost { .. } => WireReason::HeartbeatLost,
        AbortReason::LimitExceeded { what, .. } if what.contains("over-travel") => {
            WireReason::OverTravel
        }
        AbortReason::LimitExceeded { what, .. } if what.contains("over-speed") => {
            WireReason::OverSpeed
        }
        AbortReason::LimitExceeded { .. } => WireReason::Internal,
        AbortReason::ChannelSaturated { .. } => WireReason::ChannelSaturated,
        AbortReason::ChannelStuck { .. } => WireReason::NodeFault,
        AbortReason::AccelOffCommand { .. } => WireReason::AccelDeviation,
        AbortReason::RecorderOverflow { .. } => WireReason::RecorderOverflow,
        AbortReason::OverrunStreak { .. } => WireReason::ControlOverrun,
        AbortReason::SledFault { .. } | AbortReason::NodeFault { .. } => WireReason::NodeFault,
        AbortReason::SledWentSafe { .. } | AbortReason::Sequence { .. } => WireReason::Internal,
    }
}

fn ctl_config(plan: &Plan, opts: &RunOptions) -> CtlConfig {
    let mut c = CtlConfig::for_profile(
        plan.period_ns,
        plan.command_mps2.clone(),
        plan.hold_end,
        plan.brake_start,
        plan.brake_end,
    );
    // The profiler's command is what the sled should do; a learned command
    // is only the feedforward.
    let reference = &plan.profile.trajectory.accel_mps2;
    if reference.len() == c.profile_mps2.len() {
        c.reference_mps2 = reference.clone();
    }
    c.overrun_abort_streak = opts.overrun_abort_streak.max(1);
    c.late_tick_ns = (plan.req.rig.control.late_tick_s * 1e9) as u64;
    c.limits = plan.limits.clone();
    c.monitor_channels = plan.monitor_channels();
    c.input_channel = plan
        .channels
        .daq
        .iter()
        .map(|d| {
            let mut a = [None; MAX_INPUTS];
            for (i, ch) in d.input_channel.iter().enumerate().take(MAX_INPUTS) {
                a[i] = *ch;
            }
            a
        })
        .collect();
    let rig = &plan.req.rig;
    let sled_timeout = rig
        .node_of_kind(sled_config::NodeKind::Sled)
        .map_or(0.06, |n| n.heartbeat_timeout_s);
    let mut watch = vec![("sled".to_string(), (sled_timeout * 1e9) as u64)];
    for d in &plan.channels.daq {
        watch.push((d.name.clone(), (d.heartbeat_timeout_s * 1e9) as u64));
    }
    c.watch = watch;
    c
}
