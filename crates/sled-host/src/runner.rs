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

/// How a shot is run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Where the record goes (`logs/` by default in the binary).
    pub out_dir: PathBuf,
    /// Skip the operator's confirmation.
    pub yes: bool,
    /// From the record's creation to t = 0, s.
    pub countdown_s: f64,
    /// What the control thread asks the OS for.
    pub rt: RtRequest,
    /// The record's id (default `<test id>-<UTC time>`).
    pub record_id: Option<String>,
    /// The bus to use instead of the rig file's interface.
    pub bus: Option<String>,
    /// How long to wait for every node, s.
    pub connect_timeout_s: f64,
    /// DAQ settling before the pre-shot window, and the window, s.
    pub preshot_settle_s: f64,
    pub preshot_window_s: f64,
    /// Recording after the shot has ended, s.
    pub post_shot_s: f64,
    /// Set by Ctrl-C or `abort` on stdin: abort now.
    pub abort_flag: Arc<AtomicBool>,
    /// Send `HOST_Reset(ClearFaults)` to a sled with latched faults.
    pub reset_faults: bool,
    /// Software identity for the record (`sledctl 0.1.0 (abc123)`).
    pub software: String,
    /// Consecutive control-loop overruns that abort a shot.
    pub overrun_abort_streak: u32,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            out_dir: PathBuf::from("logs"),
            yes: false,
            countdown_s: 3.0,
            rt: RtRequest::default(),
            record_id: None,
            bus: None,
            connect_timeout_s: 5.0,
            preshot_settle_s: 0.1,
            preshot_window_s: 0.3,
            post_shot_s: 0.3,
            abort_flag: Arc::new(AtomicBool::new(false)),
            reset_faults: false,
            software: format!("sled-host {}", env!("CARGO_PKG_VERSION")),
            overrun_abort_streak: 5,
        }
    }
}

/// A live status line's values.
#[derive(Debug, Clone)]
pub struct LiveStatus {
    pub state: HostState,
    /// s since fire (negative: countdown).
    pub t_s: f64,
    pub velocity_mps: f64,
    pub position_m: f64,
    pub accel_g: f64,
    /// A few peak loads since fire: (channel, value, unit).
    pub peaks: Vec<(String, f64, String)>,
    pub overruns: u64,
}

/// What the runner tells the terminal. Every method has a default that
/// does nothing, so tests and scripts implement only what they show.
pub trait Observer {
    /// The plan, before anything touches the rig.
    fn plan(&mut self, _plan: &Plan) {}
    /// Ask the operator; `false` cancels the shot. Fails closed: an observer
    /// that does not ask never fires (use `RunOptions::yes` to skip asking).
    fn confirm(&mut self, _plan: &Plan) -> bool {
        false
    }
    /// A step of the sequence began (`connecting`, `uploading the profile`).
    fn step(&mut self, _text: &str) {}
    /// Something the operator should see.
    fn note(&mut self, _level: Level, _text: &str) {}
    /// The pre-shot checks' results.
    fn preshot(&mut self, _results: &[ChannelZero]) {}
    /// 10 times a second while the record is open.
    fn live(&mut self, _s: &LiveStatus) {}
    /// Post-shot work: `total` steps.
    fn post_start(&mut self, _total: u64) {}
    fn post_step(&mut self, _done: u64, _what: &str) {}
    fn post_end(&mut self) {}
}

/// An observer that shows nothing.
#[derive(Debug, Default)]
pub struct Quiet;
impl Observer for Quiet {}

/// How the shot ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "lowercase")]
pub enum Outcome {
    Completed,
    Aborted {
        reason: String,
    },
    /// The operator did not confirm: nothing was touched, no record.
    Declined,
}

/// A channel's peaks: measured, lockstep-simulated, predicted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelPeaks {
    pub channel: String,
    pub unit: String,
    /// The simulator output it is compared with, if any.
    pub sim: Option<String>,
    pub measured: Option<f64>,
    pub measured_time_s: Option<f64>,
    /// In the channel's unit.
    pub lockstep: Option<f64>,
    pub prediction: Option<f64>,
}

/// A design variable's peaks (the simulator's units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimPeaks {
    pub name: String,
    pub unit: String,
    pub lockstep: Option<f64>,
    pub lockstep_time_s: Option<f64>,
    pub prediction: f64,
    pub prediction_time_s: f64,
}

/// What a shot produced.
#[derive(Debug, Clone, Serialize)]
pub struct ShotResult {
    #[serde(flatten)]
    pub outcome: Outcome,
    pub record: Option<PathBuf>,
    /// The confirmation of the sled's safe state after an abort.
    pub safe_confirmation: Option<String>,
    pub peaks: Vec<ChannelPeaks>,
    /// Sled peaks since fire: acceleration (g), velocity (m/s), position (m).
    pub sled_peak_accel_g: Option<f64>,
    pub sled_peak_velocity_mps: Option<f64>,
    pub sled_peak_position_m: Option<f64>,
    /// Every design variable's peaks, lockstep and predicted.
    pub simulated: Vec<SimPeaks>,
    pub acceptance: Option<Verdict>,
    pub realtime: String,
    pub loop_timing: Option<LoopSummary>,
    pub setpoint_latency: Option<LoopSummary>,
    pub allocations_on_control_thread: Option<u64>,
    pub preshot: Vec<ChannelZero>,
    /// Samples missing per stream and channel against the rig's limits (`sledctl.gaps`).
    pub missing_samples: Option<sled_record::shot::GapsMeta>,
    pub warnings: Vec<String>,
    /// The measured sled acceleration, (s from fire, m/s²): for tuning.
    #[serde(skip)]
    pub measured_sled: Vec<(f64, f64)>,
    #[serde(skip)]
    pub command_mps2: Vec<f64>,
}

impl ShotResult {
    fn declined() -> ShotResult {
        ShotResult {
            outcome: Outcome::Declined,
            record: None,
            safe_confirmation: None,
            peaks: Vec::new(),
            sled_peak_accel_g: None,
            sled_peak_velocity_mps: None,
            sled_peak_position_m: None,
            simulated: Vec::new(),
            acceptance: None,
            realtime: String::new(),
            loop_timing: None,
            setpoint_latency: None,
            allocations_on_control_thread: None,
            preshot: Vec::new(),
            missing_samples: None,
            warnings: Vec::new(),
            measured_sled: Vec::new(),
            command_mps2: Vec::new(),
        }
    }

    /// `completed` or `aborted` (or `declined`).
    pub fn outcome_word(&self) -> &'static str {
        match self.outcome {
            Outcome::Completed => "completed",
            Outcome::Aborted { .. } => "aborted",
            Outcome::Declined => "declined",
        }
    }

    pub fn abort_reason(&self) -> Option<&str> {
        match &self.outcome {
            Outcome::Aborted { reason } => Some(reason),
            _ => None,
        }
    }
}

/// A unique record id: `<test>-<UTC yyyymmddThhmmss>` (with `-2`, … if taken).
pub fn record_id(dir: &Path, test_id: &str) -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let days = now / 86_400;
    let secs = now % 86_400;
    let (y, m, d) = civil_from_days(days as i64);
    let base = format!(
        "{test_id}-{y:04}{m:02}{d:02}T{:02}{:02}{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    );
    let taken = |id: &str| {
        dir.join(format!("{id}.mcap")).exists() || dir.join(format!("{id}.mcap.partial")).exists()
    };
    if !taken(&base) {
        return base;
    }
    (2..)
        .map(|n| format!("{base}-{n}"))
        .find(|id| !taken(id))
        .unwrap_or(base)
}

/// Days since 1970-01-01 to (year, month, day) (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

fn bus_topic(iface: &str) -> String {
    let name = sled_can::log_name(iface);
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

/// The channels of DAQ node `node`, in input order (the order of its
/// recorded group's signals).
pub fn node_channels(map: &ChannelMap, node: usize) -> Vec<usize> {
    map.daq
        .get(node)
        .map(|n| n.input_channel.iter().flatten().copied().collect())
        .unwrap_or_default()
}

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
                sim_stop.store(true, Ordering::Release);
                let ctl_report = ctl.take().and_then(|h| h.join().ok());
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

    fn silent_nodes(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.status.is_none() {
            out.push("sled".to_string());
        }
        for (i, b) in self.daq_beats.iter().enumerate() {
            if b.is_none() {
                out.push(self.node_name(i + 1));
            }
        }
        if out.is_empty() {
            out.push("a node (heard once, then silent)".into());
        }
        out
    }

    fn sled_to_idle(&mut self, obs: &mut dyn Observer) -> Result<()> {
        let Some((_, st)) = self.status else {
            return Ok(());
        };
        let latched = crate::msg::SledStatusLite::from_status(&st).faults;
        match st.state {
            SledState::Idle => return Ok(()),
            SledState::Armed | SledState::Firing | SledState::Braking => {
                return Err(HostError::Rig(format!(
                    "the sled is {} already: another host is driving it",
                    st.state
                )));
            }
            SledState::Fault | SledState::Safe if latched != 0 && !self.opts.reset_faults => {
                return Err(HostError::Rig(format!(
                    "the sled has latched faults ({}): check the rig, then run with --reset-faults",
                    sled_fault_text(latched)
                )));
            }
            SledState::Init => {
                obs.step("waiting for the sled to finish starting");
            }
            SledState::Safe | SledState::Fault => {
                obs.step("resetting the sled (Safe after an earlier shot) to Idle");
                self.send(&HostReset {
                    scope: ResetScope::ClearFaults,
                    counter: 1,
                })?;
            }
        }
        let ok = self.wait_for(2_000 * MS, obs, |s| {
            s.status
                .as_ref()
                .is_some_and(|(_, st)| st.state == SledState::Idle)
        });
        if !ok {
            let state = self
                .status
                .as_ref()
                .map_or("unknown".into(), |(_, s)| s.state.to_string());
            return Err(HostError::Rig(format!(
                "the sled did not become Idle (it is {state}; last refusal: {})",
                self.last_reject.map_or("none".into(), |r| r.to_string())
            )));
        }
        Ok(())
    }

    fn upload(&mut self, obs: &mut dyn Observer) -> Result<()> {
        let up = &self.plan.upload;
        let crc = up.crc();
        obs.step(&format!(
            "uploading the profile: {} samples in {} segments, CRC {crc:08x}",
            self.plan.command_mps2.len(),
            up.segments().len()
        ));
        let begin: HostProfileBegin = up.begin();
        let segments = up.segments().to_vec();
        for attempt in 0..3 {
            self.profile_status = None;
            self.send(&begin)?;
            let mut next = 0usize;
            while next < segments.len() {
                self.send(&segments[next])?;
                next += 1;
                // At most one segment per millisecond (docs/protocol.md).
                self.pause(Duration::from_millis(1));
                self.pump(obs);
                if let Some(ps) = self.profile_status
                    && ps.status == ProfileState::SequenceError
                {
                    next = usize::from(ps.next_segment).min(segments.len());
                    self.profile_status = None;
                }
            }
            let ok = self.wait_for(1_500 * MS, obs, |s| {
                s.profile_status.is_some_and(|p| {
                    matches!(
                        p.status,
                        ProfileState::Complete
                            | ProfileState::CrcMismatch
                            | ProfileState::TooLong
                            | ProfileState::Timeout
                            | ProfileState::Busy
                    )
                })
            });
            match self.profile_status {
                Some(p) if ok && p.status == ProfileState::Complete && p.profile_crc == crc => {
                    let text = format!("profile uploaded and confirmed: CRC {crc:08x}");
                    self.event(Level::Info, &text, obs);
                    return Ok(());
                }
                Some(p) => {
                    let text = format!(
                        "profile upload attempt {}: the sled reports {} (CRC {:08x}, expected {crc:08x})",
                        attempt + 1,
                        p.status,
                        p.profile_crc
                    );
                    self.event(Level::Warning, &text, obs);
                }
                None => {
                    let text = format!(
                        "profile upload attempt {}: no status from the sled",
                        attempt + 1
                    );
                    self.event(Level::Warning, &text, obs);
                }
            }
        }
        Err(HostError::Rig(
            "the profile upload failed three times: the sled does not hold the profile".into(),
        ))
    }

    fn preshot(&mut self, obs: &mut dyn Observer) -> Result<Vec<ArmBlocker>> {
        let plan = self.plan;
        let map = &plan.channels;
        if map.daq.is_empty() {
            return Ok(Vec::new());
        }
        obs.step("starting the DAQ streams");
        let settle = (self.opts.preshot_settle_s * 1e9) as u64;
        let n_daq = map.daq.len();
        // The request is repeated, every 100 ms, to each node not yet
        // streaming: a request frame lost on the bus (CAN has no delivery
        // guarantee to one receiver) would otherwise block the arm.
        let until = self.now_ns() + settle.max(500 * MS);
        loop {
            let idle: Vec<NodeTarget> = map
                .daq
                .iter()
                .enumerate()
                .filter(|(i, _)| {
                    self.daq_beats[*i].is_none_or(|(_, b)| b.state != DaqState::Streaming)
                })
                .map(|(_, d)| d.kind.target())
                .collect();
            if idle.is_empty() || self.now_ns() >= until {
                break;
            }
            for target in idle {
                self.send(&HostStateRequest {
                    target,
                    request: StateRequestKind::Stream,
                })?;
            }
            let next = (self.now_ns() + 100 * MS).min(until);
            self.wait_for(next.saturating_sub(self.now_ns()), obs, |s| {
                s.daq_beats
                    .iter()
                    .all(|b| b.is_some_and(|(_, b)| b.state == DaqState::Streaming))
            });
        }
        self.wait_for(settle, obs, |_| false);
        obs.step(&format!(
            "pre-shot checks: zeroing on a quiet window of {:.0} ms",
            self.opts.preshot_window_s * 1e3
        ));
        self.collected.clear();
        let _ = self.rx_cmd.send(RxCommand::Collect(true));
        let win_start = self.now_ns();
        let window = (self.opts.preshot_window_s * 1e9) as u64;
        self.wait_for(window, obs, |_| false);
        let win_end = self.now_ns();

        // Judge each channel on the sets inside the window.
        let mut windows: Vec<Vec<f64>> = vec![Vec::new(); map.channels.len()];
        for (node, t, values) in &self.collected {
            if *t < win_start || *t > win_end {
                continue;
            }
            for (input, ch) in map.daq[*node].input_channel.iter().enumerate() {
                if let Some(ch) = ch {
                    windows[*ch].push(values[input]);
                }
            }
        }
        let specs: Vec<ChannelSpec> = map
            .channels
            .iter()
            .map(|c| {
                let rate = self.daq_beats[c.node]
                    .map(|(_, b)| f64::from(b.sample_rate_hz))
                    .filter(|r| *r > 0.0)
                    .unwrap_or(map.daq[c.node].config_rate_hz);
                let mut s =
                    ChannelSpec::with_defaults(&c.config.name, &c.config.unit, c.config.full_scale);
                s.min_samples = ((rate * self.opts.preshot_window_s * 0.5) as usize).max(10);
                s
            })
            .collect();
        let (results, blockers) =
            preshot::check_all(specs.iter().zip(windows.iter().map(|w| w.as_slice())));
        obs.preshot(&results);
        let zeros: Vec<f64> = results
            .iter()
            .map(|r| if r.failure.is_none() { r.offset } else { 0.0 })
            .collect();

        // The DAQ groups, with each channel's zero offset in its metadata.
        let mut groups = Vec::with_capacity(n_daq);
        if let Some(rec) = self.rec.as_mut() {
            for (node, d) in map.daq.iter().enumerate() {
                let chans = node_channels(map, node);
                if chans.is_empty() {
                    groups.push(None);
                    continue;
                }
                let signals: Vec<Signal> = chans
                    .iter()
                    .map(|i| daq_signal(&map.channels[*i].config, zeros[*i], &d.name))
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
                    channels: &results,
                },
            )?;
        }
        let _ = self.rx_cmd.send(RxCommand::SetZeros(zeros.clone()));
        let _ = self.rx_cmd.send(RxCommand::RecordDaq(groups.clone()));
        self.wait_for(500 * MS, obs, |s| s.daq_recording);
        // Every set collected so far goes into the record, zeroed.
        let collected = std::mem::take(&mut self.collected);
        for (node, t, values) in collected {
            let Some(Some(g)) = groups.get(node) else {
                continue;
            };
            let row: Vec<f64> = node_channels(map, node)
                .iter()
                .map(|ch| {
                    let input = map.channels[*ch].input;
                    values[input] - zeros[*ch]
                })
                .collect();
            let _ = self.plan_prod.push_row(*g, t, &row);
        }
        for r in &results {
            if let Some(f) = &r.failure {
                let text = format!("pre-shot check failed on {}: {f}", r.channel);
                self.event(Level::Error, &text, obs);
            }
        }
        self.preshot = results;
        Ok(blockers)
    }

    /// Judges the control timer on the ticks it has run so far (connect,
    /// upload and the pre-shot window): a blocker on a real interface, a
    /// warning on the virtual bus. The figures go to the record either way.
    fn timer_check(&mut self, obs: &mut dyn Observer) -> Option<ArmBlocker> {
        if self.virtual_time() {
            let text = "control timer: not judged (the shot runs in virtual time on the co-simulation, where every tick is on time)";
            self.event(Level::Info, text, obs);
            return None;
        }
        let live = &self.live;
        let sample = timer_check::TimerSample {
            ticks: live.ticks.load(Ordering::Relaxed),
            late_ticks: live.late_ticks.load(Ordering::Relaxed),
            max_lateness_ns: live.max_lateness_ns.load(Ordering::Relaxed),
        };
        let control = &self.plan.req.rig.control;
        let tolerance = timer_check::Tolerance {
            late_tick_s: control.late_tick_s,
            max_late_fraction: control.max_late_fraction,
        };
        let iface = self
            .opts
            .bus
            .as_deref()
            .unwrap_or(&self.plan.req.rig.can.interface);
        let enforce = !sled_can::is_virtual(iface);
        match timer_check::judge(&sample, &tolerance, enforce) {
            timer_check::Verdict::Ok(text) => {
                self.event(Level::Info, &text, obs);
                None
            }
            timer_check::Verdict::Warn(text) => {
                self.event(Level::Warning, &text, obs);
                None
            }
            timer_check::Verdict::Refuse(why) => Some(ArmBlocker::TimerUnreliable { why }),
        }
    }

    fn arm_blockers(&self) -> Vec<ArmBlocker> {
        let mut b = Vec::new();
        if self.machine.state().kind() != StateKind::Idle {
            b.push(ArmBlocker::NodeUnhealthy {
                node: "rig".into(),
                why: format!("the host is {}, not Idle", self.machine.state().kind()),
            });
        }
        match &self.status {
            None => b.push(ArmBlocker::NodeUnhealthy {
                node: "sled".into(),
                why: "no status received".into(),
            }),
            Some((_, st)) => {
                let open = [
                    ("estop", st.ilk_estop),
                    ("door", st.ilk_door),
                    ("hydraulic", st.ilk_hydraulic),
                    ("brake", st.ilk_brake),
                    ("home", st.ilk_home),
                    ("track clear", st.ilk_track_clear),
                ];
                for (name, closed) in open {
                    if !closed {
                        b.push(ArmBlocker::InterlockOpen {
                            interlock: name.into(),
                        });
                    }
                }
                if st.state != SledState::Idle {
                    b.push(ArmBlocker::SledNotReady {
                        why: format!("it is {}, not Idle", st.state),
                    });
                }
                let faults = crate::msg::SledStatusLite::from_status(st).faults;
                if faults != 0 {
                    b.push(ArmBlocker::SledNotReady {
                        why: format!("latched faults: {}", sled_fault_text(faults)),
                    });
                }
                if !st.profile_loaded {
                    b.push(ArmBlocker::SledNotReady {
                        why: "it holds no complete profile".into(),
                    });
                }
            }
        }
        if self.profile_status.is_none_or(|p| {
            p.status != ProfileState::Complete || p.profile_crc != self.plan.upload.crc()
        }) {
            b.push(ArmBlocker::SledNotReady {
                why: format!(
                    "its profile is not the planned one (CRC {:08x})",
                    self.plan.upload.crc()
                ),
            });
        }
        for (i, d) in self.plan.channels.daq.iter().enumerate() {
            match self.daq_beats[i] {
                None => b.push(ArmBlocker::NodeUnhealthy {
                    node: d.name.clone(),
                    why: "no heartbeat".into(),
                }),
                Some((_, beat)) => {
                    if beat.state != DaqState::Streaming {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!("it is {}, not streaming", beat.state),
                        });
                    }
                    if beat.faults != 0 {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!("faults: {}", daq_fault_text(beat.faults)),
                        });
                    }
                    let rate = f64::from(beat.sample_rate_hz);
                    if (rate - d.config_rate_hz).abs() > 0.005 * d.config_rate_hz {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!(
                                "it samples at {rate} Hz, the rig file says {} Hz",
                                d.config_rate_hz
                            ),
                        });
                    }
                    if usize::from(beat.inputs) < d.kind.inputs() {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!(
                                "it reports {} inputs, the database's {} has {}",
                                beat.inputs,
                                d.kind.dbc_name(),
                                d.kind.inputs()
                            ),
                        });
                    }
                }
            }
        }
        b
    }

    /// Stops the threads, does the post-shot work and closes the record.
    fn finish(mut self, end: SeqEnd, obs: &mut dyn Observer) -> Result<ShotResult> {
        // Record a little more (the sled at rest), then stop the streams.
        let post = (self.opts.post_shot_s * 1e9) as u64;
        self.wait_for(post, obs, |_| false);
        for d in &self.plan.channels.daq {
            let _ = self.send(&HostStateRequest {
                target: d.kind.target(),
                request: StateRequestKind::Idle,
            });
        }
        self.pump(obs);
        obs.post_start(5);
        obs.post_step(0, "stopping the threads");
        let (ctl_report, rx_sum, sim_sum) = self.engines.stop(&self.live, &self.rx_cmd);

        let (outcome, safe_confirmation) = match (&end, self.machine.state()) {
            (_, State::Aborted {
                reason, confirmation, ..
            }) => (
                Outcome::Aborted {
                    reason: reason.to_string(),
                },
                Some(match confirmation {
                    SafeConfirmation::Confirmed => "the sled confirmed Safe".to_string(),
                    SafeConfirmation::Unconfirmed => "NO confirmation from the sled, even after its watchdog time: check the rig by hand before touching it".to_string(),
                    _ => "the sled's confirmation was still pending".to_string(),
                }),
            ),
            (SeqEnd::Stopped(why), _) => (Outcome::Aborted { reason: why.clone() }, None),
            (SeqEnd::Final, State::Safe) => (Outcome::Completed, None),
            (SeqEnd::Final, s) => (
                Outcome::Aborted {
                    reason: format!("the shot ended in state {}", s.kind()),
                },
                None,
            ),
        };

        obs.post_step(1, "judging the measured pulse");
        let fired = self.fired_at.is_some();
        let gaps = crate::gaps::gaps_meta(
            &self.plan.channels,
            &rx_sum.gaps,
            &self.plan.req.rig.acceptance,
        );
        let mut acceptance = if fired {
            match acceptance::judge(
                &self.plan.acceptance,
                &rx_sum.sled_accel,
                self.plan.period_ns as f64 * 1e-9,
            ) {
                Ok(v) => Some(v),
                Err(e) => {
                    self.notes
                        .push(format!("the pulse could not be judged: {e}"));
                    None
                }
            }
        } else {
            None
        };

        if let (Some(v), Some(why)) = (acceptance.as_mut(), gaps.invalid()) {
            v.mark_invalid(why);
        }
        obs.post_step(2, "peaks: measured, lockstep, predicted");
        let peaks = channel_peaks(self.plan, &rx_sum, &sim_sum, fired);
        let simulated: Vec<SimPeaks> = self
            .plan
            .prediction
            .peaks
            .iter()
            .map(|p| {
                let lock = sim_sum
                    .peaks
                    .iter()
                    .find(|(n, ..)| *n == p.name)
                    .map(|(_, _, v, t)| (*v, *t))
                    .filter(|_| fired);
                SimPeaks {
                    name: p.name.clone(),
                    unit: p.unit.clone(),
                    lockstep: lock.map(|l| l.0),
                    lockstep_time_s: lock.map(|l| l.1),
                    prediction: p.value,
                    prediction_time_s: p.time_s,
                }
            })
            .collect();
        if let Some(e) = &sim_sum.error {
            self.notes.push(e.clone());
        }

        obs.post_step(3, "writing the summary and metadata");
        let grant_text = ctl_report
            .as_ref()
            .map_or_else(String::new, |r| r.grant.to_string());
        let mut result = ShotResult {
            outcome,
            record: None,
            safe_confirmation,
            peaks,
            sled_peak_accel_g: rx_sum
                .sled_accel_peak
                .seen
                .then_some(rx_sum.sled_accel_peak.value),
            sled_peak_velocity_mps: rx_sum
                .sled_velocity_peak
                .seen
                .then_some(rx_sum.sled_velocity_peak.value),
            sled_peak_position_m: rx_sum
                .sled_position_peak
                .seen
                .then_some(rx_sum.sled_position_peak.value),
            simulated,
            acceptance,
            realtime: grant_text,
            loop_timing: ctl_report.as_ref().map(|r| r.timing),
            setpoint_latency: ctl_report.as_ref().map(|r| r.latency),
            allocations_on_control_thread: ctl_report
                .as_ref()
                .and_then(|r| r.allocations_after_start),
            preshot: std::mem::take(&mut self.preshot),
            missing_samples: Some(gaps),
            warnings: self
                .plan
                .warnings
                .iter()
                .cloned()
                .chain(self.notes.iter().cloned())
                .collect(),
            measured_sled: rx_sum.sled_accel.clone(),
            command_mps2: self.plan.command_mps2.clone(),
        };
        if let Some(rec) = self.rec.take() {
            write_end_metadata(&rec, &result, ctl_report.as_ref(), &rx_sum, &sim_sum)?;
            if let Some(g) = &result.missing_samples {
                rec.add_metadata_from(shot::META_GAPS, g)?;
            }
            rec.set_summary(&summary(&result, rx_sum.sled_accel_peak))?;
            obs.post_step(4, "closing the record");
            let outcome = match &result.outcome {
                Outcome::Completed => RecordOutcome::Completed,
                Outcome::Aborted { reason } => RecordOutcome::aborted(reason.clone()),
                Outcome::Declined => RecordOutcome::aborted("declined"),
            };
            let finished = rec.finish(outcome)?;
            if let Some(why) = &finished.fallback {
                result.warnings.push(format!(
                    "writing the record to its directory failed ({why}); the whole record was written to {} instead",
                    finished.path.display()
                ));
            }
            result.record = Some(finished.path);
        }
        obs.post_step(5, "done");
        obs.post_end();
        Ok(result)
    }
}

impl Drop for Shot<'_> {
    fn drop(&mut self) {
        // Engines still running (an error path) are stopped; after
        // `finish` this finds them stopped already.
        let _ = self.engines.stop(&self.live, &self.rx_cmd);
    }
}

fn limiter_text(plan: &Plan) -> String {
    match plan.req.test.load_limiter {
        sled_config::LoadLimiter::Force { newtons } => {
            format!("{:.0} lbf", newtons / 4.448_221_615_260_5)
        }
        sled_config::LoadLimiter::Gs(g) => format!("{g} g"),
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

pub fn sled_signals(map: &ChannelMap) -> Vec<Signal> {
    let with = |s: Signal, c: &Option<sled_config::ChannelConfig>| match c {
        Some(c) => {
            let mut s = s
                .with(shot::SIGNAL_META_CFC, c.cfc.class().to_string())
                .with(shot::SIGNAL_META_NODE, c.node.clone())
                .with("rig_channel", c.name.clone());
            // Full scale in the recorded unit.
            let fs =
                sled_units::convert_value(c.full_scale, &c.unit, &s.unit).unwrap_or(c.full_scale);
            s = s.with(shot::SIGNAL_META_FULL_SCALE, format!("{fs}"));
            if let Some(code) = &c.iso_mme {
                s = s.with(shot::SIGNAL_META_ISO_MME, code.clone());
            }
            s
        }
        None => s.with(shot::SIGNAL_META_NODE, "sled"),
    };
    vec![
        with(Signal::new(shot::SLED_ACCEL, "g"), &map.sled_accel),
        with(Signal::new(shot::SLED_VELOCITY, "m/s"), &map.sled_velocity),
        with(Signal::new(shot::SLED_POSITION, "m"), &map.sled_position),
    ]
}

fn daq_signal(c: &sled_config::ChannelConfig, zero: f64, node: &str) -> Signal {
    let mut s = Signal::new(c.name.clone(), c.unit.clone())
        .with(shot::SIGNAL_META_CFC, c.cfc.class().to_string())
        .with(shot::SIGNAL_META_FULL_SCALE, format!("{}", c.full_scale))
        .with(shot::SIGNAL_META_ZERO_OFFSET, format!("{zero}"))
        .with(shot::SIGNAL_META_NODE, node);
    if let Some(sim) = c.sim {
        s = s.with(shot::SIGNAL_META_SIM, sim.name());
    }
    if let Some(code) = &c.iso_mme {
        s = s.with(shot::SIGNAL_META_ISO_MME, code.clone());
    }
    s
}

fn write_metadata(
    rec: &Recorder,
    plan: &Plan,
    opts: &RunOptions,
    iface: &str,
    virtual_time: bool,
    t0_ns: u64,
) -> Result<()> {
    let r = &plan.req;
    let test = &r.test;
    let mut t = BTreeMap::new();
    t.insert("id".to_string(), test.id.clone());
    t.insert("description".into(), test.description.clone());
    t.insert("pulse".into(), test.pulse.as_str().to_string());
    t.insert("seat".into(), r.seat.name.clone());
    t.insert("load_limiter".into(), limiter_text(plan));
    t.insert("quo".into(), format!("{}", test.quo));
    t.insert("belt_slack".into(), format!("{} in", test.belt_slack_in()));
    t.insert("harness".into(), test.harness.to_string());
    t.insert(
        "harness_slack".into(),
        format!("{} in", test.harness_slack_in()),
    );
    t.insert("acceptance".into(), plan.acceptance.name());
    for (code, v) in &test.seat_overrides {
        t.insert(format!("seat_overrides.{code}"), format!("{v}"));
    }
    for (out, v) in &test.limits {
        t.insert(format!("limits.{}", out.name()), format!("{v} (SI)"));
    }
    t.insert("token".into(), format!("{:08x}", plan.token));
    t.insert("file".into(), r.test_source.name.clone());
    rec.add_metadata(sled_record::names::META_TEST, t)?;

    let rig = &r.rig;
    #[derive(Serialize)]
    struct RigMeta<'a> {
        name: &'a str,
        description: &'a str,
        file: &'a str,
        interface: String,
        control_rate_hz: f64,
        arm_window_s: u8,
        limits: sled_pulse::RigLimits,
        channels: Vec<String>,
    }
    rec.add_metadata_from(
        sled_record::names::META_RIG,
        &RigMeta {
            name: &rig.name,
            description: &rig.description,
            file: &r.rig_source.name,
            interface: iface.to_string(),
            control_rate_hz: rig.control.rate_hz,
            arm_window_s: plan.arm_window_s,
            limits: rig.rig_limits(),
            channels: rig
                .channels
                .iter()
                .map(|c| format!("{} ({}, {})", c.name, c.node, c.unit))
                .collect(),
        },
    )?;
    let mut seat = BTreeMap::new();
    seat.insert("name".to_string(), r.seat.name.clone());
    seat.insert("description".into(), r.seat.description.clone());
    seat.insert("source".into(), r.seat.source.clone());
    for (code, v) in &test.seat_with_overrides(&r.seat).values {
        seat.insert(format!("codes.{code}"), format!("{v}"));
    }
    rec.add_metadata(sled_record::names::META_SEAT, seat)?;
    rec.add_metadata_from(sled_record::names::META_PULSE, &r.pulse.summary())?;
    let mut sw = BTreeMap::new();
    sw.insert("software".to_string(), opts.software.clone());
    sw.insert("sled-host".into(), env!("CARGO_PKG_VERSION").into());
    sw.insert(
        "protocol_version".into(),
        sled_protocol::msg::PROTOCOL_VERSION.to_string(),
    );
    rec.add_metadata(sled_record::names::META_SOFTWARE, sw)?;
    let mut host = BTreeMap::new();
    host.insert(
        "hostname".to_string(),
        std::fs::read_to_string("/proc/sys/kernel/hostname")
            .unwrap_or_default()
            .trim()
            .to_string(),
    );
    host.insert(
        "kernel".into(),
        std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .unwrap_or_default()
            .trim()
            .to_string(),
    );
    host.insert(
        "cpus".into(),
        std::thread::available_parallelism()
            .map_or(0, |n| n.get())
            .to_string(),
    );
    host.insert("pid".into(), std::process::id().to_string());
    rec.add_metadata(sled_record::names::META_HOST, host)?;
    let mut clock = BTreeMap::new();
    clock.insert(
        "clock".to_string(),
        if virtual_time {
            "the simulated clock of a deterministic co-simulation (ns, virtual time); log times of every topic"
        } else {
            "CLOCK_MONOTONIC (ns); log times of every topic"
        }
        .to_string(),
    );
    clock.insert(
        "pacing".into(),
        if virtual_time {
            "virtual time (co-simulation)"
        } else {
            "real time"
        }
        .into(),
    );
    clock.insert("time_origin_ns".into(), t0_ns.to_string());
    clock.insert(
        "time_origin".into(),
        "the HOST_Fire tick of the control loop (planned one countdown after the record opened)"
            .into(),
    );
    clock.insert("countdown_s".into(), format!("{}", opts.countdown_s));
    clock.insert("control_period_ns".into(), plan.period_ns.to_string());
    rec.add_metadata(sled_record::names::META_CLOCK, clock)?;
    #[derive(Serialize)]
    struct ProfileMeta<'a> {
        #[serde(flatten)]
        profile: &'a sled_pulse::Profile,
        upload_crc: String,
        base_profile_crc: String,
        sample_period_us: u16,
        learned: &'a Option<crate::plan::LearnedUse>,
        warnings: &'a [String],
    }
    rec.add_metadata_from(
        shot::META_PROFILE,
        &ProfileMeta {
            profile: &plan.profile,
            upload_crc: format!("{:08x}", plan.upload.crc()),
            base_profile_crc: format!("{:08x}", plan.base_crc),
            sample_period_us: plan.sample_period_us,
            learned: &plan.learned,
            warnings: &plan.warnings,
        },
    )?;
    let (params, scenario) = crate::scenario::model_inputs(test, &r.seat)?;
    let mut sc = BTreeMap::new();
    sc.insert("scenario".to_string(), format!("{scenario:?}"));
    for (code, v) in params.to_codes() {
        sc.insert(format!("params.{code}"), format!("{v}"));
    }
    sc.insert(
        "prediction_window".into(),
        format!(
            "{:.3} s to {:.3} s after fire (the pulse and coast of the command)",
            plan.hold_end as f64 * plan.period_ns as f64 * 1e-9,
            plan.sim_end_s()
        ),
    );
    rec.add_metadata(shot::META_SCENARIO, sc)?;

    rec.attach(
        shot::ATTACH_RIG,
        "application/toml",
        r.rig_source.text.clone().into_bytes(),
    )?;
    rec.attach(
        shot::ATTACH_TEST,
        "application/toml",
        r.test_source.text.clone().into_bytes(),
    )?;
    let seat_text = match &r.seat_source {
        Some(s) => Some(s.text.clone()),
        None => sled_config::builtin::file(&format!("rig-config/seats/{}.toml", r.seat.name))
            .map(str::to_string),
    };
    if let Some(text) = seat_text {
        rec.attach(shot::ATTACH_SEAT, "application/toml", text.into_bytes())?;
    }
    rec.attach(
        shot::ATTACH_DBC,
        "text/plain",
        sled_protocol::DBC_TEXT.as_bytes().to_vec(),
    )?;
    Ok(())
}

fn write_end_metadata(
    rec: &Recorder,
    result: &ShotResult,
    ctl: Option<&CtlReport>,
    rx: &RxSummary,
    sim: &LockstepSummary,
) -> Result<()> {
    #[derive(Serialize)]
    struct Realtime<'a> {
        granted: &'a str,
        fifo: String,
        mlock: String,
        affinity: String,
        loop_timing: Option<LoopSummary>,
        setpoint_latency_from_sled_frame: Option<LoopSummary>,
        send_failures: Option<u64>,
        allocations_on_control_thread_after_start: Option<u64>,
        receive_thread: Option<String>,
    }
    let g = |x: &Option<std::result::Result<String, String>>| match x {
        None => "not requested".to_string(),
        Some(Ok(w)) => format!("granted: {w}"),
        Some(Err(w)) => format!("refused: {w}"),
    };
    rec.add_metadata_from(
        shot::META_REALTIME,
        &Realtime {
            granted: &result.realtime,
            fifo: ctl.map_or_else(String::new, |c| g(&c.grant.fifo)),
            mlock: ctl.map_or_else(String::new, |c| g(&c.grant.mlock)),
            affinity: ctl.map_or_else(String::new, |c| g(&c.grant.affinity)),
            loop_timing: ctl.map(|c| c.timing),
            setpoint_latency_from_sled_frame: ctl.map(|c| c.latency),
            send_failures: ctl.map(|c| c.send_failures),
            allocations_on_control_thread_after_start: ctl.and_then(|c| c.allocations_after_start),
            receive_thread: rx.realtime.clone(),
        },
    )?;
    #[derive(Serialize)]
    struct TimeSync<'a> {
        method: &'static str,
        clocks: &'a [rx::ClockSummary],
        stamps_mapped_by_receive_time: u64,
        frames: u64,
        decoded: u64,
        refused: u64,
        decode: &'a str,
        frames_lost_by_sequence: &'a [(String, u64)],
        record_drops: u64,
        bus_errors: u64,
        lockstep: &'a LockstepSummary,
    }
    rec.add_metadata_from(
        shot::META_TIMESYNC,
        &TimeSync {
            method: "reference broadcast: HOST_TimeSync every 100 ms, each node's (SyncSeq, SyncRxTime_us) paired with the host's receive stamp of the same frame; per-node least-squares offset and drift (sled_protocol::timesync)",
            clocks: &rx.clocks,
            stamps_mapped_by_receive_time: rx.time_fallbacks,
            frames: rx.frames,
            decoded: rx.decoded,
            refused: rx.refused,
            decode: &rx.decode_detail,
            frames_lost_by_sequence: &rx.seq_lost,
            record_drops: rx.record_drops,
            bus_errors: rx.bus_errors,
            lockstep: sim,
        },
    )?;
    Ok(())
}

fn channel_peaks(
    plan: &Plan,
    rx: &RxSummary,
    sim: &LockstepSummary,
    fired: bool,
) -> Vec<ChannelPeaks> {
    let design_unit = |name: &str| {
        design_signals()
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(_, u)| u)
    };
    plan.channels
        .channels
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let sim_name = c.config.sim.map(|s| s.name().to_string());
            let conv = |v: f64, name: &str| {
                design_unit(name)
                    .and_then(|u| sled_units::convert_value(v, &u, &c.config.unit).ok())
                    .unwrap_or(v)
            };
            let lock = sim_name.as_ref().and_then(|n| {
                sim.peaks
                    .iter()
                    .find(|(m, ..)| m == n)
                    .map(|(_, _, v, _)| conv(*v, n))
            });
            let pred = sim_name.as_ref().and_then(|n| {
                plan.prediction
                    .peaks
                    .iter()
                    .find(|p| &p.name == n)
                    .map(|p| conv(p.value, n))
            });
            let m = rx.channel_peaks.get(i).copied().filter(|p| p.seen && fired);
            ChannelPeaks {
                channel: c.config.name.clone(),
                unit: c.config.unit.clone(),
                sim: sim_name,
                measured: m.map(|p| p.value),
                measured_time_s: m.map(|p| p.time_s),
                lockstep: lock.filter(|_| fired),
                prediction: pred,
            }
        })
        .collect()
}

fn summary(r: &ShotResult, sled: rx::PeakAt) -> RecordSummary {
    let mut peaks = Vec::new();
    if sled.seen {
        peaks.push(Peak {
            channel: shot::SLED_ACCEL.into(),
            kind: SignalKind::Measured,
            value: sled.value,
            unit: "g".into(),
            time_s: sled.time_s,
        });
    }
    for p in &r.peaks {
        if let (Some(v), Some(t)) = (p.measured, p.measured_time_s) {
            peaks.push(Peak {
                channel: p.channel.clone(),
                kind: SignalKind::Measured,
                value: v,
                unit: p.unit.clone(),
                time_s: t,
            });
        }
    }
    for p in &r.simulated {
        if let (Some(v), Some(t)) = (p.lockstep, p.lockstep_time_s) {
            peaks.push(Peak {
                channel: p.name.clone(),
                kind: SignalKind::SimLockstep,
                value: v,
                unit: p.unit.clone(),
                time_s: t,
            });
        }
        peaks.push(Peak {
            channel: p.name.clone(),
            kind: SignalKind::SimPrediction,
            value: p.prediction,
            unit: p.unit.clone(),
            time_s: p.prediction_time_s,
        });
    }
    let mut notes = BTreeMap::new();
    notes.insert("outcome".to_string(), r.outcome_word().to_string());
    if let Some(reason) = r.abort_reason() {
        notes.insert("abort_reason".into(), reason.to_string());
    }
    if let Some(v) = &r.acceptance {
        notes.insert(
            "pulse_acceptance".into(),
            format!(
                "{} {}: peak {:.2} g, rise {:.4} s, ΔV {:.3} m/s{}",
                v.word().to_uppercase(),
                v.rule,
                v.peak_g,
                v.rise_time_s,
                v.delta_v_mps,
                v.invalid
                    .as_ref()
                    .map_or_else(String::new, |w| format!(" ({w})"))
            ),
        );
    }
    if let Some(g) = &r.missing_samples {
        notes.insert("missing_samples".into(), g.total_missing().to_string());
    }
    RecordSummary { peaks, notes }
}
