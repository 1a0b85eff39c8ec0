//! The receive thread: every frame on the bus, once.
//!
//! It blocks on its own bus handle, and for each frame:
//! - hands the raw frame to the recorder (`/can/<bus>`, host frames marked
//!   TX — this handle sees the frames the host's other handles send);
//! - decodes it ([`sled_protocol::Decoder`], refusals counted);
//! - keeps one [`NodeClock`] per node, fed by the host's own
//!   `HOST_TimeSync` frames and the nodes' sync replies, and maps every
//!   node stamp (motion, sample sets) onto the host clock; until a node's
//!   clock has a fit, the receive time is used and the fallback counted;
//! - converts DAQ counts into engineering units ([`crate::channels`]),
//!   removes the pre-shot zero offsets, and records decoded channels
//!   (`/measured/sled`, `/measured/<node>`) at the mapped times;
//! - counts the samples missing from each node's stream ([`crate::gaps`]:
//!   sequence counters and node times; duplicated blocks are not recorded
//!   twice), for the record's `sledctl.gaps` and the shot's validity;
//!
//!   Where the report's "sled_accel: 2373 missing samples filled by linear
//!   interpolation" with "lost messages 0" came from (a demo on a loaded
//!   machine): not lost frames, and not a rate mismatch (SLED_Motion is sent
//!   once per mock tick at the 1 kHz the rig file says). The mock rig's loop
//!   skips the deadlines it wakes too late for and steps the physics over
//!   them at once; its sled node sends one frame per tick it runs, with the
//!   next counter value. Every skipped tick is a sample the sled never took:
//!   the counter shows nothing, the node time steps by two or more periods,
//!   and the report's uniform grid (`sled_report::signal::uniform`) finds the
//!   hole. The DAQ nodes sample on every physics step (catch-up included), so
//!   their node times have no holes; their few hundred grid gaps per channel
//!   are from the time base: each set is placed at its block's node stamp
//!   plus k periods, mapped through the node's clock fit (refitted at every
//!   sync, receive times before the first fit), and a mapped time off the
//!   10 kHz grid by more than 5 % of a step sends the whole channel through
//!   linear resampling, where a step over 1.5 periods is left a hole. The
//!   counts here are from node times and counters, so they hold the first
//!   kind and not the second (seen 2026-12-19: a demo whose mock rig ran 4
//!   ticks late had 4 missing by node time, the report's grid 6 on
//!   sled_accel and 0 on the DAQ channels, whose stamps were off the grid).
//! - passes the newest values to the control thread through its bounded
//!   lock-free queue ([`RxToCtl`]) and what the supervisor needs (status,
//!   profile status, heartbeats, pre-shot sample sets) through a channel.
//!
//! It runs at SCHED_FIFO ten below the control thread where the OS grants
//! it (a starved receive thread looks like a silent node to the watchdog),
//! and it never waits on anything but the bus: recorder pushes drop (and
//! count) rather than block.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;

use serde::Serialize;
use sled_can::Transport;
use sled_protocol::msg::{DaqState, SledProfileStatus, SledStatus};
use sled_protocol::seq::SeqTracker;
use sled_protocol::timesync::{NodeClock, SyncLog};
use sled_protocol::{Decoder, Message};
use sled_record::{CanBus, CanFrame, FrameFlags, Producer, SignalGroup};
use sled_worker::{Worker, WorkerError};

use crate::channels::{ChannelMap, DaqKind};
use crate::gaps::{Block, GapCounter};
use crate::msg::{Live, MAX_INPUTS, RxToCtl, SledStatusLite};

use sled_units::STANDARD_GRAVITY_MPS2 as G;
/// Most sample sets a DAQ frame carries (the dummy node's 7).
const MAX_SETS: usize = 7;

/// Commands from the supervisor.
#[derive(Debug)]
pub enum RxCommand {
    /// Send every DAQ sample set to the supervisor (the pre-shot window) or stop.
    Collect(bool),
    /// Zero offsets to remove, per DAQ channel, in the channel's unit.
    SetZeros(Vec<f64>),
    /// Record the DAQ channels from now on, one group per DAQ node (in
    /// channel-map order; `None` for a node without channels). Answered
    /// with [`RxReport::DaqRecording`] after the last collected set.
    RecordDaq(Vec<Option<SignalGroup>>),
    /// Time zero of the shot (peaks are taken from here on).
    SetT0(u64),
}

/// A DAQ heartbeat, as the supervisor sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DaqBeat {
    pub node: usize,
    pub state: DaqState,
    pub faults: u8,
    pub sample_rate_hz: u16,
    pub inputs: u8,
}

/// What the receive thread tells the supervisor.
#[derive(Debug, Clone)]
pub enum RxReport {
    Status {
        rx_ns: u64,
        status: SledStatus,
    },
    Profile {
        rx_ns: u64,
        status: SledProfileStatus,
    },
    DaqBeat {
        rx_ns: u64,
        beat: DaqBeat,
    },
    /// One pre-shot sample set: raw values (before zeroing) per input.
    DaqSet {
        node: usize,
        t_ns: u64,
        values: [f64; MAX_INPUTS],
    },
    /// The DAQ groups are recording; no more `DaqSet`s follow.
    DaqRecording,
    /// A node's clock has enough sync points for a drift estimate.
    ClockLocked {
        node: usize,
    },
}

/// What the receive thread recorded and measured, when it ends.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RxSummary {
    pub frames: u64,
    pub decoded: u64,
    pub refused: u64,
    pub decode_detail: String,
    /// Frames lost by sequence counter, per node (sled motion, then DAQ nodes).
    pub seq_lost: Vec<(String, u64)>,
    /// Samples missing from each node's stream (the sled, then the DAQ nodes).
    pub gaps: Vec<sled_record::shot::StreamGaps>,
    /// Stamps mapped by the receive time because the node's clock had no fit yet.
    pub time_fallbacks: u64,
    pub clocks: Vec<ClockSummary>,
    /// Peaks since time zero of each DAQ channel (after zeroing), by channel index.
    pub channel_peaks: Vec<PeakAt>,
    pub sled_accel_peak: PeakAt,
    pub sled_velocity_peak: PeakAt,
    pub sled_position_peak: PeakAt,
    /// Record pushes that found a full queue.
    pub record_drops: u64,
    /// The measured sled acceleration from 0.5 s before time zero: (s from
    /// time zero, m/s²), for pulse acceptance and learning.
    #[serde(skip)]
    pub sled_accel: Vec<(f64, f64)>,
    pub bus_errors: u64,
    /// What the OS granted the receive thread.
    pub realtime: Option<String>,
}

/// A peak value and when, s from time zero.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PeakAt {
    pub value: f64,
    pub time_s: f64,
    pub seen: bool,
}

impl PeakAt {
    fn update(&mut self, v: f64, t_s: f64) {
        if v.is_finite() && (!self.seen || v.abs() > self.value.abs()) {
            *self = PeakAt {
                value: v,
                time_s: t_s,
                seen: true,
            };
        }
    }
}

/// How one node's clock was mapped.
#[derive(Debug, Clone, Serialize)]
pub struct ClockSummary {
    pub node: String,
    pub method: &'static str,
    pub points: usize,
    pub accepted: u64,
    pub outliers: u64,
    pub restarts: u64,
    pub drift_ppm: Option<f64>,
    pub rms_residual_us: Option<f64>,
    /// Host time minus node time at the end, ms (a readable offset).
    pub offset_ms: Option<f64>,
}

/// The recorder's part of the receive thread.
#[derive(Debug)]
pub struct RxRecord {
    pub producer: Producer,
    pub bus: CanBus,
    pub sled: SignalGroup,
}

/// Everything the receive thread works with.
pub struct RxIo {
    pub transport: Arc<dyn Transport>,
    pub to_ctl: rtrb::Producer<RxToCtl>,
    pub to_sup: mpsc::Sender<RxReport>,
    pub commands: mpsc::Receiver<RxCommand>,
    pub live: Arc<Live>,
    pub record: Option<RxRecord>,
}

impl std::fmt::Debug for RxIo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RxIo").finish_non_exhaustive()
    }
}

/// Starts the receive thread, at SCHED_FIFO `fifo_priority` if given (it
/// feeds the control loop: a starved receive thread looks like a silent
/// node to the watchdog).
pub fn spawn(
    map: ChannelMap,
    io: RxIo,
    fifo_priority: Option<i32>,
) -> Result<Worker<RxSummary>, WorkerError> {
    Worker::spawn("sled-can-rx", move |stop| {
        let grant = crate::rt::apply(&crate::rt::RtRequest {
            fifo_priority,
            lock_memory: false,
            cpu: None,
        });
        let mut rx = Rx::new(map, io);
        while !stop.requested() && rx.poll(Duration::from_millis(2)) {}
        let mut sum = rx.finish();
        sum.realtime = grant.fifo.map(|g| match g {
            Ok(w) => format!("SCHED_FIFO granted ({w})"),
            Err(w) => format!("SCHED_FIFO refused ({w})"),
        });
        sum
    })
}

/// Host-sent identifiers (marked TX in the record).
fn host_sent(id: u32) -> bool {
    matches!(
        id,
        0x010 | 0x020 | 0x021 | 0x022 | 0x023 | 0x030 | 0x040 | 0x050 | 0x060 | 0x1f0
    )
}

/// The receive loop as a step function over explicit state: the thread of
/// [`spawn`] polls it with a timeout; the deterministic co-simulation
/// (`crate::cosim`) drains it after every step of the simulated bus.
pub struct Rx {
    map: ChannelMap,
    io: RxIo,
    decoder: Decoder,
    sync_log: SyncLog,
    /// 0: sled; 1 + i: DAQ node i.
    clocks: Vec<NodeClock>,
    locked: Vec<bool>,
    seq: Vec<SeqTracker>,
    /// Missing samples per stream, indexed like `clocks`.
    gaps: Vec<GapCounter>,
    zeros: Vec<f64>,
    daq_groups: Vec<Option<SignalGroup>>,
    collect: bool,
    t0_ns: Option<u64>,
    rate_hz: Vec<f64>,
    sum: RxSummary,
    row: Vec<f64>,
    /// Host time of the newest frame (the clock summaries are taken there,
    /// not at a clock read, so a co-simulated shot reports the same).
    last_rx_ns: u64,
}

impl std::fmt::Debug for Rx {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Rx").finish_non_exhaustive()
    }
}

impl Rx {
    pub fn new(map: ChannelMap, io: RxIo) -> Self {
        let nodes = 1 + map.daq.len();
        let mut seq = vec![SeqTracker::new(16)];
        seq.extend(map.daq.iter().map(|_| SeqTracker::new(8)));
        let rate_hz = map.daq.iter().map(|d| d.config_rate_hz).collect();
        // SLED_Motion: 16-bit counter, 32-bit µs node time; DAQ blocks: 8-bit
        // counter, 24-bit µs node time of the first set (the DBC's).
        let mut gaps = vec![GapCounter::new("sled", "sled", 16, 32, map.sled_rate_hz)];
        gaps.extend(
            map.daq
                .iter()
                .map(|d| GapCounter::new(&d.name, d.kind.class(), 8, 24, d.config_rate_hz)),
        );
        let n = map.channels.len();
        Rx {
            decoder: Decoder::new(),
            sync_log: SyncLog::default(),
            clocks: vec![NodeClock::default(); nodes],
            locked: vec![false; nodes],
            seq,
            gaps,
            zeros: vec![0.0; n],
            daq_groups: vec![None; map.daq.len()],
            collect: false,
            t0_ns: None,
            rate_hz,
            sum: RxSummary {
                channel_peaks: vec![PeakAt::default(); n],
                sled_accel: Vec::with_capacity(1 << 14),
                ..RxSummary::default()
            },
            row: Vec::with_capacity(MAX_INPUTS),
            last_rx_ns: 0,
            map,
            io,
        }
    }

    fn node_name(&self, i: usize) -> String {
        if i == 0 {
            "sled".into()
        } else {
            self.map
                .daq
                .get(i - 1)
                .map_or_else(|| format!("daq{i}"), |d| d.name.clone())
        }
    }

    /// Counts a receive error and says it (`SLEDCTL_LOG`); the first of
    /// each run at info level, the rest at debug (a bus-off can repeat).
    fn bus_error(&mut self, e: &sled_can::Error) {
        self.sum.bus_errors += 1;
        if self.sum.bus_errors == 1 {
            tracing::info!(error = %e, "CAN receive error");
        } else {
            tracing::debug!(error = %e, count = self.sum.bus_errors, "CAN receive error");
        }
    }

    /// Takes the supervisor's commands; false when it is gone.
    fn commands(&mut self) -> bool {
        loop {
            match self.io.commands.try_recv() {
                Err(mpsc::TryRecvError::Disconnected) => return false,
                Ok(cmd) => self.command(cmd),
                Err(mpsc::TryRecvError::Empty) => return true,
            }
        }
    }

    /// The commands, then at most one frame, waiting up to `timeout` for
    /// it; false when the loop is to end.
    pub fn poll(&mut self, timeout: Duration) -> bool {
        if !self.commands() {
            return false;
        }
        match self.io.transport.recv_timeout(timeout) {
            Ok(Some(r)) => self.frame(&r),
            Ok(None) => {}
            Err(e) => {
                self.bus_error(&e);
                if !e.is_transient() {
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
        }
        true
    }

    /// The commands, then every frame the bus has now, without waiting
    /// (the co-simulation's step); false when the loop is to end.
    pub fn drain_now(&mut self) -> bool {
        if !self.commands() {
            return false;
        }
        loop {
            match self.io.transport.try_recv() {
                Ok(Some(r)) => self.frame(&r),
                Ok(None) => return true,
                Err(e) => {
                    self.bus_error(&e);
                    if !e.is_transient() {
                        return true;
                    }
                }
            }
        }
    }

    fn command(&mut self, cmd: RxCommand) {
        match cmd {
            RxCommand::Collect(on) => self.collect = on,
            RxCommand::SetZeros(z) => {
                if z.len() == self.zeros.len() {
                    self.zeros = z;
                }
            }
            RxCommand::RecordDaq(groups) => {
                // The DAQ streams are counted over what the record holds of them.
                for (i, g) in groups.iter().enumerate() {
                    if let (Some(_), Some(c)) = (g, self.gaps.get_mut(1 + i)) {
                        c.restart_count();
                    }
                }
                self.daq_groups = groups;
                self.collect = false;
                let _ = self.io.to_sup.send(RxReport::DaqRecording);
            }
            RxCommand::SetT0(t) => {
                self.t0_ns = Some(t);
                self.io.live.reset_peaks();
            }
        }
    }

    fn drop_count(&mut self, r: Result<(), sled_record::PushError>) {
        if r == Err(sled_record::PushError::Full) {
            self.sum.record_drops += 1;
            self.io.live.lost_elsewhere.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn t_s(&self, t_ns: u64) -> f64 {
        self.t0_ns
            .map_or(f64::NAN, |t0| (t_ns as f64 - t0 as f64) * 1e-9)
    }

    fn frame(&mut self, r: &sled_can::Received) {
        let rx_ns = r.timestamp.as_nanos();
        let f = &r.frame;
        self.last_rx_ns = self.last_rx_ns.max(rx_ns);
        self.sum.frames += 1;
        if let Some(rec) = self.io.record.as_mut() {
            let id = f.id().raw();
            let mut flags = FrameFlags::empty();
            flags.set(FrameFlags::EXTENDED, f.id().is_extended());
            flags.set(FrameFlags::FD, f.is_fd());
            flags.set(FrameFlags::BRS, f.brs());
            flags.set(FrameFlags::ESI, f.esi());
            flags.set(FrameFlags::RTR, f.is_remote());
            flags.set(FrameFlags::TX, r.own || host_sent(id));
            let cf = CanFrame::new(id, flags, f.data(), rx_ns);
            let res = rec.producer.push_frame(rec.bus, rx_ns, &cf);
            self.drop_count(res);
        }
        let Some(msg) = self.decoder.decode(f) else {
            return;
        };
        match msg {
            Message::HostTimeSync(ts) => {
                self.sync_log.on_own_sync(ts.sync_seq, rx_ns as i64);
                self.io
                    .live
                    .last_sync_us
                    .store(rx_ns / 1000, Ordering::Relaxed);
            }
            Message::SledStatus(s) => {
                self.sync_reply(0, s.sync_seq, s.sync_rx_time_us, rx_ns);
                let _ = self.io.to_ctl.push(RxToCtl::SledStatus {
                    rx_ns,
                    status: SledStatusLite::from_status(&s),
                });
                let _ = self.io.to_sup.send(RxReport::Status { rx_ns, status: s });
            }
            Message::SledProfileStatus(p) => {
                let _ = self.io.to_sup.send(RxReport::Profile { rx_ns, status: p });
            }
            Message::SledMotion(m) => {
                self.seq[0].observe(u64::from(m.seq));
                let block =
                    self.gaps[0].observe(u64::from(m.seq), u64::from(m.node_time_us), 1, rx_ns);
                let meas_ns =
                    match self.clocks[0].host_ns(u64::from(m.node_time_us), 32, rx_ns as i64) {
                        Some(t) if t.is_finite() && t > 0.0 => t as u64,
                        _ => {
                            self.sum.time_fallbacks += 1;
                            rx_ns
                        }
                    };
                let _ = self.io.to_ctl.push(RxToCtl::Motion {
                    meas_ns,
                    rx_ns,
                    accel_mps2: m.accel_mps2,
                    velocity_mps: m.velocity_mps,
                    position_m: m.position_m,
                });
                if let Some(rec) = self.io.record.as_mut()
                    && block != Block::Duplicate
                {
                    let res = rec.producer.push_row(
                        rec.sled,
                        meas_ns,
                        &[m.accel_mps2 / G, m.velocity_mps, m.position_m],
                    );
                    if res == Err(sled_record::PushError::Full) {
                        self.gaps[0].recorder_dropped(1);
                    }
                    self.drop_count(res);
                }
                let t = self.t_s(meas_ns);
                if t.is_finite() {
                    if t >= -0.5 && self.sum.sled_accel.len() < 1 << 20 {
                        self.sum.sled_accel.push((t, m.accel_mps2));
                    }
                    if t >= 0.0 {
                        self.sum.sled_accel_peak.update(m.accel_mps2 / G, t);
                        self.sum.sled_velocity_peak.update(m.velocity_mps, t);
                        self.sum.sled_position_peak.update(m.position_m, t);
                    }
                }
            }
            Message::DaqSeatHeartbeat(h) => daq_heartbeat!(self, DaqKind::Seat, rx_ns, h),
            Message::DaqDummyHeartbeat(h) => daq_heartbeat!(self, DaqKind::Dummy, rx_ns, h),
            Message::DaqSeatSamples(s) => {
                let (sets, n) = sample_sets(&s.sample);
                self.daq_samples(DaqKind::Seat, rx_ns, s.seq, s.node_time_us, &sets[..n]);
            }
            Message::DaqDummySamples(s) => {
                let (sets, n) = sample_sets(&s.sample);
                self.daq_samples(DaqKind::Dummy, rx_ns, s.seq, s.node_time_us, &sets[..n]);
            }
            _ => {}
        }
    }

    fn sync_reply(&mut self, node: usize, seq: u8, rx_time_us: u32, rx_ns: u64) {
        if let Some(c) = self.clocks.get_mut(node) {
            c.on_sync_reply(&self.sync_log, seq, rx_time_us, rx_ns as i64);
            if !self.locked[node] && c.is_locked() {
                self.locked[node] = true;
                let _ = self.io.to_sup.send(RxReport::ClockLocked { node });
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn daq_beat(
        &mut self,
        kind: DaqKind,
        rx_ns: u64,
        state: DaqState,
        faults: u8,
        saturated: u8,
        rate: u16,
        inputs: u8,
        sync_seq: u8,
        sync_rx_us: u32,
    ) {
        let Some(node) = self.map.node_of(kind) else {
            return;
        };
        self.sync_reply(1 + node, sync_seq, sync_rx_us, rx_ns);
        if rate > 0 {
            self.rate_hz[node] = f64::from(rate);
            self.gaps[1 + node].set_rate(f64::from(rate));
        }
        let _ = self.io.to_ctl.push(RxToCtl::DaqHeartbeat {
            rx_ns,
            node: node as u8,
            state,
            faults,
            saturated,
        });
        let _ = self.io.to_sup.send(RxReport::DaqBeat {
            rx_ns,
            beat: DaqBeat {
                node,
                state,
                faults,
                sample_rate_hz: rate,
                inputs,
            },
        });
    }

    fn daq_samples(
        &mut self,
        kind: DaqKind,
        rx_ns: u64,
        seq: u8,
        stamp: u32,
        sets: &[[i16; MAX_INPUTS]],
    ) {
        let Some(node) = self.map.node_of(kind) else {
            return;
        };
        self.seq[1 + node].observe(u64::from(seq));
        let block =
            self.gaps[1 + node].observe(u64::from(seq), u64::from(stamp), sets.len() as u64, rx_ns);
        if block == Block::Duplicate {
            // Its samples are recorded already; twice would be two values at one time.
            return;
        }
        let rate = self.rate_hz[node];
        if rate.is_nan() || rate <= 0.0 {
            return;
        }
        let period_us = 1e6 / rate;
        let n_sets = sets.len();
        let inputs = kind.inputs();
        let mut newest = [f64::NAN; MAX_INPUTS];
        for (k, set) in sets.iter().enumerate() {
            let t_ns = match self.clocks[1 + node].sample_host_ns(
                u64::from(stamp),
                24,
                rx_ns as i64,
                k,
                period_us,
            ) {
                Some(t) if t.is_finite() && t > 0.0 => t as u64,
                _ => {
                    self.sum.time_fallbacks += 1;
                    rx_ns.saturating_sub(((n_sets - 1 - k) as f64 * period_us * 1e3) as u64)
                }
            };
            let mut raw = [f64::NAN; MAX_INPUTS];
            self.row.clear();
            for (input, slot) in raw.iter_mut().enumerate().take(inputs) {
                if let Some(Some(ch)) = self.map.daq[node].input_channel.get(input) {
                    let v = self.map.channels[*ch].value(set[input]);
                    *slot = v;
                    let zeroed = v - self.zeros[*ch];
                    self.row.push(zeroed);
                    let t = self.t_s(t_ns);
                    if t >= 0.0 {
                        self.sum.channel_peaks[*ch].update(zeroed, t);
                        self.io.live.peak_update(*ch, zeroed);
                    }
                }
            }
            if self.collect {
                let _ = self.io.to_sup.send(RxReport::DaqSet {
                    node,
                    t_ns,
                    values: raw,
                });
            }
            if let (Some(rec), Some(Some(group))) =
                (self.io.record.as_mut(), self.daq_groups.get(node))
                && !self.row.is_empty()
            {
                let res = rec.producer.push_row(*group, t_ns, &self.row);
                if res == Err(sled_record::PushError::Full) {
                    self.gaps[1 + node].recorder_dropped(1);
                    self.sum.record_drops += 1;
                    self.io.live.lost_elsewhere.fetch_add(1, Ordering::Relaxed);
                }
            }
            newest = raw;
        }
        let _ = self.io.to_ctl.push(RxToCtl::DaqValues {
            rx_ns,
            node: node as u8,
            values: newest,
        });
    }

    /// What the loop saw, at its end.
    pub fn finish(mut self) -> RxSummary {
        let stats = self.decoder.stats();
        self.sum.decoded = stats.decoded;
        self.sum.refused = stats.refused();
        self.sum.decode_detail = stats.to_string();
        self.sum.seq_lost = self
            .seq
            .iter()
            .enumerate()
            .map(|(i, s)| (self.node_name(i), s.lost))
            .collect();
        self.sum.gaps = self.gaps.iter().map(|g| g.counts().clone()).collect();
        let now = self.last_rx_ns as i64;
        self.sum.clocks = self
            .clocks
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let e = c.estimator();
                ClockSummary {
                    node: self.node_name(i),
                    method: "reference broadcast (HOST_TimeSync), least-squares offset and drift over 32 points",
                    points: e.points(),
                    accepted: e.accepted,
                    outliers: e.outliers,
                    restarts: e.restarts,
                    drift_ppm: e.drift_ppm(),
                    rms_residual_us: e.rms_ns().map(|r| r / 1e3),
                    offset_ms: e
                        .node_us(now)
                        .map(|node_us| (now as f64 - node_us * 1e3) / 1e6),
                }
            })
            .collect();
        self.sum
    }
}

/// The seat and dummy DAQ nodes send distinct generated heartbeat messages
/// with the same fields: one reading of either into [`Rx::daq_beat`].
macro_rules! daq_heartbeat {
    ($rx:expr, $kind:expr, $rx_ns:expr, $h:expr) => {{
        let h = $h;
        let saturated = h
            .saturated
            .iter()
            .enumerate()
            .fold(0u8, |a, (i, b)| a | (u8::from(*b) << i));
        let faults = u8::from(h.fault_adc)
            | u8::from(h.fault_overrun) << 1
            | u8::from(h.fault_config) << 2
            | u8::from(h.fault_sync_lost) << 3;
        $rx.daq_beat(
            $kind,
            $rx_ns,
            h.state,
            faults,
            saturated,
            h.sample_rate_hz,
            h.inputs,
            h.sync_seq,
            h.sync_rx_time_us,
        );
    }};
}
use daq_heartbeat;

/// A DAQ sample block (`W` inputs per set, as the node's message has them)
/// widened to the receive thread's fixed sets, and how many sets it holds.
fn sample_sets<const W: usize>(sample: &[[i16; W]]) -> ([[i16; MAX_INPUTS]; MAX_SETS], usize) {
    let mut sets = [[0i16; MAX_INPUTS]; MAX_SETS];
    for (a, set) in sets.iter_mut().zip(sample) {
        a[..W.min(MAX_INPUTS)].copy_from_slice(&set[..W.min(MAX_INPUTS)]);
    }
    (sets, sample.len().min(MAX_SETS))
}
