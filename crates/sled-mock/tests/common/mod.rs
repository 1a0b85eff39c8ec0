//! A rig and a host on a simulated wire, on one simulated clock: the rig
//! ticks at whole milliseconds, the host half a millisecond later; a frame
//! takes 100 µs from sender to receiver.
#![allow(clippy::unwrap_used, dead_code)] // test helpers: a failed unwrap is a failed test

use std::time::Duration;

use sled_can::clock::Timestamp;
use sled_can::{Frame, Received, TimestampSource};
use sled_config::mock::FaultSpec;
use sled_mock::driver::ShotDriver;
use sled_mock::{MockConfig, Overrides, Rig};

pub const T0: Timestamp = Timestamp::from_nanos(5_000_000_000);

pub fn rig_config() -> sled_config::RigConfig {
    sled_config::builtin::mock_rig().unwrap()
}

pub fn config_with(faults: &[&str], seed: u64) -> MockConfig {
    let rig = rig_config();
    let faults = faults
        .iter()
        .map(|t| FaultSpec::parse_for(t, &rig).unwrap())
        .collect();
    MockConfig::resolve(
        &rig,
        std::path::Path::new("."),
        &Overrides {
            seed: Some(seed),
            faults,
            ..Overrides::default()
        },
    )
    .unwrap()
}

/// The command profile of a pulse on the mock rig (control rate samples).
pub fn profile_of(pulse: &str) -> Vec<f64> {
    let cat = sled_config::builtin::catalog().unwrap();
    let p = cat.resolve(pulse).unwrap();
    let rig = rig_config();
    let prof = sled_pulse::profile(&p.shape, &rig.rig_limits()).unwrap();
    assert!(prof.feasible);
    prof.trajectory.accel_mps2
}

fn received(frame: Frame, t: Timestamp) -> Received {
    Received {
        frame,
        timestamp: t,
        source: TimestampSource::Bus,
        own: false,
        bus_seq: None,
    }
}

pub struct Sim {
    pub rig: Rig,
    pub now: Timestamp,
    to_rig: Vec<Received>,
    to_host: Vec<Received>,
    /// Every frame the rig sent, with when.
    pub rig_frames: Vec<(Timestamp, Frame)>,
}

impl Sim {
    pub fn new(cfg: MockConfig) -> Sim {
        Sim {
            rig: Rig::new(cfg, T0).unwrap(),
            now: T0,
            to_rig: Vec::new(),
            to_host: Vec::new(),
            rig_frames: Vec::new(),
        }
    }

    /// One millisecond: the rig's tick, then the host's.
    pub fn step(&mut self, host: &mut dyn FnMut(Timestamp, &[Received]) -> Vec<Frame>) {
        let t = self.now + Duration::from_millis(1);
        let inbox = std::mem::take(&mut self.to_rig);
        let frames = self.rig.tick(t, &inbox).to_vec();
        let at = t + Duration::from_micros(100);
        for f in frames {
            self.rig_frames.push((at, f));
            self.to_host.push(received(f, at));
        }
        let th = t + Duration::from_micros(500);
        let rx = std::mem::take(&mut self.to_host);
        for f in host(th, &rx) {
            self.to_rig
                .push(received(f, th + Duration::from_micros(100)));
        }
        self.now = t;
    }

    pub fn run_ms(&mut self, ms: u64, host: &mut dyn FnMut(Timestamp, &[Received]) -> Vec<Frame>) {
        for _ in 0..ms {
            self.step(host);
        }
    }

    /// Runs a shot driver until it is done (or `max_ms`).
    pub fn run_shot(&mut self, d: &mut ShotDriver, max_ms: u64) {
        for _ in 0..max_ms {
            self.step(&mut |t, rx| d.step(t, rx).unwrap());
            if matches!(
                d.phase,
                sled_mock::driver::Phase::Done | sled_mock::driver::Phase::Failed
            ) {
                return;
            }
        }
    }

    pub fn secs_since_start(&self) -> f64 {
        self.now.saturating_duration_since(T0).as_secs_f64()
    }
}

/// A hand-driven host: heartbeats every 10 ms (while `heartbeat`), one
/// queued frame per millisecond, and everything the sled reports.
pub struct ScriptHost {
    pub host: sled_mock::driver::Host,
    pub state: sled_protocol::msg::HostState,
    pub heartbeat: bool,
    /// Send the same heartbeat counter every time (a stuck sender).
    pub stuck_counter: bool,
    queue: std::collections::VecDeque<Frame>,
    next_hb: Timestamp,
    stuck_frame: Option<Frame>,
    /// When the rig received the last heartbeat (the Sim's wire delay added).
    pub last_hb_rx: Option<Timestamp>,
    pub status: Option<sled_protocol::msg::SledStatus>,
    pub profile_state: Option<sled_protocol::msg::ProfileState>,
}

impl Default for ScriptHost {
    fn default() -> Self {
        ScriptHost {
            host: sled_mock::driver::Host::default(),
            state: sled_protocol::msg::HostState::Idle,
            heartbeat: true,
            stuck_counter: false,
            queue: Default::default(),
            next_hb: Timestamp::ZERO,
            stuck_frame: None,
            last_hb_rx: None,
            status: None,
            profile_state: None,
        }
    }
}

impl ScriptHost {
    pub fn send(&mut self, f: Frame) {
        self.queue.push_back(f);
    }

    /// Queues a profile upload (begin and every segment).
    pub fn upload(&mut self, upload: &sled_protocol::profile::ProfileUpload) {
        use sled_protocol::CanMessage;
        self.send(upload.begin().to_frame().unwrap());
        for s in upload.segments() {
            self.send(s.to_frame().unwrap());
        }
    }

    pub fn step(&mut self, now: Timestamp, rx: &[Received]) -> Vec<Frame> {
        use sled_protocol::msg::Message;
        for r in rx {
            match Message::decode(&r.frame) {
                Ok(Message::SledStatus(s)) => self.status = Some(s),
                Ok(Message::SledProfileStatus(p)) => self.profile_state = Some(p.status),
                _ => {}
            }
        }
        let mut out = Vec::new();
        if let Some(f) = self.queue.pop_front() {
            out.push(f);
        }
        if self.heartbeat && now >= self.next_hb {
            let f = match self.stuck_frame {
                Some(f) if self.stuck_counter => f,
                _ => {
                    let f = self.host.heartbeat(self.state).unwrap();
                    self.stuck_frame = Some(f);
                    f
                }
            };
            out.push(f);
            self.last_hb_rx = Some(now + Duration::from_micros(100));
            self.next_hb = now + Duration::from_millis(10);
        }
        out
    }
}

impl Sim {
    /// Runs a scripted host for `ms` milliseconds.
    pub fn run_host(&mut self, h: &mut ScriptHost, ms: u64) {
        for _ in 0..ms {
            self.step(&mut |t, rx| h.step(t, rx));
        }
    }

    /// Runs until `until` holds for the host (checked after each ms), at most `max_ms`.
    pub fn run_host_until(
        &mut self,
        h: &mut ScriptHost,
        max_ms: u64,
        until: impl Fn(&ScriptHost) -> bool,
    ) -> bool {
        for _ in 0..max_ms {
            self.step(&mut |t, rx| h.step(t, rx));
            if until(h) {
                return true;
            }
        }
        false
    }

    /// The rig's frames of message `M` decoded, with when the host got them.
    pub fn frames_of<M: sled_protocol::CanMessage>(&self) -> Vec<(Timestamp, M)> {
        self.rig_frames
            .iter()
            .filter(|(_, f)| f.id() == M::ID)
            .filter_map(|(t, f)| M::from_frame(f).ok().map(|m| (*t, m)))
            .collect()
    }
}
