//! A DAQ node as the DBC defines it: it samples its inputs on its own
//! clock's grid, streams sample blocks (`DAQ_*_Samples`: a sequence counter,
//! the node time of the first set in its low 24 bits, N sets of M inputs)
//! while `Streaming`, and sends its heartbeat every period of the DBC (50 ms) with its state,
//! the inputs that reached their limit since the last one, its rate, and
//! its capture of the last `HOST_TimeSync`.
//!
//! States: `Init` for its self-test after boot, then `Idle`; a
//! `HOST_StateRequest` (to it or to all) with `Stream` starts streaming and
//! with `Idle` stops it; one second without a host heartbeat stops it too.
//! `HOST_Abort` does not stop streaming: the data through an abort is what
//! the record needs most.

use sled_can::Frame;
use sled_can::clock::Timestamp;
use sled_config::protocol::DaqLayout;
use sled_protocol::msg::{
    DaqDummyHeartbeat, DaqDummySamples, DaqSeatHeartbeat, DaqSeatSamples, DaqState, Message,
    NodeTarget, StateRequestKind,
};
use sled_protocol::{CanMessage, Error as ProtocolError};

use crate::clock::NodeClock;
use crate::config::{DaqSetup, InputSetup};
use crate::rng::Rng;
use crate::seat::Outputs;
use crate::sensor::{Sensor, SensorFault, SensorParams};

/// Inputs a node can have (the DBC's largest is 6).
pub const MAX_INPUTS: usize = 8;

/// Without a host heartbeat this long, a node stops streaming, s.
pub const HOST_LOST_S: f64 = 1.0;
/// Without a time sync this long while streaming, `FaultSyncLost`, s.
pub const SYNC_LOST_S: f64 = 1.0;

#[derive(Debug, Clone)]
struct Input {
    setup: Option<InputSetup>,
    sensor: Sensor,
}

/// One DAQ node.
#[derive(Debug, Clone)]
pub struct DaqNode {
    pub name: String,
    layout: DaqLayout,
    target: NodeTarget,
    decimation: u32,
    inputs: Vec<Input>,
    state: DaqState,
    clock: NodeClock,
    boot: Timestamp,
    init_s: f64,
    block: Vec<[i16; MAX_INPUTS]>,
    block_t0_us: u64,
    seq: u8,
    hb_counter: u8,
    next_hb: Timestamp,
    saturated: [bool; MAX_INPUTS],
    sync: (u8, u32),
    last_sync_rx: Option<Timestamp>,
    sync_jitter_s: f64,
    jitter: Rng,
    last_host_hb: Option<Timestamp>,
    overrun: bool,
    /// Frames produced, with the time they were produced.
    pending: Vec<(Timestamp, Frame)>,
    /// Sample blocks streamed.
    pub blocks_sent: u64,
}

impl DaqNode {
    pub fn new(
        setup: &DaqSetup,
        seed: u64,
        boot: Timestamp,
        init_s: f64,
        clock_drift: f64,
        sync_jitter_s: f64,
        base_dt_s: f64,
    ) -> DaqNode {
        let dt = base_dt_s * f64::from(setup.decimation);
        let inputs = setup
            .inputs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let params = s.as_ref().map_or(
                    // An unused input: a couple of counts of noise about zero.
                    SensorParams {
                        full_scale: f64::from(crate::sensor::FULL_SCALE_COUNTS),
                        noise_rms: 1.5,
                        offset: 0.0,
                        adc_bits: 16,
                        ringing: None,
                    },
                    |s| s.sensor.clone(),
                );
                let label = format!("noise:{}:{i}", setup.name);
                Input {
                    setup: s.clone(),
                    sensor: Sensor::new(params, dt, Rng::derive(seed, &label)),
                }
            })
            .collect();
        let mut crng = Rng::derive(seed, &format!("clock:{}", setup.name));
        let target = if setup.layout.node == DaqSeatSamples::SENDER {
            NodeTarget::DaqSeat
        } else {
            NodeTarget::DaqDummy
        };
        DaqNode {
            name: setup.name.clone(),
            layout: setup.layout,
            target,
            decimation: setup.decimation.max(1),
            inputs,
            state: DaqState::Init,
            clock: NodeClock::random(boot, clock_drift, &mut crng),
            boot,
            init_s,
            block: Vec::with_capacity(setup.layout.sets_per_frame),
            block_t0_us: 0,
            seq: 0,
            hb_counter: 0,
            next_hb: boot,
            saturated: [false; MAX_INPUTS],
            sync: (0, 0),
            last_sync_rx: None,
            sync_jitter_s,
            jitter: Rng::derive(seed, &format!("sync:{}", setup.name)),
            last_host_hb: None,
            overrun: false,
            pending: Vec::new(),
            blocks_sent: 0,
        }
    }

    pub fn state(&self) -> DaqState {
        self.state
    }

    pub fn clock(&self) -> &NodeClock {
        &self.clock
    }

    pub fn layout(&self) -> &DaqLayout {
        &self.layout
    }

    pub fn decimation(&self) -> u32 {
        self.decimation
    }

    /// The channel on each input, if any.
    pub fn channel_of(&self, input: usize) -> Option<&str> {
        self.inputs
            .get(input)
            .and_then(|i| i.setup.as_ref())
            .map(|s| s.channel.as_str())
    }

    /// The input a channel is on.
    pub fn input_of(&self, channel: &str) -> Option<usize> {
        self.inputs
            .iter()
            .position(|i| i.setup.as_ref().is_some_and(|s| s.channel == channel))
    }

    /// Takes one sample set at bus time `t` of the outputs there; `faults`
    /// by input.
    pub fn sample(&mut self, t: Timestamp, outputs: &Outputs, faults: &[Option<SensorFault>]) {
        let mut set = [0i16; MAX_INPUTS];
        for (i, input) in self.inputs.iter_mut().enumerate() {
            let x = input.setup.as_ref().map_or(0.0, |s| s.pick.value(outputs));
            let (c, sat) = input.sensor.sample(x, faults.get(i).copied().flatten());
            set[i] = c;
            if sat && i < MAX_INPUTS {
                self.saturated[i] = true;
            }
        }
        if self.state != DaqState::Streaming {
            self.block.clear();
            return;
        }
        if self.block.is_empty() {
            self.block_t0_us = self.clock.micros(t);
        }
        self.block.push(set);
        if self.block.len() >= self.layout.sets_per_frame {
            match self.samples_frame() {
                Ok(f) => {
                    self.pending.push((t, f));
                    self.blocks_sent += 1;
                }
                Err(_) => self.overrun = true,
            }
            self.seq = self.seq.wrapping_add(1);
            self.block.clear();
        }
    }

    fn samples_frame(&self) -> Result<Frame, ProtocolError> {
        let t0 = (self.block_t0_us & 0xFF_FFFF) as u32;
        if self.target == NodeTarget::DaqSeat {
            let mut m = DaqSeatSamples {
                seq: self.seq,
                node_time_us: t0,
                ..Default::default()
            };
            for (k, set) in self.block.iter().enumerate().take(m.sample.len()) {
                let n = m.sample[k].len();
                m.sample[k].copy_from_slice(&set[..n]);
            }
            m.to_frame()
        } else {
            let mut m = DaqDummySamples {
                seq: self.seq,
                node_time_us: t0,
                ..Default::default()
            };
            for (k, set) in self.block.iter().enumerate().take(m.sample.len()) {
                let n = m.sample[k].len();
                m.sample[k].copy_from_slice(&set[..n]);
            }
            m.to_frame()
        }
    }

    fn for_me(&self, target: NodeTarget) -> bool {
        target == NodeTarget::All || target == self.target
    }

    /// A host frame received at `rx`.
    pub fn on_message(&mut self, msg: &Message, rx: Timestamp) {
        match msg {
            Message::HostHeartbeat(_) => self.last_host_hb = Some(rx),
            Message::HostTimeSync(s) => {
                let jitter_us = self.jitter.symmetric(self.sync_jitter_s * 1e6);
                let us = (self.clock.micros_f64(rx) + jitter_us).max(0.0) as u64;
                self.sync = (s.sync_seq, us as u32);
                self.last_sync_rx = Some(rx);
            }
            Message::HostStateRequest(r) if self.for_me(r.target) => match r.request {
                StateRequestKind::Stream if self.state == DaqState::Idle => {
                    self.state = DaqState::Streaming;
                    self.block.clear();
                }
                StateRequestKind::Idle if self.state == DaqState::Streaming => {
                    self.state = DaqState::Idle;
                    self.block.clear();
                }
                _ => {}
            },
            Message::HostReset(_) => {
                self.overrun = false;
                if self.state == DaqState::Fault {
                    self.state = DaqState::Idle;
                }
            }
            _ => {}
        }
    }

    /// Restarts the node at `now`, as a power cycle or a watchdog reset
    /// would: its clock counts again from (near) zero at the same crystal
    /// rate, its counters start over, what it had not sent is gone, and it
    /// is back in Init; it streams again only when the host asks.
    pub fn reboot(&mut self, now: Timestamp) {
        self.clock = self.clock.restarted(now);
        self.boot = now;
        self.state = DaqState::Init;
        self.block.clear();
        self.block_t0_us = 0;
        self.seq = 0;
        self.hb_counter = 0;
        self.next_hb = now;
        self.saturated = [false; MAX_INPUTS];
        self.sync = (0, 0);
        self.last_sync_rx = None;
        self.last_host_hb = None;
        self.overrun = false;
        self.pending.clear();
    }

    /// The node's clock jumps by `jump_s` (forward when positive), as a
    /// crystal fault or a firmware time-base bug would.
    pub fn jump_clock(&mut self, jump_s: f64) {
        self.clock = self.clock.jumped(jump_s * 1e6);
    }

    /// A frame of this node was refused by the transport.
    pub fn note_overrun(&mut self) {
        self.overrun = true;
    }

    /// Timekeeping at `now`: leaves Init, stops streaming without a host,
    /// and sends the heartbeat when due.
    pub fn tick(&mut self, now: Timestamp) {
        let since_boot = now.saturating_duration_since(self.boot).as_secs_f64();
        if self.state == DaqState::Init && since_boot >= self.init_s {
            self.state = DaqState::Idle;
        }
        if self.state == DaqState::Streaming {
            let lost = self
                .last_host_hb
                .is_none_or(|t| now.saturating_duration_since(t).as_secs_f64() > HOST_LOST_S);
            if lost {
                self.state = DaqState::Idle;
                self.block.clear();
            }
        }
        if now >= self.next_hb {
            let period = std::time::Duration::from_secs_f64(self.layout.heartbeat_period_s);
            while self.next_hb <= now {
                self.next_hb = self.next_hb + period;
            }
            match self.heartbeat_frame(now) {
                Ok(f) => self.pending.push((now, f)),
                Err(_) => self.overrun = true,
            }
            self.saturated = [false; MAX_INPUTS];
            self.hb_counter = (self.hb_counter + 1) & 0x0F;
        }
    }

    fn heartbeat_frame(&self, now: Timestamp) -> Result<Frame, ProtocolError> {
        let sync_lost = self.state == DaqState::Streaming
            && self
                .last_sync_rx
                .is_none_or(|t| now.saturating_duration_since(t).as_secs_f64() > SYNC_LOST_S);
        let rate = self.layout.sample_rate_hz.round() as u16;
        let inputs = self.layout.inputs as u8;
        // The two nodes' heartbeats are distinct generated types with the
        // same fields.
        macro_rules! beat {
            ($ty:ident) => {{
                let mut m = $ty {
                    state: self.state,
                    counter: self.hb_counter,
                    fault_overrun: self.overrun,
                    fault_sync_lost: sync_lost,
                    sample_rate_hz: rate,
                    inputs,
                    sync_seq: self.sync.0,
                    sync_rx_time_us: self.sync.1,
                    ..Default::default()
                };
                let n = m.saturated.len();
                m.saturated.copy_from_slice(&self.saturated[..n]);
                m.to_frame()
            }};
        }
        if self.target == NodeTarget::DaqSeat {
            beat!(DaqSeatHeartbeat)
        } else {
            beat!(DaqDummyHeartbeat)
        }
    }

    /// The frames produced since the last call, with their production time.
    pub fn take_frames(&mut self, out: &mut Vec<(Timestamp, Frame)>) {
        out.append(&mut self.pending);
    }
}
