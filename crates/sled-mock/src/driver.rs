//! A minimal host, for the mock rig's own tests (the real host is
//! `sled-host`): feedforward only, no recording.
//!
//! [`Host`] builds the host's frames (heartbeat with its rolling counter,
//! time sync, profile upload, arm and fire echoing the sled's challenge,
//! signed with the rig key and sealed with their E2E CRC,
//! setpoints, abort, reset, state requests). [`ShotDriver`] is a step engine
//! that flies one shot through the protocol: it waits for the sled's Idle,
//! uploads the profile, starts the DAQ nodes streaming, arms with the test
//! token, says Armed in its heartbeat, fires with the announced ArmSession,
//! streams the profile as setpoints (feedforward only, no feedback), and
//! records what the sled reports until it is Safe.

use sled_can::clock::Timestamp;
use sled_can::{Frame, Received};
use sled_protocol::CanMessage;
use sled_protocol::integrity::test_token;
use sled_protocol::msg::{
    AbortReason, HostAbort, HostArm, HostFire, HostHeartbeat, HostReset, HostSetpoint, HostState,
    HostStateRequest, HostTimeSync, Message, NodeTarget, PROTOCOL_VERSION, ProfileState,
    ResetScope, SetpointMode, SledMotion, SledState, SledStatus, StateRequestKind,
};
use sled_protocol::profile::ProfileUpload;
use sled_protocol::secoc::RigKey;

use crate::Error;

/// The host's frames, with their counters.
#[derive(Debug, Clone)]
pub struct Host {
    /// The key arm and fire are signed with (the public test key by
    /// default: this host drives the mock rig on the virtual bus).
    pub key: RigKey,
    hb_counter: u8,
    sync_seq: u8,
    abort_counter: u8,
    reset_counter: u8,
    sp_seq: u16,
}

impl Default for Host {
    fn default() -> Self {
        Host {
            key: RigKey::TEST,
            hb_counter: 0,
            sync_seq: 0,
            abort_counter: 0,
            reset_counter: 0,
            sp_seq: 0,
        }
    }
}

impl Host {
    pub fn heartbeat(&mut self, state: HostState) -> Result<Frame, Error> {
        let f = HostHeartbeat {
            counter: self.hb_counter,
            host_state: state,
            protocol_version: PROTOCOL_VERSION,
        }
        .to_frame()?;
        self.hb_counter = self.hb_counter.wrapping_add(1);
        Ok(f)
    }

    pub fn time_sync(&mut self, prev_host_us: u64) -> Result<Frame, Error> {
        let f = HostTimeSync {
            sync_seq: self.sync_seq,
            prev_sync_host_time_us: prev_host_us,
        }
        .to_frame()?;
        self.sync_seq = self.sync_seq.wrapping_add(1);
        Ok(f)
    }

    /// An arm echoing `challenge` (`SLED_Status.Challenge` in Idle).
    pub fn arm(
        &self,
        token: u32,
        profile_crc: u32,
        window_s: u8,
        challenge: u32,
    ) -> Result<Frame, Error> {
        Ok(HostArm::signed(&self.key, token, profile_crc, window_s, challenge)?.to_frame()?)
    }

    /// A fire echoing the session and nonce (`SLED_Status.Challenge` in
    /// Armed) the sled announced when it armed.
    pub fn fire(&self, token: u32, session: u16, nonce: u32) -> Result<Frame, Error> {
        Ok(HostFire::signed(&self.key, token, session, nonce)?.to_frame()?)
    }

    pub fn setpoint(
        &mut self,
        index: u16,
        accel_mps2: f64,
        mode: SetpointMode,
    ) -> Result<Frame, Error> {
        let f = HostSetpoint {
            seq: self.sp_seq,
            profile_index: index,
            accel_demand_mps2: accel_mps2.clamp(-655.36, 655.34),
            mode,
        }
        .to_frame()?;
        self.sp_seq = self.sp_seq.wrapping_add(1);
        Ok(f)
    }

    pub fn abort(&mut self, reason: AbortReason) -> Result<Frame, Error> {
        let f = HostAbort {
            reason,
            counter: self.abort_counter,
        }
        .to_frame()?;
        self.abort_counter = self.abort_counter.wrapping_add(1);
        Ok(f)
    }

    pub fn reset(&mut self, scope: ResetScope) -> Result<Frame, Error> {
        let f = HostReset {
            scope,
            counter: self.reset_counter,
        }
        .to_frame()?;
        self.reset_counter = self.reset_counter.wrapping_add(1);
        Ok(f)
    }

    pub fn state_request(target: NodeTarget, request: StateRequestKind) -> Result<Frame, Error> {
        Ok(HostStateRequest { target, request }.to_frame()?)
    }
}

/// Where a [`ShotDriver`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    WaitIdle,
    Uploading { next: usize },
    WaitProfile,
    WaitArmed,
    SayArmed { since_ms: u64 },
    Firing,
    Done,
    Failed,
}

/// One shot through the protocol.
#[derive(Debug, Clone)]
pub struct ShotDriver {
    pub host: Host,
    upload: ProfileUpload,
    pub token: u32,
    pub window_s: u8,
    pub phase: Phase,
    host_state: HostState,
    next_hb: Timestamp,
    next_sync: Timestamp,
    ms: u64,
    rejects_at_arm: u8,
    fired_at: Option<Timestamp>,
    /// Send heartbeats (false: the host has gone silent).
    pub heartbeat: bool,
    /// Stream setpoints while the sled flies (false: the sled flies its profile).
    pub stream_setpoints: bool,
    /// The newest status, profile status, and every motion frame with its
    /// receive time.
    pub status: Option<SledStatus>,
    pub profile_state: Option<ProfileState>,
    pub motion: Vec<(Timestamp, SledMotion)>,
    /// Sample blocks received per DAQ node (seat, dummy).
    pub sample_blocks: [u64; 2],
    pub daq_heartbeats: [u64; 2],
    pub why_failed: Option<String>,
}

impl ShotDriver {
    /// A shot flying `accel_mps2` (one sample per `period_us`) for the test
    /// definition `test_bytes`.
    pub fn new(accel_mps2: &[f64], period_us: u16, test_bytes: &[u8]) -> Result<ShotDriver, Error> {
        let upload = ProfileUpload::new(accel_mps2, period_us)?;
        Ok(ShotDriver {
            token: test_token(test_bytes, upload.crc()),
            upload,
            host: Host::default(),
            window_s: 30,
            phase: Phase::WaitIdle,
            host_state: HostState::Idle,
            next_hb: Timestamp::ZERO,
            next_sync: Timestamp::ZERO,
            ms: 0,
            rejects_at_arm: 0,
            fired_at: None,
            heartbeat: true,
            stream_setpoints: true,
            status: None,
            profile_state: None,
            motion: Vec::new(),
            sample_blocks: [0; 2],
            daq_heartbeats: [0; 2],
            why_failed: None,
        })
    }

    /// The profile as the sled holds it.
    pub fn profile(&self) -> &[f64] {
        self.upload.quantized_mps2()
    }

    pub fn profile_crc(&self) -> u32 {
        self.upload.crc()
    }

    /// When the fire was sent.
    pub fn fired_at(&self) -> Option<Timestamp> {
        self.fired_at
    }

    fn fail(&mut self, why: String) {
        self.why_failed = Some(why);
        self.phase = Phase::Failed;
    }

    /// One host tick (every millisecond) at `now` with the frames received
    /// since the last one; returns the frames to send.
    pub fn step(&mut self, now: Timestamp, rx: &[Received]) -> Result<Vec<Frame>, Error> {
        self.ms += 1;
        for r in rx {
            match Message::decode(&r.frame) {
                Ok(Message::SledStatus(s)) => self.status = Some(s),
                Ok(Message::SledProfileStatus(p)) => self.profile_state = Some(p.status),
                Ok(Message::SledMotion(m)) => self.motion.push((r.timestamp, m)),
                Ok(Message::DaqSeatSamples(_)) => self.sample_blocks[0] += 1,
                Ok(Message::DaqDummySamples(_)) => self.sample_blocks[1] += 1,
                Ok(Message::DaqSeatHeartbeat(_)) => self.daq_heartbeats[0] += 1,
                Ok(Message::DaqDummyHeartbeat(_)) => self.daq_heartbeats[1] += 1,
                _ => {}
            }
        }
        let mut out = Vec::new();
        let state = self.status.map(|s| s.state);
        match self.phase {
            Phase::WaitIdle => {
                if state == Some(SledState::Idle) {
                    self.phase = Phase::Uploading { next: usize::MAX };
                }
            }
            Phase::Uploading { next } => {
                if next == usize::MAX {
                    out.push(self.upload.begin().to_frame()?);
                    self.phase = Phase::Uploading { next: 0 };
                } else if let Some(seg) = self.upload.segments().get(next) {
                    out.push(seg.to_frame()?);
                    self.phase = Phase::Uploading { next: next + 1 };
                } else {
                    self.phase = Phase::WaitProfile;
                }
            }
            Phase::WaitProfile => match self.profile_state {
                Some(ProfileState::Complete) if self.status.is_some_and(|s| s.profile_loaded) => {
                    out.push(Host::state_request(
                        NodeTarget::All,
                        StateRequestKind::Stream,
                    )?);
                    let challenge = self.status.map_or(0, |s| s.challenge);
                    out.push(self.host.arm(
                        self.token,
                        self.upload.crc(),
                        self.window_s,
                        challenge,
                    )?);
                    self.rejects_at_arm = self.status.map_or(0, |s| s.reject_count);
                    self.phase = Phase::WaitArmed;
                }
                Some(ProfileState::CrcMismatch | ProfileState::Timeout | ProfileState::TooLong) => {
                    self.fail(format!("profile upload failed: {:?}", self.profile_state));
                }
                _ => {}
            },
            Phase::WaitArmed => match state {
                Some(SledState::Armed) => {
                    self.host_state = HostState::Armed;
                    self.phase = Phase::SayArmed { since_ms: self.ms };
                }
                Some(SledState::Idle)
                    if self.status.map(|s| s.reject_count) != Some(self.rejects_at_arm) =>
                {
                    let why = self.status.map(|s| s.last_reject);
                    self.fail(format!("arm refused: {why:?}"));
                }
                _ => {}
            },
            Phase::SayArmed { since_ms } => {
                // Fire once a heartbeat saying Armed has gone out.
                if self.ms >= since_ms + 12 {
                    let (session, nonce) =
                        self.status.map_or((0, 0), |s| (s.arm_session, s.challenge));
                    out.push(self.host.fire(self.token, session, nonce)?);
                    self.fired_at = Some(now);
                    self.host_state = HostState::Firing;
                    self.phase = Phase::Firing;
                }
            }
            Phase::Firing => {
                if matches!(state, Some(SledState::Safe | SledState::Fault)) {
                    self.host_state = HostState::Safe;
                    self.phase = Phase::Done;
                } else if self.stream_setpoints
                    && let Some(t0) = self.fired_at
                {
                    let period = 1e-3;
                    let k =
                        (now.saturating_duration_since(t0).as_secs_f64() / period).round() as usize;
                    let p = self.upload.quantized_mps2();
                    let a = p.get(k).copied().unwrap_or(0.0);
                    let mode = if k >= p.len() {
                        SetpointMode::Brake
                    } else {
                        SetpointMode::Track
                    };
                    out.push(self.host.setpoint(k.min(65535) as u16, a, mode)?);
                }
            }
            Phase::Done | Phase::Failed => {}
        }
        if self.heartbeat && now >= self.next_hb {
            out.push(self.host.heartbeat(self.host_state)?);
            self.next_hb = now + std::time::Duration::from_millis(10);
        }
        if self.heartbeat && now >= self.next_sync {
            out.push(self.host.time_sync(now.as_micros())?);
            self.next_sync = now + std::time::Duration::from_millis(100);
        }
        Ok(out)
    }
}
