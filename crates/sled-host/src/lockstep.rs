//! The lockstep simulator thread: the report's seat–passenger model run on
//! the measured sled acceleration as it arrives, so the record holds the
//! simulation of the shot that was actually flown next to the measurement.
//!
//! The control thread hands it (t since fire, measured sled acceleration in
//! g) through a bounded lock-free queue every tick it has a new sled sample;
//! this thread steps [`sled_model::Stream`] to that time and records the
//! design variables on `/sim/lockstep/design`. The model runs ≥ 10× faster
//! than real time, so the queue stays nearly empty; if it ever filled, the
//! control thread drops the input (and the run says so) rather than wait.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use serde::Serialize;
use sled_model::{DesignVariables, FloorInput, Peak, Stream};
use sled_record::{Level, Producer, SignalGroup};

use sled_worker::{Worker, WorkerError};

use crate::msg::{Live, SimInput};

/// The recorder's part of the simulator thread.
#[derive(Debug)]
pub struct SimRecord {
    pub producer: Producer,
    pub group: SignalGroup,
    /// Time zero of the shot, ns (rows are logged at t0 + t).
    pub t0_ns: u64,
}

/// What the simulator did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LockstepSummary {
    pub inputs: u64,
    pub steps: u64,
    /// Simulated time reached, s after fire.
    pub t_end_s: f64,
    /// Peak of each design variable (base name, unit, value, time s).
    pub peaks: Vec<(String, String, f64, f64)>,
    pub error: Option<String>,
    pub seat_failed_s: Option<f64>,
    /// The most inputs found waiting at once.
    pub worst_backlog: usize,
}

/// The base name and unit of each design variable, in
/// [`DesignVariables::NAMES`] order (`belt_load`, `lbf`).
pub fn design_signals() -> Vec<(String, String)> {
    DesignVariables::signals()
        .iter()
        .map(|(n, u)| (n.to_string(), u.to_string()))
        .collect()
}

/// The lockstep simulator as a step function over explicit state: fed one
/// input at a time, by the thread of [`spawn`] or, on the deterministic
/// co-simulation, by `crate::cosim` after every control period.
///
/// The record's contract (`sled_record::shot`): the simulation starts from
/// rest at the first input sample, with the floor at that sample's
/// acceleration, so a replay of the record, fed the same samples, runs the
/// same simulation.
#[derive(Debug)]
pub struct Lockstep {
    stream: Stream,
    record: Option<SimRecord>,
    live: Arc<Live>,
    t_end_s: f64,
    state: Option<sled_model::StreamState>,
    started: bool,
    last_t: f64,
    sum: LockstepSummary,
}

impl Lockstep {
    pub fn new(stream: Stream, record: Option<SimRecord>, t_end_s: f64, live: Arc<Live>) -> Self {
        Lockstep {
            stream,
            record,
            live,
            t_end_s,
            state: None,
            started: false,
            last_t: 0.0,
            sum: LockstepSummary::default(),
        }
    }

    /// Steps the model on everything waiting in `input`; how many inputs.
    pub fn drain(&mut self, input: &mut rtrb::Consumer<SimInput>) -> usize {
        let backlog = input.slots();
        self.sum.worst_backlog = self.sum.worst_backlog.max(backlog);
        let mut n = 0;
        while let Ok(x) = input.pop() {
            self.feed(x);
            n += 1;
        }
        n
    }

    /// Steps the model to one input (inputs out of order, past the end or
    /// not a number are counted and skipped).
    pub fn feed(&mut self, x: SimInput) {
        self.sum.inputs += 1;
        if x.t_s <= self.last_t || x.t_s.is_nan() || x.t_s > self.t_end_s {
            return;
        }
        if !self.started {
            self.started = true;
            match self.stream.start(x.t_s, x.accel_g) {
                Ok(s) => self.state = Some(s),
                Err(e) => self.sum.error = Some(e.to_string()),
            }
        }
        let Some(st) = self.state.as_mut() else {
            return;
        };
        let floor = FloorInput {
            t_s: x.t_s,
            pulse_g: x.accel_g,
        };
        match self.stream.step(st, floor) {
            Ok(sample) => {
                self.sum.steps += 1;
                self.last_t = x.t_s;
                if let Some(rec) = self.record.as_mut() {
                    let t_ns = rec.t0_ns as f64 + x.t_s * 1e9;
                    let v = sample.design().values();
                    if rec.producer.push_row(rec.group, t_ns as u64, &v)
                        == Err(sled_record::PushError::Full)
                    {
                        self.live.lost_elsewhere.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
            Err(e) => {
                let text = format!("lockstep simulation stopped at t = {:.4} s: {e}", x.t_s);
                if let Some(rec) = self.record.as_mut() {
                    let t_ns = rec.t0_ns as f64 + x.t_s * 1e9;
                    let _ = rec
                        .producer
                        .push_event(t_ns as u64, Level::Warning, "lockstep", &text);
                }
                self.sum.error = Some(text);
                self.sum.seat_failed_s = st.seat_failed_s();
                self.sum.peaks = peaks_of(st.peaks.design.iter());
                self.state = None;
            }
        }
    }

    /// What the simulator did, at its end.
    pub fn finish(mut self) -> LockstepSummary {
        self.sum.t_end_s = self.last_t;
        if let Some(st) = &self.state {
            self.sum.seat_failed_s = st.seat_failed_s();
            self.sum.peaks = peaks_of(st.peaks.design.iter());
        }
        self.sum
    }
}

/// Starts the simulator's worker; it ends when asked to stop (or its
/// producer is gone) and its queue is empty.
/// Inputs past `t_end_s` are skipped.
pub fn spawn(
    stream: Stream,
    mut input: rtrb::Consumer<SimInput>,
    record: Option<SimRecord>,
    t_end_s: f64,
    live: Arc<Live>,
) -> Result<Worker<LockstepSummary>, WorkerError> {
    Worker::spawn("sled-lockstep", move |stop| {
        let mut sim = Lockstep::new(stream, record, t_end_s, live);
        loop {
            if sim.drain(&mut input) == 0 {
                // The stop is looked at only on an empty queue: every
                // input handed over before it is simulated. A producer
                // that is gone (the control thread ended) hands nothing
                // more either.
                if (stop.requested() || input.is_abandoned()) && input.is_empty() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        sim.finish()
    })
}

fn peaks_of<'a>(peaks: impl Iterator<Item = &'a Peak>) -> Vec<(String, String, f64, f64)> {
    design_signals()
        .into_iter()
        .zip(peaks)
        .map(|((n, u), p)| (n, u, p.value, p.t_s))
        .collect()
}

/// The peaks of a batch run in the same shape as the lockstep ones, with
/// times moved by `t_offset_s`.
pub fn trace_peaks(trace: &sled_model::Trace, t_offset_s: f64) -> Vec<(String, String, f64, f64)> {
    design_signals()
        .into_iter()
        .zip(trace.peaks.design.iter())
        .map(|((n, u), p)| (n, u, p.value, p.t_s + t_offset_s))
        .collect()
}
