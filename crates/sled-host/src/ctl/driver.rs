//! The control engine's driver: what the control thread does at every
//! wake-up of its timer ([`CtlLoop::period`], a step function the
//! co-simulation runs too), its worker ([`spawn`]), its I/O and its report.

use super::*;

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
