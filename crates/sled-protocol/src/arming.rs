//! The sled node's arming guard: a pure step engine deciding whether
//! `HOST_Arm` and `HOST_Fire` are accepted, so that the mock rig (and the
//! firmware it stands for) applies one tested rule.
//!
//! Why no recorded, replayed or forged frame can arm or fire:
//! - **Challenge** (freshness): the node announces a 32-bit challenge in
//!   `SLED_Status.Challenge`, drawn from its random source ([`Entropy`]: the
//!   OS's in the mock rig and the firmware) at boot and again after every
//!   use. `HOST_Arm.Challenge` must echo the one announced now; an accepted
//!   arm draws a new one, the fire nonce, that `HOST_Fire.FireNonce` must
//!   echo. A frame recorded at any earlier arming or boot carries a value
//!   the node no longer holds. An arm or fire with the right code and
//!   value uses the value up even when refused for another reason, so not
//!   even a refused frame of this boot can be played again later.
//! - **Authentication**: both frames carry a truncated HMAC under the rig
//!   key over the id, the payload and the echoed value
//!   ([`crate::secoc`]); without the key no program can make a frame for
//!   the value announced now.
//! - **Session**: every accepted arm draws a new random `ArmSession`;
//!   `HOST_Fire.ArmSession` must echo it.
//! - **Token**: `HOST_Fire.Token` must equal the token of the accepted
//!   `HOST_Arm`; the token binds the test definition to the profile CRC.
//! - **Window**: the arming expires after its window (the smaller of the
//!   host's `ArmWindow_s` and the node's own limit), measured on the node's
//!   clock; a Fire delayed past it is refused and the sled disarms.
//! - **Once**: an accepted Fire consumes the arming; a repeat is refused.
//! - **E2E CRC** on both frames, the interlocks at fire time, and the host's
//!   last heartbeat saying `Armed`.

use crate::msg::{HostArm, HostFire, HostState, RejectReason};
use crate::secoc::RigKey;

/// The node's source of fresh random values (challenges, sessions).
pub trait Entropy {
    /// 64 fresh random bits, or `None` when the source failed: then the
    /// node holds no challenge and nothing arms (it fails closed).
    fn draw(&mut self) -> Option<u64>;
}

/// What the node knows when an arm command arrives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmChecks {
    pub now_us: u64,
    /// Sled at rest in Idle (not armed, not firing, not safe/faulted).
    pub idle: bool,
    pub interlocks_closed: bool,
    pub fault_latched: bool,
    /// CRC of the complete loaded profile, if there is one.
    pub profile_crc: Option<u32>,
}

/// What the node knows when a fire command arrives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FireChecks {
    pub now_us: u64,
    pub interlocks_closed: bool,
    /// Host state in its most recent heartbeat (`None`: none seen recently).
    pub host_state: Option<HostState>,
}

/// An accepted fire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FireGrant {
    pub token: u32,
    pub session: u16,
    pub profile_crc: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Armed {
    No,
    Yes {
        token: u32,
        profile_crc: u32,
        deadline_us: u64,
    },
}

/// The guard. Time is the node's clock in microseconds, passed in; fresh
/// values come from the [`Entropy`] passed in.
#[derive(Debug, Clone)]
pub struct ArmGuard {
    max_window_s: u8,
    key: RigKey,
    armed: Armed,
    session: u16,
    challenge: Option<u32>,
    last_reject: RejectReason,
    reject_count: u8,
}

/// A non-zero 32-bit value from a draw (0 means "none" on the wire).
fn nonce(v: u64) -> u32 {
    match (v as u32, (v >> 32) as u32) {
        (0, 0) => 1,
        (0, hi) => hi,
        (lo, _) => lo,
    }
}

impl ArmGuard {
    /// `max_window_s`: the node's own limit on the arm window (the rig's
    /// configured window, default 30 s). `key`: the rig key HOST_Arm and
    /// HOST_Fire are signed with. The first session and challenge are
    /// drawn from `entropy` now.
    pub fn new(max_window_s: u8, key: RigKey, entropy: &mut dyn Entropy) -> Self {
        let mut g = Self {
            max_window_s: max_window_s.max(1),
            key,
            armed: Armed::No,
            session: 0,
            challenge: None,
            last_reject: RejectReason::None,
            reject_count: 0,
        };
        g.session = entropy.draw().map_or(0, |v| v as u16);
        g.renew(entropy);
        g
    }

    fn renew(&mut self, entropy: &mut dyn Entropy) {
        self.challenge = entropy.draw().map(nonce);
    }

    fn reject<T>(&mut self, why: RejectReason) -> Result<T, RejectReason> {
        self.last_reject = why;
        self.reject_count = self.reject_count.wrapping_add(1);
        Err(why)
    }

    /// Handles `HOST_Arm`; on success returns the new session number (and
    /// [`Self::challenge`] is the nonce the fire must echo).
    pub fn on_arm(
        &mut self,
        arm: &HostArm,
        c: &ArmChecks,
        entropy: &mut dyn Entropy,
    ) -> Result<u16, RejectReason> {
        if !arm.e2e_ok() {
            return self.reject(RejectReason::BadE2e);
        }
        if !arm.mac_ok(&self.key) {
            return self.reject(RejectReason::BadMac);
        }
        if self.challenge != Some(arm.challenge) || self.is_armed() {
            // While armed the announced value is the fire nonce: an arm
            // echoing it is not an answer to an arm challenge.
            return self.reject(if self.is_armed() {
                RejectReason::NotIdle
            } else {
                RejectReason::BadChallenge
            });
        }
        // A genuine answer to this challenge: used up, whatever follows.
        self.renew(entropy);
        if c.fault_latched {
            return self.reject(RejectReason::FaultLatched);
        }
        if !c.idle {
            return self.reject(RejectReason::NotIdle);
        }
        if !c.interlocks_closed {
            return self.reject(RejectReason::InterlockOpen);
        }
        let Some(loaded) = c.profile_crc else {
            return self.reject(RejectReason::NoProfile);
        };
        if loaded != arm.profile_crc {
            return self.reject(RejectReason::ProfileMismatch);
        }
        if arm.arm_window_s == 0 || arm.arm_window_s > 60 {
            return self.reject(RejectReason::BadWindow);
        }
        if self.challenge.is_none() {
            // No fresh nonce for the fire: do not arm.
            return self.reject(RejectReason::BadChallenge);
        }
        let window_s = arm.arm_window_s.min(self.max_window_s);
        let drawn = entropy.draw().map(|v| v as u16);
        let Some(mut session) = drawn else {
            return self.reject(RejectReason::BadChallenge);
        };
        if session == self.session {
            session = session.wrapping_add(1);
        }
        self.session = session;
        self.armed = Armed::Yes {
            token: arm.token,
            profile_crc: arm.profile_crc,
            deadline_us: c.now_us + u64::from(window_s) * 1_000_000,
        };
        Ok(self.session)
    }

    /// Handles `HOST_Fire`. An accepted fire disarms (one shot per arming);
    /// a fire after the window expired disarms too.
    pub fn on_fire(
        &mut self,
        fire: &HostFire,
        c: &FireChecks,
        entropy: &mut dyn Entropy,
    ) -> Result<FireGrant, RejectReason> {
        if !fire.e2e_ok() {
            return self.reject(RejectReason::BadE2e);
        }
        if !fire.mac_ok(&self.key) {
            return self.reject(RejectReason::BadMac);
        }
        let Armed::Yes {
            token,
            profile_crc,
            deadline_us,
        } = self.armed
        else {
            return self.reject(RejectReason::NotArmed);
        };
        if c.now_us >= deadline_us {
            self.disarm(entropy);
            return self.reject(RejectReason::ArmExpired);
        }
        if self.challenge != Some(fire.fire_nonce) {
            return self.reject(RejectReason::BadChallenge);
        }
        // A genuine answer to this nonce: used up, whatever follows.
        self.renew(entropy);
        if fire.arm_session != self.session {
            return self.reject(RejectReason::BadSession);
        }
        if fire.token != token {
            return self.reject(RejectReason::BadToken);
        }
        if c.host_state != Some(HostState::Armed) {
            return self.reject(RejectReason::HostNotArmed);
        }
        if !c.interlocks_closed {
            self.armed = Armed::No;
            return self.reject(RejectReason::InterlockOpen);
        }
        self.armed = Armed::No;
        Ok(FireGrant {
            token,
            session: self.session,
            profile_crc,
        })
    }

    /// Advances time; returns true when the arming expires at this step.
    pub fn tick(&mut self, now_us: u64, entropy: &mut dyn Entropy) -> bool {
        if let Armed::Yes { deadline_us, .. } = self.armed
            && now_us >= deadline_us
        {
            self.disarm(entropy);
            return true;
        }
        false
    }

    /// Drops the arming (abort, reset, state request); the fire nonce of
    /// a dropped arming is replaced so it can never be echoed later.
    pub fn disarm(&mut self, entropy: &mut dyn Entropy) {
        if self.is_armed() {
            self.armed = Armed::No;
            self.renew(entropy);
        }
    }

    pub fn is_armed(&self) -> bool {
        matches!(self.armed, Armed::Yes { .. })
    }

    /// The current (or last) session number, for `SLED_Status.ArmSession`.
    pub fn session(&self) -> u16 {
        self.session
    }

    /// The value the next arm (Idle) or fire (Armed) must echo, for
    /// `SLED_Status.Challenge` (`None`, sent as 0: the random source failed).
    pub fn challenge(&self) -> Option<u32> {
        self.challenge
    }

    /// Seconds left in the arm window (0 when not armed).
    pub fn remaining_s(&self, now_us: u64) -> f64 {
        match self.armed {
            Armed::Yes { deadline_us, .. } => deadline_us.saturating_sub(now_us) as f64 * 1e-6,
            Armed::No => 0.0,
        }
    }

    /// For `SLED_Status.LastReject` / `RejectCount`.
    pub fn last_reject(&self) -> RejectReason {
        self.last_reject
    }

    pub fn reject_count(&self) -> u8 {
        self.reject_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CRC: u32 = 0xABCD_0123;
    const TOKEN: u32 = 0x5EED_F00D;
    const KEY: RigKey = RigKey::TEST;

    /// A counter standing in for the OS source: distinct values, repeatable.
    #[derive(Debug)]
    struct Counter(u64);
    impl Entropy for Counter {
        fn draw(&mut self) -> Option<u64> {
            self.0 += 0x1_0001_0001;
            Some(self.0)
        }
    }

    struct Failing;
    impl Entropy for Failing {
        fn draw(&mut self) -> Option<u64> {
            None
        }
    }

    fn ready(now_us: u64) -> ArmChecks {
        ArmChecks {
            now_us,
            idle: true,
            interlocks_closed: true,
            fault_latched: false,
            profile_crc: Some(CRC),
        }
    }

    fn firing(now_us: u64) -> FireChecks {
        FireChecks {
            now_us,
            interlocks_closed: true,
            host_state: Some(HostState::Armed),
        }
    }

    fn arm_for(g: &ArmGuard, window_s: u8) -> HostArm {
        HostArm::signed(&KEY, TOKEN, CRC, window_s, g.challenge().unwrap()).unwrap()
    }

    fn fire_for(g: &ArmGuard, token: u32, session: u16) -> HostFire {
        HostFire::signed(&KEY, token, session, g.challenge().unwrap()).unwrap()
    }

    fn armed_guard(e: &mut Counter) -> (ArmGuard, u16) {
        let mut g = ArmGuard::new(30, KEY, e);
        let s = g.on_arm(&arm_for(&g, 30), &ready(0), e).unwrap();
        (g, s)
    }

    #[test]
    fn arm_then_fire_with_token_session_and_nonce() {
        let e = &mut Counter(0);
        let mut g = ArmGuard::new(30, KEY, e);
        let c0 = g.challenge();
        let s = g.on_arm(&arm_for(&g, 30), &ready(0), e).unwrap();
        assert!(g.is_armed());
        assert_ne!(g.challenge(), c0, "an accepted arm draws the fire nonce");
        let grant = g
            .on_fire(&fire_for(&g, TOKEN, s), &firing(1_000_000), e)
            .unwrap();
        assert_eq!(
            grant,
            FireGrant {
                token: TOKEN,
                session: s,
                profile_crc: CRC
            }
        );
        assert!(!g.is_armed());
    }

    #[test]
    fn fire_without_arm_is_refused() {
        let e = &mut Counter(0);
        let mut g = ArmGuard::new(30, KEY, e);
        let r = g.on_fire(&fire_for(&g, TOKEN, 1), &firing(0), e);
        assert_eq!(r, Err(RejectReason::NotArmed));
        assert_eq!(
            (g.last_reject(), g.reject_count()),
            (RejectReason::NotArmed, 1)
        );
    }

    #[test]
    fn wrong_token_is_refused_and_stays_armed() {
        let e = &mut Counter(0);
        let (mut g, s) = armed_guard(e);
        let r = g.on_fire(&fire_for(&g, TOKEN ^ 1, s), &firing(10), e);
        assert_eq!(r, Err(RejectReason::BadToken));
        assert!(g.is_armed());
    }

    #[test]
    fn replayed_frames_from_an_earlier_arming_are_refused() {
        let e = &mut Counter(0);
        let mut g = ArmGuard::new(30, KEY, e);
        let old_arm = arm_for(&g, 30);
        let s1 = g.on_arm(&old_arm, &ready(0), e).unwrap();
        let old_fire = fire_for(&g, TOKEN, s1);
        g.on_fire(&old_fire, &firing(10), e).unwrap();
        // The same frames again: the challenge and the nonce were used.
        assert_eq!(
            g.on_fire(&old_fire, &firing(20), e),
            Err(RejectReason::NotArmed)
        );
        assert_eq!(
            g.on_arm(&old_arm, &ready(30), e),
            Err(RejectReason::BadChallenge)
        );
        // Armed again by the live host: the recorded fire carries the old
        // nonce (and session).
        let s2 = g.on_arm(&arm_for(&g, 30), &ready(40), e).unwrap();
        assert_ne!(s1, s2);
        assert_eq!(
            g.on_fire(&old_fire, &firing(50), e),
            Err(RejectReason::BadChallenge)
        );
        assert!(g.is_armed());
        // Even with the current nonce, the old session does not fire.
        let stale = fire_for(&g, TOKEN, s1);
        assert_eq!(
            g.on_fire(&stale, &firing(60), e),
            Err(RejectReason::BadSession)
        );
    }

    #[test]
    fn a_refused_but_genuine_arm_uses_its_challenge_up() {
        let e = &mut Counter(0);
        let mut g = ArmGuard::new(30, KEY, e);
        let arm = arm_for(&g, 30);
        let closed = ArmChecks {
            interlocks_closed: false,
            ..ready(0)
        };
        assert_eq!(g.on_arm(&arm, &closed, e), Err(RejectReason::InterlockOpen));
        // Interlocks closed now: the recorded refused frame still cannot arm.
        assert_eq!(
            g.on_arm(&arm, &ready(1), e),
            Err(RejectReason::BadChallenge)
        );
        assert!(!g.is_armed());
    }

    #[test]
    fn a_wrong_key_or_a_forged_code_is_refused_without_using_the_challenge() {
        let e = &mut Counter(0);
        let mut g = ArmGuard::new(30, KEY, e);
        let c = g.challenge().unwrap();
        let other = RigKey::from_bytes([0x55; 16]);
        let forged = HostArm::signed(&other, TOKEN, CRC, 30, c).unwrap();
        assert_eq!(g.on_arm(&forged, &ready(0), e), Err(RejectReason::BadMac));
        assert_eq!(
            g.challenge(),
            Some(c),
            "a forger cannot make the host's arm fail"
        );
        let s = g.on_arm(&arm_for(&g, 30), &ready(1), e).unwrap();
        let forged = HostFire::signed(&other, TOKEN, s, g.challenge().unwrap()).unwrap();
        assert_eq!(g.on_fire(&forged, &firing(2), e), Err(RejectReason::BadMac));
        assert!(g.is_armed());
    }

    #[test]
    fn without_fresh_values_nothing_arms() {
        let mut g = ArmGuard::new(30, KEY, &mut Failing);
        assert_eq!(g.challenge(), None);
        let arm = HostArm::signed(&KEY, TOKEN, CRC, 30, 0).unwrap();
        assert_eq!(
            g.on_arm(&arm, &ready(0), &mut Failing),
            Err(RejectReason::BadChallenge)
        );
        // The source fails after the challenge was drawn: no fire nonce, no arm.
        let e = &mut Counter(0);
        let mut g = ArmGuard::new(30, KEY, e);
        let arm = arm_for(&g, 30);
        assert_eq!(
            g.on_arm(&arm, &ready(0), &mut Failing),
            Err(RejectReason::BadChallenge)
        );
        assert!(!g.is_armed());
    }

    #[test]
    fn fire_after_the_window_is_refused_and_disarms() {
        let e = &mut Counter(0);
        let mut g = ArmGuard::new(10, KEY, e);
        // Host asks for 30 s, the node allows 10 s.
        let s = g.on_arm(&arm_for(&g, 30), &ready(0), e).unwrap();
        assert!((g.remaining_s(4_000_000) - 6.0).abs() < 1e-9);
        let fire = fire_for(&g, TOKEN, s);
        let r = g.on_fire(&fire, &firing(10_000_000), e);
        assert_eq!(r, Err(RejectReason::ArmExpired));
        assert!(!g.is_armed());
        let mut g2 = ArmGuard::new(10, KEY, e);
        g2.on_arm(&arm_for(&g2, 5), &ready(0), e).unwrap();
        let nonce = g2.challenge();
        assert!(!g2.tick(4_999_999, e));
        assert!(g2.tick(5_000_000, e));
        assert!(!g2.is_armed());
        assert_ne!(
            g2.challenge(),
            nonce,
            "an expired arming's nonce is dropped"
        );
    }

    #[test]
    fn arming_preconditions() {
        let cases = [
            (
                ArmChecks {
                    idle: false,
                    ..ready(0)
                },
                RejectReason::NotIdle,
            ),
            (
                ArmChecks {
                    interlocks_closed: false,
                    ..ready(0)
                },
                RejectReason::InterlockOpen,
            ),
            (
                ArmChecks {
                    fault_latched: true,
                    ..ready(0)
                },
                RejectReason::FaultLatched,
            ),
            (
                ArmChecks {
                    profile_crc: None,
                    ..ready(0)
                },
                RejectReason::NoProfile,
            ),
            (
                ArmChecks {
                    profile_crc: Some(CRC ^ 1),
                    ..ready(0)
                },
                RejectReason::ProfileMismatch,
            ),
        ];
        let e = &mut Counter(0);
        for (checks, why) in cases {
            let mut g = ArmGuard::new(30, KEY, e);
            assert_eq!(g.on_arm(&arm_for(&g, 30), &checks, e), Err(why));
            assert!(!g.is_armed());
        }
        let mut g = ArmGuard::new(30, KEY, e);
        let arm = arm_for(&g, 30);
        let bad_crc = HostArm {
            e2e_crc: arm.e2e_crc ^ 0x80,
            ..arm
        };
        assert_eq!(g.on_arm(&bad_crc, &ready(0), e), Err(RejectReason::BadE2e));
        let (mut g, _) = armed_guard(e);
        assert_eq!(
            g.on_arm(&arm_for(&g, 30), &ready(1), e),
            Err(RejectReason::NotIdle)
        );
    }

    #[test]
    fn fire_needs_host_armed_and_interlocks() {
        let e = &mut Counter(0);
        for (checks, why, still_armed) in [
            (
                FireChecks {
                    host_state: Some(HostState::Idle),
                    ..firing(1)
                },
                RejectReason::HostNotArmed,
                true,
            ),
            (
                FireChecks {
                    host_state: None,
                    ..firing(1)
                },
                RejectReason::HostNotArmed,
                true,
            ),
            (
                FireChecks {
                    interlocks_closed: false,
                    ..firing(1)
                },
                RejectReason::InterlockOpen,
                false,
            ),
        ] {
            let (mut g, s) = armed_guard(e);
            let fire = fire_for(&g, TOKEN, s);
            assert_eq!(g.on_fire(&fire, &checks, e), Err(why));
            assert_eq!(g.is_armed(), still_armed);
            // The refused frame used its nonce up: it cannot fire later.
            assert_eq!(
                g.on_fire(&fire, &firing(2), e),
                Err(if still_armed {
                    RejectReason::BadChallenge
                } else {
                    RejectReason::NotArmed
                })
            );
        }
    }
}
