//! The sled controller node: its state machine, the two-step arming, the
//! profile it flies, its own watchdog and limits, and what it reports.
//!
//! ```text
//!  Init ──self-test──► Idle ──HOST_Arm ok──► Armed ──HOST_Fire ok──► Firing ──brake phase──► Braking ──at rest──► Safe (ShotComplete)
//!                        ▲                     │ window over / StateRequest Idle                    │
//!                        └─────────────────────┘                                                    │
//!  any state ──HOST_Abort / StateRequest Safe / watchdog / setpoint deviation──► Safe (reason)      │
//!  any state ──over-travel / over-speed / bus-off──► Fault (reason)                                 │
//!  Safe, Fault ──HOST_Reset (at rest)──► Idle
//! ```
//!
//! - **Arming** goes through [`sled_protocol::arming::ArmGuard`]: the
//!   rig key's authentication code, the challenge and fire nonce the node
//!   draws from the OS random source ([`ArmEntropy`]; seeded only where a
//!   test asks) and announces in `SLED_Status.Challenge`, token, random
//!   ArmSession, arm window (the smaller of the host's and the rig's), E2E
//!   CRC, interlocks, a complete profile with the right CRC, no latched
//!   fault, the host's heartbeat saying Armed. Every refusal of an arm, fire
//!   or reset is counted in `SLED_Status.LastReject` / `RejectCount`.
//! - **Flying**: from the fire, sample `k = ⌊t / period⌋` of the uploaded
//!   profile is the demand unless a fresh `HOST_Setpoint` for (about) that
//!   sample says otherwise. A setpoint more than the tolerance away from its
//!   profile sample takes the sled safe (AccelDeviation); without setpoints
//!   for the setpoint timeout the sled flies the profile itself (and latches
//!   SetpointLost if a stream it had stopped for ten timeouts). The brake
//!   phase begins at the profile's final run of negative samples (or on a
//!   setpoint with Mode = Brake, or at the profile's end).
//! - **Safety**: in Armed, Firing and Braking, and in Idle once a host has
//!   been heard, no host heartbeat (a repeated counter counts as none) for
//!   the watchdog timeout takes the sled safe within that timeout
//!   (HeartbeatLost, FaultWatchdog). Over-travel and over-speed are checked
//!   every tick in every state. Safe and Fault close the valve and brake
//!   with the full capacity; Fault holds until a reset.
//! - **Time**: the node stamps everything with its own drifting clock, and
//!   captures that clock when a `HOST_TimeSync` arrives.
//!
//! Pure: frames in with their receive time, a control step at the tick
//! time, frames out; the plant's state is passed in.

use sled_can::Frame;
use sled_can::clock::Timestamp;
use sled_protocol::arming::{ArmChecks, ArmGuard, FireChecks};
use sled_protocol::msg::{
    AbortReason, HostSetpoint, HostState, Message, NodeTarget, ProfileState, RejectReason,
    ResetScope, SetpointMode, SledMotion, SledState, SledStatus, StateRequestKind,
};
use sled_protocol::profile::ProfileReceiver;
use sled_protocol::{CanMessage, Error as ProtocolError};

use crate::clock::NodeClock;
use crate::config::SledParams;
use crate::plant::{PlantInput, PlantState};
use crate::rng::{ArmEntropy, Rng};

/// Below this speed the sled counts as stopped, m/s.
pub const AT_REST_MPS: f64 = 1e-3;
/// At rest this long after braking: the shot is complete, s.
pub const REST_CONFIRM_S: f64 = 0.02;
/// Profile samples below −this start the brake phase, m/s².
const BRAKE_THRESHOLD_MPS2: f64 = 0.05;
/// A setpoint may be this many samples away from the sled's own index.
const INDEX_SLACK: i64 = 3;

/// The latched faults of `SLED_Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Faults {
    pub watchdog: bool,
    pub over_travel: bool,
    pub over_speed: bool,
    pub setpoint_deviation: bool,
    pub setpoint_lost: bool,
    pub profile: bool,
    pub actuator: bool,
    pub brake: bool,
    pub bus_error: bool,
    pub internal: bool,
}

impl Faults {
    pub fn any(&self) -> bool {
        *self != Faults::default()
    }

    /// Faults of the rig itself (they put the node in Fault, not Safe).
    fn rig_fault(&self) -> bool {
        self.over_travel
            || self.over_speed
            || self.actuator
            || self.brake
            || self.bus_error
            || self.internal
    }
}

/// The interlock chain, `SLED_Status` order (estop, door, hydraulic, brake,
/// home, track clear); `true` is closed (ok).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interlocks(pub [bool; 6]);

impl Default for Interlocks {
    fn default() -> Self {
        Interlocks([true; 6])
    }
}

impl Interlocks {
    pub fn closed(&self) -> bool {
        self.0.iter().all(|c| *c)
    }
}

/// A complete uploaded profile, kept while a new upload is refused as Busy.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedProfile {
    pub samples_mps2: Vec<f64>,
    pub period_s: f64,
    pub crc: u32,
    /// First sample of the brake phase (`samples.len()` if none).
    pub brake_index: usize,
}

impl LoadedProfile {
    fn new(samples: &[f64], period_us: u16, crc: u32) -> LoadedProfile {
        let mut end = samples.len();
        while end > 0 && samples[end - 1].abs() < BRAKE_THRESHOLD_MPS2 {
            end -= 1;
        }
        let mut start = end;
        while start > 0 && samples[start - 1] < -BRAKE_THRESHOLD_MPS2 {
            start -= 1;
        }
        LoadedProfile {
            samples_mps2: samples.to_vec(),
            period_s: f64::from(period_us) * 1e-6,
            crc,
            brake_index: if start < end { start } else { samples.len() },
        }
    }
}

#[derive(Debug, Clone)]
struct Shot {
    fired_at: Timestamp,
    profile: LoadedProfile,
    setpoint: Option<(Timestamp, HostSetpoint)>,
    setpoints_seen: bool,
    fallback_since: Option<Timestamp>,
    braking: bool,
    rest_since: Option<Timestamp>,
}

/// What happened, for the rig's log and the tests.
#[derive(Debug, Clone, PartialEq)]
pub enum SledEvent {
    State {
        from: SledState,
        to: SledState,
        reason: AbortReason,
    },
    Rejected {
        what: &'static str,
        why: RejectReason,
    },
    Armed {
        session: u16,
        token: u32,
    },
    Fired {
        session: u16,
    },
    Profile(ProfileState),
    SetpointFallback,
}

/// The sled controller node.
#[derive(Debug, Clone)]
pub struct SledNode {
    p: SledParams,
    clock: NodeClock,
    boot: Timestamp,
    state: SledState,
    reason: AbortReason,
    faults: Faults,
    guard: ArmGuard,
    entropy: ArmEntropy,
    receiver: ProfileReceiver,
    loaded: Option<LoadedProfile>,
    last_profile_event: Option<(ProfileState, u16)>,
    shot: Option<Shot>,
    last_reject: RejectReason,
    reject_count: u8,
    host_hb: Option<(Timestamp, u8, HostState)>,
    sync: (u8, u32),
    sync_jitter_s: f64,
    jitter: Rng,
    accel_rng: Rng,
    status_counter: u8,
    motion_seq: u16,
    next_status: Timestamp,
    next_profile_status: Timestamp,
    status_now: bool,
    /// Setpoints taken and fallback ticks of the current or last shot.
    pub setpoints_used: u64,
    pub fallback_ticks: u64,
    events: Vec<SledEvent>,
}

impl SledNode {
    pub fn new(
        p: SledParams,
        seed: u64,
        boot: Timestamp,
        clock_drift: f64,
        sync_jitter_s: f64,
    ) -> SledNode {
        let mut crng = Rng::derive(seed, "clock:sled");
        let clock = NodeClock::random(boot, clock_drift, &mut crng);
        let mut entropy = ArmEntropy::new(p.arming_seed);
        SledNode {
            guard: ArmGuard::new(p.arm_window_limit_s, p.key.clone(), &mut entropy),
            entropy,
            receiver: ProfileReceiver::new((p.profile_timeout_s * 1e6) as u64),
            p,
            clock,
            boot,
            state: SledState::Init,
            reason: AbortReason::None,
            faults: Faults::default(),
            loaded: None,
            last_profile_event: None,
            shot: None,
            last_reject: RejectReason::None,
            reject_count: 0,
            host_hb: None,
            sync: (0, 0),
            sync_jitter_s,
            jitter: Rng::derive(seed, "sync:sled"),
            accel_rng: Rng::derive(seed, "noise:sled_accel"),
            status_counter: 0,
            motion_seq: 0,
            next_status: boot,
            next_profile_status: boot,
            status_now: false,
            setpoints_used: 0,
            fallback_ticks: 0,
            events: Vec::new(),
        }
    }

    pub fn state(&self) -> SledState {
        self.state
    }

    pub fn safe_reason(&self) -> AbortReason {
        self.reason
    }

    pub fn faults(&self) -> Faults {
        self.faults
    }

    pub fn last_reject(&self) -> (RejectReason, u8) {
        (self.last_reject, self.reject_count)
    }

    pub fn session(&self) -> u16 {
        self.guard.session()
    }

    /// The value the next arm (Idle) or fire (Armed) must echo.
    pub fn challenge(&self) -> Option<u32> {
        self.guard.challenge()
    }

    pub fn clock(&self) -> &NodeClock {
        &self.clock
    }

    pub fn profile(&self) -> Option<&LoadedProfile> {
        self.loaded.as_ref()
    }

    /// When the current (or last) shot was fired.
    pub fn fired_at(&self) -> Option<Timestamp> {
        self.shot.as_ref().map(|s| s.fired_at)
    }

    /// The events since the last call.
    pub fn take_events(&mut self) -> Vec<SledEvent> {
        std::mem::take(&mut self.events)
    }

    fn node_us(&self, t: Timestamp) -> u64 {
        self.clock.micros(t)
    }

    fn set_state(&mut self, to: SledState, reason: AbortReason) {
        if self.state != to {
            self.events.push(SledEvent::State {
                from: self.state,
                to,
                reason,
            });
            self.state = to;
            self.status_now = true;
        }
    }

    fn reject(&mut self, what: &'static str, why: RejectReason) {
        self.last_reject = why;
        self.reject_count = self.reject_count.wrapping_add(1);
        self.status_now = true;
        self.events.push(SledEvent::Rejected { what, why });
    }

    /// Goes safe (or to Fault if a fault of the rig is latched), braking.
    pub fn go_safe(&mut self, reason: AbortReason) {
        self.guard.disarm(&mut self.entropy);
        let to = if self.faults.rig_fault() {
            SledState::Fault
        } else {
            SledState::Safe
        };
        if matches!(self.state, SledState::Safe | SledState::Fault) {
            // The first reason stands; a rig fault still turns Safe into Fault.
            if to == SledState::Fault && self.state == SledState::Safe {
                self.reason = reason;
                self.set_state(to, reason);
            }
            return;
        }
        self.reason = reason;
        self.set_state(to, reason);
    }

    fn moving(plant: &PlantState) -> bool {
        plant.velocity_mps.abs() > AT_REST_MPS || !plant.at_rest()
    }

    fn host_state_now(&self, now: Timestamp) -> Option<HostState> {
        self.host_hb.and_then(|(t, _, s)| {
            (now.saturating_duration_since(t).as_secs_f64() <= self.p.watchdog_s).then_some(s)
        })
    }

    /// A frame addressed to the sled (or to all), received at `rx`,
    /// handled at the tick `now`.
    pub fn on_message(
        &mut self,
        msg: &Message,
        rx: Timestamp,
        now: Timestamp,
        plant: &PlantState,
        interlocks: Interlocks,
    ) {
        match msg {
            Message::HostHeartbeat(h) => {
                // A repeated counter is a stuck sender: it does not count.
                let repeated = self.host_hb.is_some_and(|(_, c, _)| c == h.counter);
                if !repeated {
                    self.host_hb = Some((rx, h.counter, h.host_state));
                }
            }
            Message::HostTimeSync(s) => {
                let j = self.jitter.symmetric(self.sync_jitter_s * 1e6);
                let us = (self.clock.micros_f64(rx) + j).max(0.0) as u64;
                self.sync = (s.sync_seq, us as u32);
            }
            Message::HostAbort(a) => {
                let reason = if a.reason == AbortReason::None {
                    AbortReason::Operator
                } else {
                    a.reason
                };
                self.go_safe(reason);
            }
            Message::HostStateRequest(r)
                if matches!(r.target, NodeTarget::All | NodeTarget::Sled) =>
            {
                match r.request {
                    StateRequestKind::Safe => self.go_safe(AbortReason::StateRequest),
                    StateRequestKind::Idle if self.state == SledState::Armed => {
                        self.guard.disarm(&mut self.entropy);
                        self.set_state(SledState::Idle, AbortReason::None);
                    }
                    _ => {}
                }
            }
            Message::HostReset(r) => self.on_reset(r.scope, plant),
            Message::HostProfileBegin(b) => {
                let idle = self.state == SledState::Idle && !Self::moving(plant);
                let st = self.receiver.on_begin(b, self.node_us(now), idle);
                if st == ProfileState::Receiving {
                    self.loaded = None;
                }
                self.profile_changed(st);
            }
            Message::HostProfileData(d) => {
                let st = self.receiver.on_data(d, self.node_us(now));
                if st == ProfileState::Complete
                    && let Some((s, period, crc)) = self.receiver.profile()
                {
                    self.loaded = Some(LoadedProfile::new(s, period, crc));
                }
                self.profile_changed(st);
            }
            Message::HostArm(a) => {
                let checks = ArmChecks {
                    now_us: self.node_us(now),
                    idle: self.state == SledState::Idle && !Self::moving(plant),
                    interlocks_closed: interlocks.closed(),
                    fault_latched: self.faults.any(),
                    profile_crc: self.loaded.as_ref().map(|l| l.crc),
                };
                match self.guard.on_arm(a, &checks, &mut self.entropy) {
                    Ok(session) => {
                        self.events.push(SledEvent::Armed {
                            session,
                            token: a.token,
                        });
                        self.set_state(SledState::Armed, AbortReason::None);
                        self.status_now = true;
                    }
                    Err(why) => self.reject("arm", why),
                }
            }
            Message::HostFire(f) => {
                if self.state == SledState::Armed && Self::moving(plant) {
                    self.reject("fire", RejectReason::Moving);
                    return;
                }
                let checks = FireChecks {
                    now_us: self.node_us(now),
                    interlocks_closed: interlocks.closed(),
                    host_state: self.host_state_now(now),
                };
                let was_armed = self.guard.is_armed();
                match (
                    self.guard.on_fire(f, &checks, &mut self.entropy),
                    self.loaded.clone(),
                ) {
                    (Ok(grant), Some(profile)) if self.state == SledState::Armed => {
                        self.shot = Some(Shot {
                            fired_at: now,
                            profile,
                            setpoint: None,
                            setpoints_seen: false,
                            fallback_since: None,
                            braking: false,
                            rest_since: None,
                        });
                        self.setpoints_used = 0;
                        self.fallback_ticks = 0;
                        self.events.push(SledEvent::Fired {
                            session: grant.session,
                        });
                        self.set_state(SledState::Firing, AbortReason::None);
                    }
                    (Ok(_), _) => {
                        self.guard.disarm(&mut self.entropy);
                        self.reject("fire", RejectReason::NoProfile);
                    }
                    (Err(why), _) => {
                        self.reject("fire", why);
                        if was_armed && !self.guard.is_armed() && self.state == SledState::Armed {
                            // The window ran out or an interlock opened: disarmed.
                            self.set_state(SledState::Idle, AbortReason::None);
                        }
                    }
                }
            }
            Message::HostSetpoint(sp) => self.on_setpoint(sp, rx),
            _ => {}
        }
    }

    fn on_setpoint(&mut self, sp: &HostSetpoint, rx: Timestamp) {
        if !matches!(self.state, SledState::Firing | SledState::Braking) {
            return;
        }
        let tol = self.p.setpoint_tolerance_mps2;
        let Some(shot) = self.shot.as_mut() else {
            return;
        };
        let i = usize::from(sp.profile_index);
        let expected = shot.profile.samples_mps2.get(i).copied().unwrap_or(0.0);
        let deviates =
            sp.mode == SetpointMode::Track && (sp.accel_demand_mps2 - expected).abs() > tol;
        shot.setpoint = Some((rx, *sp));
        shot.setpoints_seen = true;
        if deviates {
            self.faults.setpoint_deviation = true;
            self.go_safe(AbortReason::AccelDeviation);
        }
    }

    fn on_reset(&mut self, scope: ResetScope, plant: &PlantState) {
        if Self::moving(plant) || matches!(self.state, SledState::Firing | SledState::Braking) {
            self.reject("reset", RejectReason::Moving);
            return;
        }
        if self.state == SledState::Init {
            self.reject("reset", RejectReason::NotIdle);
            return;
        }
        self.guard.disarm(&mut self.entropy);
        self.faults = Faults::default();
        self.reason = AbortReason::None;
        if scope == ResetScope::ClearAll {
            self.receiver.clear();
            self.loaded = None;
            self.profile_changed(ProfileState::Empty);
        }
        self.shot = None;
        self.set_state(SledState::Idle, AbortReason::None);
        self.status_now = true;
    }

    fn profile_changed(&mut self, st: ProfileState) {
        let next = self.receiver.status().next_segment;
        let changed = match self.last_profile_event {
            Some((s, n)) => s != st || (st == ProfileState::SequenceError && n != next),
            None => true,
        };
        if changed {
            self.last_profile_event = Some((st, next));
            self.events.push(SledEvent::Profile(st));
            // Sent with the next frames.
            self.next_profile_status = Timestamp::ZERO;
        }
    }

    /// Latches a fault of the rig and goes to Fault.
    pub fn trip(&mut self, reason: AbortReason) {
        match reason {
            AbortReason::OverTravel => self.faults.over_travel = true,
            AbortReason::OverSpeed => self.faults.over_speed = true,
            AbortReason::BusError => self.faults.bus_error = true,
            _ => self.faults.internal = true,
        }
        self.go_safe(reason);
    }

    /// The control step at the tick `now`: watchdog, arm window, limits,
    /// state changes, and what the plant gets until the next tick.
    pub fn control(
        &mut self,
        now: Timestamp,
        plant: &PlantState,
        interlocks: Interlocks,
    ) -> PlantInput {
        let since_boot = now.saturating_duration_since(self.boot).as_secs_f64();
        if self.state == SledState::Init && since_boot >= self.p.init_s {
            self.set_state(SledState::Idle, AbortReason::None);
        }
        self.receiver.tick(self.node_us(now));
        let pst = self.receiver.state();
        if self.last_profile_event.is_some_and(|(s, _)| s != pst) {
            self.profile_changed(pst);
        }
        // Limits, in every state.
        if plant.position_m > self.p.over_travel_m && !self.faults.over_travel {
            self.trip(AbortReason::OverTravel);
        }
        if plant.velocity_mps.abs() > self.p.over_speed_mps && !self.faults.over_speed {
            self.trip(AbortReason::OverSpeed);
        }
        // The watchdog: in Armed, Firing and Braking always; in Idle from
        // the first host heartbeat on (a host that dies leaves the sled
        // safe, not idle and armable by whoever speaks next). It trips at
        // the last tick before the timeout would pass, so the sled is safe
        // no later than the timeout after the last heartbeat.
        let active = matches!(
            self.state,
            SledState::Armed | SledState::Firing | SledState::Braking
        );
        let watched = active || (self.state == SledState::Idle && self.host_hb.is_some());
        if watched {
            let silent = self.host_hb.is_none_or(|(t, _, _)| {
                now.saturating_duration_since(t).as_secs_f64() + self.p.tick_s
                    > self.p.watchdog_s + 1e-9
            });
            if silent {
                self.faults.watchdog = true;
                self.go_safe(AbortReason::HeartbeatLost);
            } else if active && !interlocks.closed() {
                self.go_safe(AbortReason::InterlockOpen);
            }
        }
        if self.state == SledState::Armed && self.guard.tick(self.node_us(now), &mut self.entropy) {
            self.set_state(SledState::Idle, AbortReason::None);
        }
        let full_brake = PlantInput {
            valve_cmd: 0.0,
            brake_demand_n: f64::INFINITY,
        };
        match self.state {
            SledState::Init | SledState::Idle | SledState::Armed => PlantInput::default(),
            SledState::Safe | SledState::Fault => full_brake,
            SledState::Firing | SledState::Braking => self.fly(now, plant),
        }
    }

    fn fly(&mut self, now: Timestamp, plant: &PlantState) -> PlantInput {
        let p = self.p.clone();
        let moving = Self::moving(plant);
        let Some(shot) = self.shot.as_mut() else {
            return PlantInput::default();
        };
        let t = now.saturating_duration_since(shot.fired_at).as_secs_f64();
        let k = (t / shot.profile.period_s + 1e-9).floor() as usize;
        let len = shot.profile.samples_mps2.len();
        let fresh = shot.setpoint.filter(|(rx, sp)| {
            now.saturating_duration_since(*rx).as_secs_f64() <= p.setpoint_timeout_s
                && (i64::from(sp.profile_index) - k as i64).abs() <= INDEX_SLACK
        });
        let mut lost_now = false;
        let (demand, mode) = match fresh {
            Some((_, sp)) => {
                shot.fallback_since = None;
                self.setpoints_used += 1;
                (sp.accel_demand_mps2, sp.mode)
            }
            None => {
                self.fallback_ticks += 1;
                let since = *shot.fallback_since.get_or_insert(now);
                lost_now = shot.setpoints_seen
                    && now.saturating_duration_since(since).as_secs_f64()
                        > 10.0 * p.setpoint_timeout_s;
                let mode = if k >= shot.profile.brake_index {
                    SetpointMode::Brake
                } else {
                    SetpointMode::Track
                };
                (
                    shot.profile.samples_mps2.get(k).copied().unwrap_or(0.0),
                    mode,
                )
            }
        };
        if !shot.braking
            && (mode == SetpointMode::Brake || k >= shot.profile.brake_index || k >= len)
        {
            shot.braking = true;
        }
        let full = PlantInput {
            valve_cmd: 0.0,
            brake_demand_n: f64::INFINITY,
        };
        let (input, next) = if shot.braking {
            // The profile's (or the host's) deceleration while it asks for
            // one; after it (the profile's trailing hold, a Brake setpoint
            // with no demand) the rig's braking deceleration: a sled still
            // moving then must still be stopped.
            let decel = if k < len && demand < -BRAKE_THRESHOLD_MPS2 {
                -demand
            } else {
                p.braking_decel_mps2
            };
            if moving {
                shot.rest_since = None;
                let input = PlantInput {
                    valve_cmd: 0.0,
                    brake_demand_n: p.nominal_mass_kg * decel,
                };
                (input, Some(SledState::Braking))
            } else {
                // At rest the brake holds with everything it has.
                let since = *shot.rest_since.get_or_insert(now);
                let done = now.saturating_duration_since(since).as_secs_f64() >= REST_CONFIRM_S
                    || k >= len;
                (
                    full,
                    Some(if done {
                        SledState::Safe
                    } else {
                        SledState::Braking
                    }),
                )
            }
        } else {
            let accel = if mode == SetpointMode::Hold {
                0.0
            } else {
                demand
            };
            let input = PlantInput {
                valve_cmd: (accel * p.nominal_mass_kg / p.max_thrust_n).clamp(0.0, 1.0),
                brake_demand_n: 0.0,
            };
            (input, None)
        };
        if lost_now && !self.faults.setpoint_lost {
            self.faults.setpoint_lost = true;
            self.events.push(SledEvent::SetpointFallback);
            self.status_now = true;
        }
        match next {
            Some(SledState::Safe) => {
                self.reason = AbortReason::ShotComplete;
                self.set_state(SledState::Safe, AbortReason::ShotComplete);
            }
            Some(s) => self.set_state(s, AbortReason::None),
            None => {}
        }
        input
    }

    /// The node's frames due at `now`: `SLED_Motion` every tick, `SLED_Status`
    /// every status period (20 ms in the DBC) and at once on a change, `SLED_ProfileStatus` every
    /// 100 ms and at once on a change.
    pub fn frames(
        &mut self,
        now: Timestamp,
        plant: &PlantState,
        interlocks: Interlocks,
        out: &mut Vec<Frame>,
    ) -> Result<(), ProtocolError> {
        let accel = plant.accel_mps2 + self.accel_rng.normal() * self.p.accel_noise_mps2;
        let motion = SledMotion {
            seq: self.motion_seq,
            node_time_us: self.node_us(now) as u32,
            accel_mps2: accel.clamp(-655.36, 655.34),
            velocity_mps: plant.velocity_mps.clamp(-32.768, 32.767),
            position_m: plant.position_m.clamp(-2147.0, 2147.0),
            valve_pos_pct: (plant.spool() * 100.0).clamp(-327.68, 327.67),
        };
        self.motion_seq = self.motion_seq.wrapping_add(1);
        out.push(motion.to_frame()?);
        if now >= self.next_status || self.status_now {
            out.push(self.status(now, interlocks).to_frame()?);
            self.status_counter = (self.status_counter + 1) & 0x0F;
            self.status_now = false;
            if now >= self.next_status {
                let period = std::time::Duration::from_secs_f64(self.p.status_period_s);
                while self.next_status <= now {
                    self.next_status = self.next_status + period;
                }
            }
        }
        if now >= self.next_profile_status {
            let st = self.receiver.status();
            out.push(st.to_frame()?);
            let period = std::time::Duration::from_millis(100);
            self.next_profile_status = now + period;
        }
        Ok(())
    }

    /// The status as it would be sent now.
    pub fn status(&self, now: Timestamp, ilk: Interlocks) -> SledStatus {
        let f = &self.faults;
        let remaining = self.guard.remaining_s(self.node_us(now)).min(63.75);
        SledStatus {
            state: self.state,
            counter: self.status_counter,
            ilk_estop: ilk.0[0],
            ilk_door: ilk.0[1],
            ilk_hydraulic: ilk.0[2],
            ilk_brake: ilk.0[3],
            ilk_home: ilk.0[4],
            ilk_track_clear: ilk.0[5],
            profile_loaded: self.loaded.is_some(),
            fault_watchdog: f.watchdog,
            fault_over_travel: f.over_travel,
            fault_over_speed: f.over_speed,
            fault_setpoint_deviation: f.setpoint_deviation,
            fault_setpoint_lost: f.setpoint_lost,
            fault_profile: f.profile,
            fault_actuator: f.actuator,
            fault_brake: f.brake,
            fault_bus_error: f.bus_error,
            fault_internal: f.internal,
            safe_reason: if matches!(self.state, SledState::Safe | SledState::Fault) {
                self.reason
            } else {
                AbortReason::None
            },
            last_reject: self.last_reject,
            reject_count: self.reject_count,
            arm_session: self.guard.session(),
            // The wire has 0.25 s steps; never show more time than is left.
            arm_remaining_s: (remaining * 4.0).floor() / 4.0,
            sync_seq: self.sync.0,
            sync_rx_time_us: self.sync.1,
            challenge: self.guard.challenge().unwrap_or(0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_brake_phase_is_the_final_run_of_negative_samples() {
        let mut s = vec![0.0; 10];
        s.extend([
            10.0, 50.0, -0.5, 30.0, 0.0, 0.0, -20.0, -80.0, -20.0, 0.0, 0.0,
        ]);
        let p = LoadedProfile::new(&s, 1000, 0);
        assert_eq!(p.brake_index, 16);
        let none = LoadedProfile::new(&[0.0, 5.0, 5.0, 0.0], 1000, 0);
        assert_eq!(none.brake_index, 4);
        assert!((p.period_s - 1e-3).abs() < 1e-15);
    }
}
