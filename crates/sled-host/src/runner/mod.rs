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

mod finish;
mod meta;
mod supervisor;
mod types;

use meta::*;
pub use meta::{node_channels, record_id, sled_signals};
use supervisor::{Command, DaqSet, Input, SeqEnd, Supervisor, TimerRule};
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
    AbortReason as WireReason, HostState, HostStateRequest, StateRequestKind,
};
use sled_record::{
    Backpressure, Level, Outcome as RecordOutcome, Peak, Producer, RecordSpec, RecordSummary,
    Recorder, Signal, SignalKind, shot,
};
use sled_worker::{Worker, WorkerError};

use crate::acceptance::{self, Verdict};
use crate::channels::ChannelMap;
use crate::corridor::{ChannelBand, Corridor, CorridorOptions, CorridorTask};
use crate::cosim::{self, CoSim, HostWorld};
use crate::ctl::{
    self, Controller, CtlConfig, CtlIo, CtlLoop, CtlRecord, CtlReport, SpawnOptions, TickGrid,
};
use crate::error::{HostError, Result};
use crate::lockstep::{self, Lockstep, LockstepSummary, SimRecord, design_signals};
use crate::msg::{CtlCommand, CtlEvent, Live, MAX_INPUTS};
use crate::plan::Plan;
use crate::preshot::ChannelZero;
use crate::rt::{LoopSummary, RtRequest};
use crate::rx::{self, Rx, RxCommand, RxIo, RxRecord, RxReport, RxSummary};
use crate::state::{Machine, SafeConfirmation, State, Timing};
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
    // The corridor starts first, so it computes while the operator reads
    // the plan and while the rig is connected and checked.
    // Waited for before anything runs (the confirmation, a co-simulated
    // shot), or taken when ready beside a real-time one.
    let beside_shot = opts.yes && world.is_none();
    let task = opts
        .corridor
        .map(|c| CorridorTask::spawn(plan, c, beside_shot))
        .transpose()?;
    obs.plan(plan);
    // The operator sees the bands before confirming; a co-simulated shot
    // takes them at its start, so its record does not depend on how fast
    // the machine computed them.
    let mut corridor = match task {
        Some(t) if !beside_shot => CorridorSlot::Ready {
            result: t.wait(),
            shown: false,
        },
        Some(t) => CorridorSlot::Pending(t),
        None => CorridorSlot::Off,
    };
    if !opts.yes {
        if let CorridorSlot::Ready { result, shown } = &mut corridor {
            match result {
                Ok(c) => obs.corridor(plan, c),
                Err(e) => obs.note(Level::Warning, &corridor_failed(e)),
            }
            *shown = true;
        }
        if !obs.confirm(plan) {
            return Ok(ShotResult::declined());
        }
    }
    let mut shot = Shot::start(plan, opts, world, corridor)?;
    let end = shot.sequence(obs);
    shot.finish(end, obs)
}

/// The prediction corridor of a shot, as far as it has come.
enum CorridorSlot {
    /// None was asked for.
    Off,
    /// Being computed beside the shot.
    Pending(CorridorTask),
    /// Computed (or failed); `shown`: the operator has seen it already.
    Ready {
        result: Result<Corridor>,
        shown: bool,
    },
    /// Recorded and said; kept for the post-shot verdicts.
    Done(Option<Corridor>),
}

/// The warning of a corridor that could not be computed.
fn corridor_failed(e: &HostError) -> String {
    format!("no prediction corridor for this shot: {e}")
}

/// The supervisor's driver: the shot's I/O (its bus member, the engines'
/// queues, the recorder, the operator) around the [`Supervisor`] step
/// engine, on the shot's one clock.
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
    /// The sequence and the state machine, as a step engine.
    sup: Supervisor<'p>,
    /// Failures of commands the sequence depends on, for its next step.
    failed: Vec<String>,
    /// The DAQ groups of the record, once the pre-shot window opened them.
    daq_groups: Vec<Option<sled_record::SignalGroup>>,
    t0_ns: u64,
    last_live: u64,
    /// Warnings and errors said during the shot, for the summary.
    notes: Vec<String>,
    /// The prediction corridor, and its time bands' group in the record.
    corridor: CorridorSlot,
    corridor_group: Option<(sled_record::SignalGroup, sled_record::SignalGroup)>,
}

/// How often [`Shot::command`] tries a full queue, 0.5 ms apart.
const COMMAND_TRIES: u32 = 200;

/// Where the receive, control and lockstep engines run.
enum Engines<'p> {
    /// Each a worker of its own, in real time.
    Threads {
        ctl: Option<Worker<CtlReport>>,
        rx: Option<Worker<RxSummary>>,
        sim: Option<Worker<LockstepSummary>>,
    },
    /// Stepped by the supervisor on a co-simulation's clock.
    CoSim(Box<HostWorld<'p>>),
}

/// What the engines reported when they stopped, and the worker that did
/// not stop cleanly (a panic), said once.
struct Stopped {
    ctl: Option<CtlReport>,
    rx: RxSummary,
    sim: LockstepSummary,
    failures: Vec<String>,
}

impl Engines<'_> {
    /// Stops the engines, the control loop first: the simulator is asked
    /// to stop only once the last input it will be handed is in its
    /// queue. Each stop is a flag its worker sees at its next look, so no
    /// stop waits on a request that was not delivered.
    fn stop(&mut self) -> Stopped {
        match self {
            Engines::Threads { ctl, rx, sim } => {
                let mut failures = Vec::new();
                let ctl_report = ctl.take().and_then(|w| said(w.stop(), &mut failures));
                let sim_sum = sim.take().and_then(|w| said(w.stop(), &mut failures));
                let rx_sum = rx.take().and_then(|w| said(w.stop(), &mut failures));
                Stopped {
                    ctl: ctl_report,
                    rx: rx_sum.unwrap_or_default(),
                    sim: sim_sum.unwrap_or_default(),
                    failures,
                }
            }
            Engines::CoSim(world) => {
                let (ctl, rx, sim) = world.finish();
                Stopped {
                    ctl,
                    rx,
                    sim,
                    failures: Vec::new(),
                }
            }
        }
    }
}

/// A worker's result, or its failure said into `failures`.
fn said<T>(r: Result<T, WorkerError>, failures: &mut Vec<String>) -> Option<T> {
    r.map_err(|e| failures.push(e.to_string())).ok()
}

impl<'p> Shot<'p> {
    fn start(
        plan: &'p Plan,
        opts: &'p RunOptions,
        mut world: Option<&'p mut CoSim>,
        corridor: CorridorSlot,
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
        let virtual_time = world.is_some();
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
        let corridor_group = match corridor {
            CorridorSlot::Off => None,
            _ => Some((
                rec.add_group(
                    SignalKind::SimPrediction,
                    shot::GROUP_SIM_CORRIDOR_LOW,
                    &Corridor::band_signals(shot::CORRIDOR_LOW),
                )?,
                rec.add_group(
                    SignalKind::SimPrediction,
                    shot::GROUP_SIM_CORRIDOR_HIGH,
                    &Corridor::band_signals(shot::CORRIDOR_HIGH),
                )?,
            )),
        };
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
                )?;
                let sim = lockstep::spawn(
                    plan.stream(),
                    sim_c,
                    Some(sim_record),
                    plan.sim_end_s(),
                    live.clone(),
                )?;
                let ctl = ctl::spawn(
                    controller,
                    ctl_io,
                    SpawnOptions {
                        rt: opts.rt,
                        start_ns,
                    },
                )?;
                Engines::Threads {
                    ctl: Some(ctl),
                    rx: Some(rx),
                    sim: Some(sim),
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
        let control = &rig.control;
        let timer_rule = if virtual_time {
            TimerRule::Virtual
        } else {
            TimerRule::Judge {
                tolerance: timer_check::Tolerance {
                    late_tick_s: control.late_tick_s,
                    max_late_fraction: control.max_late_fraction,
                },
                enforce: !sled_can::is_virtual(&iface),
            }
        };
        let sup = Supervisor::new(plan, opts, machine, key, timer_rule, t0_ns);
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
            sup,
            failed: Vec::new(),
            daq_groups: Vec::new(),
            t0_ns,
            last_live: 0,
            notes: Vec::new(),
            corridor,
            corridor_group,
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

    /// An event at `at_ns`: into the record, to the operator, and (a
    /// warning or worse) into the summary.
    fn event(&mut self, at_ns: u64, level: Level, text: &str, obs: &mut dyn Observer) {
        tracing::debug!(?level, text, "shot event");
        obs.note(level, text);
        self.event_unsaid(at_ns, level, text);
    }

    /// An event the operator has already been shown (before confirming):
    /// into the record and the summary only.
    fn event_unsaid(&mut self, at_ns: u64, level: Level, text: &str) {
        let _ = self.sup_prod.push_event(at_ns, level, "host", text);
        if level >= Level::Warning {
            self.notes.push(text.to_string());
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

    /// Sends a frame the sequence does not depend on (the DAQ streams'
    /// stop after the shot); a failure is said, not dropped.
    fn send_or_say(&mut self, what: &str, m: &impl CanMessage, obs: &mut dyn Observer) {
        let sent = m
            .to_frame()
            .map_err(HostError::from)
            .and_then(|f| self.send_frame(&f));
        if let Err(e) = sent {
            self.say_error(&format!("could not send {what}: {e}"), obs);
        }
    }

    /// A failure nothing waits on, said now as an error event.
    fn say_error(&mut self, text: &str, obs: &mut dyn Observer) {
        let now = self.now_ns();
        self.event(now, Level::Error, text, obs);
    }

    /// Sends `f` on the supervisor's bus member, retrying a full queue for
    /// up to 50 ms.
    fn send_frame(&mut self, f: &sled_protocol::Frame) -> Result<()> {
        let mut last = None;
        for _ in 0..50 {
            match self.sup_tx.send(f) {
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

    /// One step of the supervisor at the shot clock's now: hands it what
    /// the engines reported and carries out what it returns.
    fn pump(&mut self, obs: &mut dyn Observer) {
        let now = self.now_ns();
        let mut inputs: Vec<Input> = self.failed.drain(..).map(Input::Failed).collect();
        inputs.extend(self.rx_reports.try_iter().map(Input::Rx));
        while let Ok(e) = self.ctl_events.pop() {
            inputs.push(Input::Ctl(e));
        }
        if self.opts.abort_flag.load(Ordering::Relaxed) {
            inputs.push(Input::OperatorAbort);
        }
        let live = &self.live;
        inputs.push(Input::Timer(timer_check::TimerSample {
            ticks: live.ticks.load(Ordering::Relaxed),
            late_ticks: live.late_ticks.load(Ordering::Relaxed),
            max_lateness_ns: live.max_lateness_ns.load(Ordering::Relaxed),
        }));
        for c in self.sup.step(now, inputs) {
            self.execute(c, obs);
        }
        if now >= self.last_live + 100 * MS {
            self.last_live = now;
            obs.live(&self.live_status(now));
        }
        self.take_corridor(false, obs);
    }

    /// Takes the corridor once it is ready (`wait`: waits for it): records
    /// it, shows it unless the operator saw it before confirming, and says
    /// its warnings (or its failure) once.
    fn take_corridor(&mut self, wait: bool, obs: &mut dyn Observer) {
        let slot = std::mem::replace(&mut self.corridor, CorridorSlot::Done(None));
        let (result, shown) = match slot {
            CorridorSlot::Pending(t) if wait || t.is_finished() => (t.wait(), false),
            CorridorSlot::Ready { result, shown } => (result, shown),
            other => {
                self.corridor = other;
                return;
            }
        };
        let now = self.now_ns();
        let c = match result {
            Ok(c) => c,
            Err(e) => {
                let text = corridor_failed(&e);
                if shown {
                    self.event_unsaid(now, Level::Warning, &text);
                } else {
                    self.event(now, Level::Warning, &text, obs);
                }
                return;
            }
        };
        if !shown {
            obs.corridor(self.plan, &c);
        }
        if let Some((low_group, high_group)) = self.corridor_group {
            for (t_s, low, high) in c.band_rows() {
                let at = (self.t0_ns as f64 + t_s * 1e9) as u64;
                let _ = self.plan_prod.push_row(low_group, at, &low);
                let _ = self.plan_prod.push_row(high_group, at, &high);
            }
        }
        let kept = match &self.rec {
            Some(rec) => rec.add_metadata_from(shot::META_CORRIDOR, &c.meta()),
            None => Ok(()),
        };
        if let Err(e) = kept {
            self.say_error(
                &format!("could not record the prediction corridor: {e}"),
                obs,
            );
        }
        let r = &c.result;
        self.event_unsaid(
            now,
            Level::Info,
            &format!(
                "prediction corridor: {} samples (seed {}), {} failed",
                r.samples, r.seed, r.failed
            ),
        );
        for w in c.warnings(self.plan) {
            if shown {
                self.event_unsaid(now, Level::Warning, &w);
            } else {
                self.event(now, Level::Warning, &w, obs);
            }
        }
        self.corridor = CorridorSlot::Done(Some(c));
    }

    /// Carries out one command of the supervisor. A failure of one the
    /// sequence depends on goes back to it at its next step; any other is
    /// said.
    fn execute(&mut self, c: Command, obs: &mut dyn Observer) {
        match c {
            Command::Send {
                what,
                frame,
                required,
            } => {
                if let Err(e) = self.send_frame(&frame) {
                    if required {
                        self.failed.push(e.to_string());
                    } else {
                        self.say_error(&format!("could not send {what}: {e}"), obs);
                    }
                }
            }
            Command::Ctl { command, required } => {
                if let Err(e) = self.command(command) {
                    if required {
                        self.failed.push(e.to_string());
                    } else {
                        self.say_error(&e.to_string(), obs);
                    }
                }
            }
            // A gone receive thread is noticed by its join.
            Command::Rx(c) => {
                let _ = self.rx_cmd.send(c);
            }
            Command::Event { at_ns, level, text } => self.event(at_ns, level, &text, obs),
            Command::Say(text) => obs.step(&text),
            Command::Transition { at_ns, from, to } => {
                tracing::info!(from = from.name(), to = to.name(), "state transition");
                let _ = self.sup_prod.push_state(at_ns, from.name(), to.name());
                obs.step(&format!("state {from} → {to}"));
            }
            Command::Preshot(results) => obs.preshot(&results),
            Command::RecordDaq {
                zeros,
                results,
                window_ns,
            } => {
                if let Err(e) = self.record_daq(zeros, &results, window_ns) {
                    self.failed.push(e.to_string());
                }
            }
            Command::RecordCollected { sets, zeros } => self.record_collected(sets, &zeros),
        }
    }

    /// Steps the supervisor until its sequence ends.
    fn sequence(&mut self, obs: &mut dyn Observer) -> SeqEnd {
        loop {
            self.pump(obs);
            if let Some(end) = self.sup.end() {
                return end.clone();
            }
            self.pause_until_wake();
        }
    }

    /// Steps the supervisor for `d_ns` (the post-shot recording).
    fn run_for(&mut self, d_ns: u64, obs: &mut dyn Observer) {
        let until = self.now_ns() + d_ns;
        loop {
            self.pump(obs);
            if self.now_ns() >= until {
                return;
            }
            self.pause_until_wake();
        }
    }

    /// Waits for the supervisor's next wake-up: at most 2 ms, at least
    /// 0.1 ms (time must pass on the co-simulation's clock).
    fn pause_until_wake(&mut self) {
        let now = self.now_ns();
        let wake = self.sup.wake_ns().unwrap_or(now + 2 * MS);
        let d = wake.saturating_sub(now).clamp(100_000, 2 * MS);
        self.pause(Duration::from_nanos(d));
    }

    /// Opens the DAQ groups with each channel's zero offset in its
    /// metadata, writes the pre-shot window's metadata, and has the receive
    /// engine zero and record the DAQ sets from now on.
    fn record_daq(
        &mut self,
        zeros: Vec<f64>,
        results: &[ChannelZero],
        (win_start, win_end): (u64, u64),
    ) -> Result<()> {
        let map = &self.plan.channels;
        let mut groups = Vec::with_capacity(map.daq.len());
        if let Some(rec) = self.rec.as_mut() {
            for (node, d) in map.daq.iter().enumerate() {
                let chans = node_channels(map, node);
                if chans.is_empty() {
                    groups.push(None);
                    continue;
                }
                let signals: Vec<Signal> = chans
                    .iter()
                    .map(|i| {
                        let c = &map.channels[*i].config;
                        crate::setup::with_sensor(
                            daq_signal(c, zeros[*i], &d.name),
                            &self.plan.req.rig,
                            &c.name,
                        )
                    })
                    .collect();
                groups.push(Some(rec.add_group(
                    SignalKind::Measured,
                    &d.name,
                    &signals,
                )?));
            }
            #[derive(Serialize)]
            struct PreshotMeta<'a> {
                window_start_s: f64,
                window_end_s: f64,
                rule: &'static str,
                channels: &'a [ChannelZero],
            }
            rec.add_metadata_from(
                shot::META_PRESHOT,
                &PreshotMeta {
                    window_start_s: (win_start as f64 - self.t0_ns as f64) * 1e-9,
                    window_end_s: (win_end as f64 - self.t0_ns as f64) * 1e-9,
                    rule: "offset ≤ 5 % of full scale, noise ≤ 0.5 % of full scale RMS, no sample at the range, not constant",
                    channels: results,
                },
            )?;
        }
        let _ = self.rx_cmd.send(RxCommand::SetZeros(zeros));
        let _ = self.rx_cmd.send(RxCommand::RecordDaq(groups.clone()));
        self.daq_groups = groups;
        Ok(())
    }

    /// Writes the sets collected before the DAQ groups recorded, zeroed.
    fn record_collected(&mut self, sets: Vec<DaqSet>, zeros: &[f64]) {
        let map = &self.plan.channels;
        for (node, t, values) in sets {
            let Some(Some(g)) = self.daq_groups.get(node) else {
                continue;
            };
            let row: Vec<f64> = node_channels(map, node)
                .iter()
                .map(|ch| values[map.channels[*ch].input] - zeros[*ch])
                .collect();
            let _ = self.plan_prod.push_row(*g, t, &row);
        }
    }
}

impl Drop for Shot<'_> {
    fn drop(&mut self) {
        // Engines still running (an error path, whose error is what the
        // caller reports) are stopped; after `finish` this finds them
        // stopped already.
        let _ = self.engines.stop();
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
