//! The real-time loop around a [`Rig`]: one tick per control period on
//! absolute deadlines of an injected [`Clock`] (so a late wake-up never
//! shifts the later ticks), the bus drained before each tick, the rig's
//! frames sent after it, and a clean stop that takes the sled safe first.
//!
//! A tick that wakes so late that it has passed the next deadline is
//! counted; the rig then steps its physics over the whole gap at once, and
//! the loop moves to the next deadline still ahead (the phase is kept).
//!
//! Two ways in: [`run`] blocks the calling thread (what `sledctl mock-rig`
//! does, stopped by [`stop_on_signals`]); [`spawn`] starts the rig in a
//! thread of its own and hands back a [`RunningRig`] to stop it with:
//!
//! ```no_run
//! # fn main() -> Result<(), sled_mock::Error> {
//! use std::sync::Arc;
//! use sled_can::clock::MonotonicClock;
//! let rig = sled_config::builtin::mock_rig().map_err(|e| sled_mock::Error::Config(e.to_string()))?;
//! let cfg = sled_mock::MockConfig::resolve(&rig, ".".as_ref(), &Default::default())?;
//! let bus = sled_can::open("vbus:demo", &Default::default())?;
//! let running = sled_mock::runner::spawn(cfg, bus, Arc::new(MonotonicClock), |e| eprintln!("{}", e.text))?;
//! // ... drive a shot on vbus:demo from the host ...
//! let (stats, rig) = running.stop()?; // the sled goes safe and comes to rest first
//! # let _ = (stats, rig); Ok(()) }
//! ```

use sled_worker::Worker;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use sled_can::clock::{Clock, Timestamp};
use sled_can::{Received, Transport};

use crate::Error;
use crate::config::MockConfig;
use crate::rig::{Rig, RigEvent};

/// Longest the rig waits for the sled to stop after a stop request.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(5);

/// How the loop went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunStats {
    pub ticks: u64,
    /// Ticks that woke after the next deadline had already passed.
    pub late_ticks: u64,
    /// Deadlines skipped over.
    pub missed_ticks: u64,
    pub max_lateness_ns: u64,
    /// Time spent in `Rig::tick`, largest and total, ns.
    pub max_work_ns: u64,
    pub total_work_ns: u64,
    pub frames_received: u64,
    pub frames_sent: u64,
    /// Frames the transport refused (queue full, bus-off).
    pub send_errors: u64,
}

/// When to stop.
#[derive(Debug, Clone, Copy)]
pub struct StopWhen<'a> {
    /// Set from a signal handler or another thread.
    pub flag: &'a AtomicBool,
    /// Stop at this bus time as well.
    pub at: Option<Timestamp>,
}

/// Runs `rig` on `bus` until asked to stop; the sled is safe and at rest
/// (or [`STOP_TIMEOUT`] has passed) when this returns.
pub fn run(
    rig: &mut Rig,
    bus: &dyn Transport,
    clock: &dyn Clock,
    stop: StopWhen<'_>,
    on_event: &mut dyn FnMut(&RigEvent),
) -> Result<RunStats, Error> {
    let period = rig.tick_period();
    let mut stats = RunStats::default();
    let mut deadline = rig.now() + period;
    let mut pending: Vec<Received> = Vec::new();
    let mut inbox: Vec<Received> = Vec::new();
    let mut stopping_since: Option<Timestamp> = None;
    loop {
        clock.sleep_until(deadline);
        let woke = clock.now();
        let late = woke.saturating_duration_since(deadline);
        stats.max_lateness_ns = stats.max_lateness_ns.max(late.as_nanos() as u64);
        if late >= period {
            stats.late_ticks += 1;
        }
        tick_once(
            rig,
            bus,
            deadline,
            &mut pending,
            &mut inbox,
            &mut stats,
            &|| clock.now(),
        )?;
        for e in rig.take_events() {
            on_event(&e);
        }
        let asked = stop.flag.load(Ordering::Relaxed) || stop.at.is_some_and(|t| deadline >= t);
        if asked && stopping_since.is_none() {
            stopping_since = Some(deadline);
            rig.shutdown();
            for e in rig.take_events() {
                on_event(&e);
            }
        }
        if let Some(since) = stopping_since
            && (rig.settled() || deadline.saturating_duration_since(since) >= STOP_TIMEOUT)
        {
            // One more status so the bus sees the final state, then leave.
            let _ = bus.flush(Duration::from_millis(50));
            return Ok(stats);
        }
        deadline = deadline + period;
        let now = clock.now();
        if now > deadline + period {
            let behind = now.saturating_duration_since(deadline).as_nanos() / period.as_nanos();
            stats.missed_ticks += behind as u64;
            deadline = deadline + period * behind as u32;
        }
    }
}

/// One tick of `rig` at `deadline`: what the bus delivered by then goes in,
/// the rig steps, its frames go out. The one body of the real-time loop
/// ([`run`]) and of the co-simulated rig ([`SimRig`]).
fn tick_once(
    rig: &mut Rig,
    bus: &dyn Transport,
    deadline: Timestamp,
    pending: &mut Vec<Received>,
    inbox: &mut Vec<Received>,
    stats: &mut RunStats,
    now: &dyn Fn() -> Timestamp,
) -> Result<(), Error> {
    loop {
        match bus.try_recv() {
            Ok(Some(r)) => pending.push(r),
            Ok(None) => break,
            // Reported once by the transport; the rig's own bus-off
            // faults are simulated in its gates.
            Err(e) if e.is_transient() => break,
            Err(e) => return Err(Error::Bus(e)),
        }
    }
    inbox.clear();
    let mut i = 0;
    while i < pending.len() {
        if pending[i].timestamp <= deadline {
            inbox.push(pending.remove(i));
        } else {
            i += 1;
        }
    }
    stats.frames_received += inbox.len() as u64;
    let t_work = now();
    let frames = rig.tick(deadline, inbox);
    for f in frames {
        match bus.send(f) {
            Ok(()) => stats.frames_sent += 1,
            Err(e) if e.is_transient() => stats.send_errors += 1,
            Err(e) => return Err(Error::Bus(e)),
        }
    }
    let work = now().saturating_duration_since(t_work).as_nanos() as u64;
    stats.max_work_ns = stats.max_work_ns.max(work);
    stats.total_work_ns += work;
    stats.ticks += 1;
    Ok(())
}

/// The rig as a node of a deterministic co-simulation
/// ([`sled_can::sim::SimNode`]): woken on every tick of its period on the
/// simulated clock, it runs the same tick as the real-time loop. Its log
/// lines are kept ([`SimRig::events`]).
#[derive(Debug)]
pub struct SimRig {
    rig: Rig,
    bus: Box<dyn Transport>,
    next: Timestamp,
    pending: Vec<Received>,
    inbox: Vec<Received>,
    stats: RunStats,
    events: Vec<RigEvent>,
}

impl SimRig {
    /// The rig of `cfg` on `bus`, booting at `now` (the simulated clock's
    /// reading); its first tick is one period later.
    pub fn new(cfg: MockConfig, bus: Box<dyn Transport>, now: Timestamp) -> Result<SimRig, Error> {
        let rig = Rig::new(cfg, now)?;
        let next = now + rig.tick_period();
        Ok(SimRig {
            rig,
            bus,
            next,
            pending: Vec::new(),
            inbox: Vec::new(),
            stats: RunStats::default(),
            events: Vec::new(),
        })
    }

    /// The rig (its sled, plant, DAQ nodes and counters).
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// How its ticks went.
    pub fn stats(&self) -> RunStats {
        self.stats
    }

    /// Its log lines so far (state changes, refusals, faults).
    pub fn events(&self) -> &[RigEvent] {
        &self.events
    }
}

impl sled_can::sim::SimNode for SimRig {
    fn next_wake(&self) -> Timestamp {
        self.next
    }

    fn wake(&mut self, now: Timestamp) -> Result<(), String> {
        let deadline = self.next.max(now);
        tick_once(
            &mut self.rig,
            self.bus.as_ref(),
            deadline,
            &mut self.pending,
            &mut self.inbox,
            &mut self.stats,
            &|| deadline,
        )
        .map_err(|e| e.to_string())?;
        self.events.extend(self.rig.take_events());
        self.next = deadline + self.rig.tick_period();
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// A flag SIGINT and SIGTERM (Ctrl-C, `kill`) set, for [`StopWhen`]
/// (`sled_worker::signal`, the same handlers the host aborts on).
pub fn stop_on_signals() -> Result<&'static AtomicBool, Error> {
    static STOP: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    let flag = STOP.get_or_init(|| Arc::new(AtomicBool::new(false)));
    sled_worker::signal::stop_on_terminate(flag, false)
        .map_err(|e| Error::Thread(e.to_string()))?;
    Ok(flag)
}

/// A rig running in its own thread ([`spawn`]). Dropping it stops the rig
/// and waits for the thread.
#[derive(Debug)]
pub struct RunningRig {
    worker: Worker<Result<(RunStats, Rig), Error>>,
}

impl RunningRig {
    /// Asks the rig to stop without waiting (it takes the sled safe first).
    pub fn request_stop(&self) {
        self.worker.request_stop();
    }

    /// The thread has ended (stopped, or a bus error).
    pub fn is_finished(&self) -> bool {
        self.worker.is_finished()
    }

    /// Stops the rig and waits for it: the sled is safe and at rest (or
    /// [`STOP_TIMEOUT`] has passed). Returns how the loop went and the rig
    /// as it ended (its sled, plant, DAQ nodes and counters).
    pub fn stop(self) -> Result<(RunStats, Rig), Error> {
        self.worker
            .stop()
            .map_err(|e| Error::Thread(e.to_string()))?
    }
}

/// Starts the rig of `cfg` on `bus` in a thread of its own, booting now on
/// `clock`; `on_event` gets the rig's log lines (state changes, refusals,
/// faults) in that thread. Configuration errors (a fault naming nothing,
/// a seat the model refuses) come back here, before the thread starts.
pub fn spawn(
    cfg: MockConfig,
    bus: Box<dyn Transport>,
    clock: Arc<dyn Clock>,
    mut on_event: impl FnMut(&RigEvent) + Send + 'static,
) -> Result<RunningRig, Error> {
    let mut rig = Rig::new(cfg, clock.now())?;
    let worker = Worker::spawn("mock-rig", move |stop| {
        let stats = run(
            &mut rig,
            bus.as_ref(),
            clock.as_ref(),
            StopWhen {
                flag: stop.flag(),
                at: None,
            },
            &mut on_event,
        )?;
        Ok((stats, rig))
    })
    .map_err(|e| Error::Thread(e.to_string()))?;
    Ok(RunningRig { worker })
}
