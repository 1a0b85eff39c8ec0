//! The whole rig as one step function: the sled node, the DAQ nodes, the
//! plant, the seat and dummy, the sensors and the injected faults, advanced
//! one control tick at a time on injected time.
//!
//! A tick at bus time `now`:
//! 1. the plant, the seat model and the sensors advance from the last tick
//!    to `now` in base steps (10 kHz for the example rig) under the command
//!    the sled node chose at the last tick; the DAQ nodes sample on their
//!    own grids and fill sample blocks;
//! 2. the host frames received since the last tick are handled, each with
//!    its own receive time (watchdog, time-sync capture);
//! 3. the sled node's control step chooses the command until the next tick;
//! 4. every node's frames due now go out through its transmit gate.
//!
//! Nothing here reads a clock or touches a bus, so a test drives a rig
//! with hand-made frames and a recorded shot replays bit for bit.

use std::time::Duration;

use sled_can::clock::Timestamp;
use sled_can::{Frame, Received};
use sled_config::mock::{FaultKind, FaultTarget};
use sled_protocol::Decoder;
use sled_protocol::msg::{AbortReason, SledState};

use crate::Error;
use crate::config::MockConfig;
use crate::daq::DaqNode;
use crate::plant::{Plant, PlantFaults, PlantInput, PlantState};
use crate::rng::Rng;
use crate::seat::{SETTLE_S, SeatSim, SeatStatus};
use crate::sensor::SensorFault;
use crate::sled::{Interlocks, SledEvent, SledNode};
use crate::tx::{GateMode, TxGate};

/// Something worth telling the operator.
#[derive(Debug, Clone, PartialEq)]
pub struct RigEvent {
    /// Seconds since the rig started.
    pub t_s: f64,
    pub text: String,
}

/// Counters of a rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RigStats {
    pub ticks: u64,
    pub base_steps: u64,
    pub frames_in: u64,
    pub frames_refused: u64,
    pub frames_out: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Where {
    Sled,
    Daq(usize),
    Input(usize, usize),
    Brake,
    Stroke,
    Interlock,
}

/// The mock rig.
#[derive(Debug)]
pub struct Rig {
    cfg: MockConfig,
    t0: Timestamp,
    now: Timestamp,
    base_dt: Duration,
    tick: Duration,
    plant: Plant,
    plant_state: PlantState,
    plant_input: PlantInput,
    sled: SledNode,
    daqs: Vec<DaqNode>,
    seat: SeatSim,
    sled_gate: TxGate,
    daq_gates: Vec<TxGate>,
    fault_at: Vec<Where>,
    fault_on: Vec<bool>,
    bus_off_before: Vec<bool>,
    decoder: Decoder,
    outbox: Vec<Frame>,
    scratch: Vec<(Timestamp, Frame)>,
    events: Vec<RigEvent>,
    fired: Option<Timestamp>,
    rest_since: Option<Timestamp>,
    interlocks: Interlocks,
    plant_faults: PlantFaults,
    input_faults: Vec<Vec<Option<SensorFault>>>,
    pub stats: RigStats,
}

impl Rig {
    /// A rig that boots at bus time `t0`.
    pub fn new(cfg: MockConfig, t0: Timestamp) -> Result<Rig, Error> {
        let base_dt = Duration::from_secs_f64(cfg.base_dt_s());
        let tick = base_dt * cfg.substeps;
        let plant = Plant::new(cfg.plant.clone(), cfg.base_dt_s());
        let plant_state = plant.start();
        let sled = SledNode::new(
            cfg.sled.clone(),
            cfg.seed,
            t0,
            cfg.clock_drift,
            cfg.sync_jitter_s,
        );
        let daqs: Vec<DaqNode> = cfg
            .daqs
            .iter()
            .map(|d| {
                DaqNode::new(
                    d,
                    cfg.seed,
                    t0,
                    cfg.sled.init_s,
                    cfg.clock_drift,
                    cfg.sync_jitter_s,
                    cfg.base_dt_s(),
                )
            })
            .collect();
        let seat = SeatSim::new(
            cfg.seat.params.clone(),
            cfg.seat.scenario,
            cfg.seat.readings,
        )?;
        let mut fault_at = Vec::new();
        for f in &cfg.faults {
            let w = match &f.target {
                FaultTarget::Node(n) if *n == cfg.sled_node => Where::Sled,
                FaultTarget::Node(n) => Where::Daq(
                    daqs.iter()
                        .position(|d| &d.name == n)
                        .ok_or_else(|| Error::Config(format!("fault `{f}`: no node `{n}`")))?,
                ),
                FaultTarget::Channel(c) => daqs
                    .iter()
                    .enumerate()
                    .find_map(|(i, d)| d.input_of(c).map(|k| Where::Input(i, k)))
                    .ok_or_else(|| Error::Config(format!("fault `{f}`: no DAQ channel `{c}`")))?,
                FaultTarget::Brake => Where::Brake,
                FaultTarget::Stroke => Where::Stroke,
                FaultTarget::Interlock => Where::Interlock,
            };
            fault_at.push(w);
        }
        let input_faults = daqs.iter().map(|d| vec![None; d.layout().inputs]).collect();
        Ok(Rig {
            sled_gate: TxGate::new(Rng::derive(cfg.seed, "tx:sled")),
            daq_gates: daqs
                .iter()
                .map(|d| TxGate::new(Rng::derive(cfg.seed, &format!("tx:{}", d.name))))
                .collect(),
            fault_on: vec![false; cfg.faults.len()],
            bus_off_before: vec![false; daqs.len() + 1],
            cfg,
            t0,
            now: t0,
            base_dt,
            tick,
            plant,
            plant_state,
            plant_input: PlantInput::default(),
            sled,
            daqs,
            seat,
            fault_at,
            decoder: Decoder::new(),
            outbox: Vec::new(),
            scratch: Vec::new(),
            events: Vec::new(),
            fired: None,
            rest_since: None,
            interlocks: Interlocks::default(),
            plant_faults: PlantFaults::default(),
            input_faults,
            stats: RigStats::default(),
        })
    }

    pub fn config(&self) -> &MockConfig {
        &self.cfg
    }

    /// The control period.
    pub fn tick_period(&self) -> Duration {
        self.tick
    }

    /// Bus time of the last tick.
    pub fn now(&self) -> Timestamp {
        self.now
    }

    /// When the rig booted.
    pub fn started_at(&self) -> Timestamp {
        self.t0
    }

    pub fn sled(&self) -> &SledNode {
        &self.sled
    }

    pub fn plant(&self) -> &PlantState {
        &self.plant_state
    }

    /// What the plant is commanded until the next tick.
    pub fn plant_input(&self) -> PlantInput {
        self.plant_input
    }

    pub fn daqs(&self) -> &[DaqNode] {
        &self.daqs
    }

    pub fn seat(&self) -> &SeatSim {
        &self.seat
    }

    pub fn interlocks(&self) -> Interlocks {
        self.interlocks
    }

    fn secs(&self, t: Timestamp) -> f64 {
        t.saturating_duration_since(self.t0).as_secs_f64()
    }

    fn log(&mut self, text: String) {
        self.events.push(RigEvent {
            t_s: self.secs(self.now),
            text,
        });
    }

    /// What happened since the last call.
    pub fn take_events(&mut self) -> Vec<RigEvent> {
        std::mem::take(&mut self.events)
    }

    /// Takes the sled safe (the operator stops the rig).
    pub fn shutdown(&mut self) {
        self.sled.go_safe(AbortReason::Operator);
        self.drain_sled_events();
    }

    /// The sled is at rest and in Safe, Fault, Idle or Init.
    pub fn settled(&self) -> bool {
        !matches!(
            self.sled.state(),
            SledState::Firing | SledState::Braking | SledState::Armed
        ) && self.plant_state.at_rest()
    }

    fn gate_mode(&self, node: Where) -> GateMode {
        let mut m = GateMode::default();
        for (i, f) in self.cfg.faults.iter().enumerate() {
            if self.fault_at[i] != node || !self.fault_on[i] {
                continue;
            }
            match f.kind {
                FaultKind::Silent => m.silent = true,
                FaultKind::BusOff => m.bus_off = true,
                FaultKind::Drop { probability } => m.drop = m.drop.max(probability),
                FaultKind::Delay { delay_s } => m.delay_s = m.delay_s.max(delay_s),
                _ => {}
            }
        }
        m
    }

    /// Which faults are in force at `now`, and what they change.
    fn update_faults(&mut self) {
        let now_s = self.secs(self.now);
        let fired_s = self.fired.map(|t| self.secs(t));
        let mut ilk = Interlocks::default();
        let mut pf = PlantFaults::default();
        for row in &mut self.input_faults {
            row.iter_mut().for_each(|f| *f = None);
        }
        for i in 0..self.cfg.faults.len() {
            let on = self.cfg.faults[i].active(now_s, fired_s);
            if on != self.fault_on[i] {
                self.fault_on[i] = on;
                // One-shot faults act when they begin.
                if let (true, Where::Daq(d)) = (on, self.fault_at[i]) {
                    match self.cfg.faults[i].kind {
                        FaultKind::Reboot => self.daqs[d].reboot(self.now),
                        FaultKind::ClockJump { jump_s } => self.daqs[d].jump_clock(jump_s),
                        _ => {}
                    }
                }
                let text = format!(
                    "fault {} {}",
                    self.cfg.faults[i],
                    if on { "begins" } else { "ends" }
                );
                self.log(text);
            }
            if !on {
                continue;
            }
            let f = &self.cfg.faults[i];
            match (self.fault_at[i], f.kind) {
                (Where::Input(d, k), FaultKind::Stuck) => {
                    self.input_faults[d][k] = Some(SensorFault::Stuck)
                }
                (Where::Input(d, k), FaultKind::Saturated { sign }) => {
                    self.input_faults[d][k] = Some(SensorFault::Saturated(sign))
                }
                (Where::Brake, FaultKind::BrakeWeak { fraction }) => {
                    pf.brake_fraction = pf.brake_fraction.min(fraction)
                }
                (Where::Stroke, FaultKind::StrokeShort { stroke_m }) => {
                    pf.stroke_m = Some(stroke_m.unwrap_or(0.5 * self.cfg.plant.stroke_m))
                }
                (Where::Interlock, FaultKind::InterlockOpen { interlock }) => {
                    let idx = sled_config::mock::Interlock::ALL
                        .iter()
                        .position(|x| *x == interlock)
                        .unwrap_or(0);
                    ilk.0[idx] = false;
                }
                _ => {}
            }
        }
        self.interlocks = ilk;
        self.plant_faults = pf;
        // A controller that goes bus-off knows it at once.
        let sled_off = self.gate_mode(Where::Sled).bus_off;
        if sled_off && !self.bus_off_before[0] {
            self.sled.trip(AbortReason::BusError);
        }
        self.bus_off_before[0] = sled_off;
        for d in 0..self.daqs.len() {
            let off = self.gate_mode(Where::Daq(d)).bus_off;
            if off && !self.bus_off_before[d + 1] {
                self.daqs[d].note_overrun();
            }
            self.bus_off_before[d + 1] = off;
        }
    }

    fn base_step(&mut self, t: Timestamp, n: u64) {
        self.plant
            .step(&mut self.plant_state, self.plant_input, self.plant_faults);
        if self.seat.status == SeatStatus::Running {
            let ts = self.secs(t);
            let mut a = self.plant_state.accel_mps2;
            let braking = matches!(
                self.sled.state(),
                SledState::Braking | SledState::Safe | SledState::Fault
            );
            if braking && !self.cfg.seat.drive_braking {
                a = a.max(0.0);
            }
            self.seat.step(ts, a);
            if let SeatStatus::Failed(why) = self.seat.status.clone() {
                self.log(format!("seat model stopped: {why}; its outputs hold"));
            }
        }
        let outputs = *self.seat.outputs();
        for (i, d) in self.daqs.iter_mut().enumerate() {
            if n.is_multiple_of(u64::from(d.decimation())) {
                d.sample(t, &outputs, &self.input_faults[i]);
            }
        }
    }

    fn drain_sled_events(&mut self) {
        for e in self.sled.take_events() {
            let text = match e {
                SledEvent::State { from, to, reason } => {
                    if reason == AbortReason::None {
                        format!("sled {from} -> {to}")
                    } else {
                        format!("sled {from} -> {to} ({reason})")
                    }
                }
                SledEvent::Rejected { what, why } => format!("sled refused {what}: {why}"),
                SledEvent::Armed { session, token } => {
                    format!("sled armed: session {session}, token {token:08x}")
                }
                SledEvent::Fired { session } => format!("sled fired (session {session})"),
                SledEvent::Profile(st) => format!("profile upload: {st}"),
                SledEvent::SetpointFallback => {
                    "setpoint stream lost: the sled flies its profile".to_string()
                }
            };
            self.log(text);
        }
    }

    /// One control tick at bus time `now` with the host frames received
    /// since the last one (timestamps ≤ `now`). Returns the frames to send.
    pub fn tick(&mut self, now: Timestamp, inbox: &[Received]) -> &[Frame] {
        self.outbox.clear();
        if now < self.now {
            return &self.outbox;
        }
        // 1. Physics up to now, under the faults in force at the last tick.
        let steps = (now.as_nanos() - self.now.as_nanos()) / self.base_dt.as_nanos().max(1) as u64;
        let first = self.stats.base_steps;
        for j in 0..steps {
            let t = self.now + self.base_dt * (j as u32 + 1);
            self.base_step(t, first + j + 1);
        }
        self.stats.base_steps += steps;
        self.now = now;
        self.stats.ticks += 1;
        self.update_faults();

        // 2. Host frames.
        let sled_off = self.gate_mode(Where::Sled).bus_off;
        let daq_off: Vec<bool> = (0..self.daqs.len())
            .map(|d| self.gate_mode(Where::Daq(d)).bus_off)
            .collect();
        for r in inbox {
            if r.own {
                continue;
            }
            let Some(msg) = self.decoder.decode(&r.frame) else {
                self.stats.frames_refused += 1;
                continue;
            };
            if !msg.name().starts_with("HOST_") {
                continue;
            }
            self.stats.frames_in += 1;
            if !sled_off {
                let before = self.sled.state();
                self.sled
                    .on_message(&msg, r.timestamp, now, &self.plant_state, self.interlocks);
                // A reset to Idle after a shot: the rig's winch has brought
                // the sled back to its start position (it is at rest, or the
                // sled would have refused the reset), so the next shot has
                // the whole stroke.
                if msg.name() == "HOST_Reset"
                    && before != sled_protocol::msg::SledState::Idle
                    && self.sled.state() == sled_protocol::msg::SledState::Idle
                {
                    self.plant_state.position_m = 0.0;
                }
            }
            for (d, node) in self.daqs.iter_mut().enumerate() {
                if !daq_off[d] {
                    node.on_message(&msg, r.timestamp);
                }
            }
        }

        // 3. Control.
        self.plant_input = self.sled.control(now, &self.plant_state, self.interlocks);
        let fired = self.sled.fired_at();
        if fired != self.fired
            && let Some(t) = fired
        {
            self.fired = Some(t);
            let ts = self.secs(t);
            if let Err(e) = self.seat.begin(ts) {
                self.log(format!("seat model did not start: {e}"));
            }
        }
        if self.seat.status == SeatStatus::Running {
            if self.settled() {
                let since = *self.rest_since.get_or_insert(now);
                if now.saturating_duration_since(since).as_secs_f64() >= SETTLE_S {
                    self.seat.settle();
                }
            } else {
                self.rest_since = None;
            }
        }
        self.drain_sled_events();

        // 4. Frames.
        let mut sled_frames = Vec::new();
        let ilk = self.interlocks;
        if let Err(e) = self
            .sled
            .frames(now, &self.plant_state, ilk, &mut sled_frames)
        {
            self.log(format!("sled frame not encoded: {e}"));
        }
        let mode = self.gate_mode(Where::Sled);
        for f in sled_frames {
            self.sled_gate.send(f, now, mode, &mut self.outbox);
        }
        self.sled_gate.release(now, mode, &mut self.outbox);
        for d in 0..self.daqs.len() {
            self.daqs[d].tick(now);
            self.scratch.clear();
            self.daqs[d].take_frames(&mut self.scratch);
            let mode = self.gate_mode(Where::Daq(d));
            for (t, f) in self.scratch.drain(..) {
                self.daq_gates[d].send(f, t, mode, &mut self.outbox);
            }
            self.daq_gates[d].release(now, mode, &mut self.outbox);
        }
        self.stats.frames_out += self.outbox.len() as u64;
        &self.outbox
    }
}
