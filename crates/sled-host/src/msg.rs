//! What the host's threads hand each other. Every item is `Copy` and of
//! fixed size, so it goes through a bounded lock-free SPSC queue (`rtrb`)
//! without allocating: the control thread never shares a lock with a slower
//! thread.
//!
//! ```text
//!   receive thread ──RxToCtl──► control thread ──CtlEvent──► supervisor (runner)
//!                                   ▲      │
//!            supervisor ──CtlCommand┘      └──SimInput──► lockstep simulator thread
//! ```

use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU8, AtomicU64, Ordering};

use sled_protocol::msg::{AbortReason as WireReason, DaqState, HostState, RejectReason, SledState};

/// Most inputs a DAQ sample set carries (the seat node's 6).
pub const MAX_INPUTS: usize = 6;

/// From the receive thread to the control thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RxToCtl {
    /// A `SLED_Motion` frame: measured at `meas_ns` (node time mapped onto
    /// the host clock), received at `rx_ns`.
    Motion {
        meas_ns: u64,
        rx_ns: u64,
        accel_mps2: f64,
        velocity_mps: f64,
        position_m: f64,
    },
    /// A `SLED_Status` frame.
    SledStatus { rx_ns: u64, status: SledStatusLite },
    /// A DAQ heartbeat of DAQ node `node` (index into the channel map).
    DaqHeartbeat {
        rx_ns: u64,
        node: u8,
        state: DaqState,
        /// Bits: 0 ADC, 1 overrun, 2 config, 3 sync lost.
        faults: u8,
        /// Bit i: input i reached its range since the last heartbeat.
        saturated: u8,
    },
    /// The newest sample set of a DAQ frame, per input, in engineering
    /// units *before* zeroing (saturation and stuck checks want the raw
    /// reading); `NaN` for unused inputs.
    DaqValues {
        rx_ns: u64,
        node: u8,
        values: [f64; MAX_INPUTS],
    },
}

/// What the control thread needs from `SLED_Status`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SledStatusLite {
    pub state: SledState,
    pub safe_reason: WireReason,
    /// Latched fault bits in DBC order (Watchdog = bit 0 … Internal = bit 8).
    pub faults: u16,
    pub interlocks_closed: bool,
    pub profile_loaded: bool,
    pub last_reject: RejectReason,
    pub reject_count: u8,
    pub arm_session: u16,
    pub arm_remaining_s: f64,
    /// The value the next arm (Idle) or fire (Armed) must echo.
    pub challenge: u32,
}

impl SledStatusLite {
    pub fn from_status(s: &sled_protocol::msg::SledStatus) -> Self {
        let faults = [
            s.fault_watchdog,
            s.fault_over_travel,
            s.fault_over_speed,
            s.fault_setpoint_deviation,
            s.fault_setpoint_lost,
            s.fault_profile,
            s.fault_actuator,
            s.fault_brake,
            s.fault_bus_error,
            s.fault_internal,
        ]
        .iter()
        .enumerate()
        .fold(0u16, |acc, (i, b)| acc | (u16::from(*b) << i));
        SledStatusLite {
            state: s.state,
            safe_reason: s.safe_reason,
            faults,
            interlocks_closed: s.ilk_estop
                && s.ilk_door
                && s.ilk_hydraulic
                && s.ilk_brake
                && s.ilk_home
                && s.ilk_track_clear,
            profile_loaded: s.profile_loaded,
            last_reject: s.last_reject,
            reject_count: s.reject_count,
            arm_session: s.arm_session,
            arm_remaining_s: s.arm_remaining_s,
            challenge: s.challenge,
        }
    }
}

pub use crate::abort::{
    CtlAbort, DAQ_FAULT_NAMES, SLED_FAULT_NAMES, daq_fault_text, sled_fault_text,
};

/// From the supervisor to the control thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CtlCommand {
    /// The host state the heartbeat reports while the loop is not flying
    /// (Idle, Armed, Safe, ...).
    SetBaseState(HostState),
    /// Send `fire` (signed by the supervisor, which holds the rig key) at
    /// the first tick whose deadline is at or after `at_ns`, then fly the
    /// profile.
    Fire {
        fire: sled_protocol::msg::HostFire,
        at_ns: u64,
    },
    /// Command the sled safe: `HOST_Abort` now and every 10 ms until the
    /// sled reports Safe.
    Abort { reason: WireReason },
    /// Stop sending the host heartbeat (so the sled's own watchdog acts).
    StopHeartbeat,
}

/// From the control thread to the supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CtlEvent {
    /// Every node is heard from (first time, or again after a loss).
    NodesHealthy { at_ns: u64 },
    /// A node went silent (watchdog index).
    NodeLost {
        at_ns: u64,
        node: usize,
        silent_ns: u64,
    },
    /// `HOST_Fire` went out on the tick with this deadline: the shot's t = 0.
    Fired { t0_ns: u64 },
    /// The sled reported Firing.
    FireConfirmed { at_ns: u64 },
    /// The pulse (and coast) is over; braking.
    PulseComplete { at_ns: u64 },
    /// The sled is at rest after the shot.
    SledAtRest { at_ns: u64 },
    /// After an abort, the sled reports Safe (its reason).
    SledSafe { at_ns: u64, reason: WireReason },
    /// The control thread aborted on its own (it has sent `HOST_Abort`).
    Aborted { at_ns: u64, why: CtlAbort },
    /// The sled refused a command (its `RejectCount` moved).
    SledRejected { at_ns: u64, reason: RejectReason },
    /// A frame could not be sent (full queue, bus-off): counted.
    SendFailed { at_ns: u64, id: u16 },
}

/// Live values the control and receive threads publish for the terminal:
/// plain atomics (f64 as bits), written every tick, read at 10 Hz.
#[derive(Debug, Default)]
pub struct Live {
    pub host_state: AtomicU8,
    /// ns since fire (negative before).
    pub t_since_fire_ns: AtomicI64,
    pub fired: AtomicBool,
    velocity_bits: AtomicU64,
    position_bits: AtomicU64,
    accel_bits: AtomicU64,
    pub ticks: AtomicU64,
    pub overruns: AtomicU64,
    /// The receive thread's last `HOST_TimeSync` stamp, µs.
    pub last_sync_us: AtomicU64,
    /// Messages lost by the recorder producers other than the control thread's.
    pub lost_elsewhere: AtomicU64,
    /// Peak |value| (sign kept) of each DAQ channel since fire, by channel index.
    peaks: Vec<AtomicU64>,
    /// Requests from the supervisor that must reach the control thread
    /// whatever room its command queue has.
    pub latch: Latch,
    /// Ticks that woke later than `CtlConfig::late_tick_ns` after their
    /// deadline (the pre-shot timer check reads it with `ticks`).
    pub late_ticks: AtomicU64,
    /// The worst lateness of a tick so far, ns.
    pub max_lateness_ns: AtomicU64,
}

/// The must-deliver request from the supervisor to the control thread: an
/// abort never waits for room in a queue, so a supervisor whose queue is
/// full (a stalled control thread) can still abort. Set by the supervisor,
/// taken by the control thread at the start of every tick. (The thread's
/// stop is its worker's, `sled_worker::Stop`, a flag as well.)
#[derive(Debug)]
pub struct Latch {
    /// `WireReason` raw value of a requested abort, or [`Latch::NONE`].
    abort: AtomicU8,
}

impl Default for Latch {
    fn default() -> Self {
        Latch {
            abort: AtomicU8::new(Latch::NONE),
        }
    }
}

impl Latch {
    const NONE: u8 = u8::MAX;

    /// Asks the control thread to command the sled safe with `reason`
    /// (the first request's reason is kept until taken).
    pub fn request_abort(&self, reason: WireReason) {
        // Every wire reason fits a byte (the DBC's 0-16). One that did not
        // is stored as a value no reason has, which `take_abort` hands out
        // as Internal: still an abort, never the `None` reason 0.
        let raw = u8::try_from(reason.raw()).unwrap_or(Latch::NONE - 1);
        let _ = self
            .abort
            .compare_exchange(Latch::NONE, raw, Ordering::AcqRel, Ordering::Acquire);
    }

    /// The pending abort request, cleared.
    pub fn take_abort(&self) -> Option<WireReason> {
        let raw = self.abort.swap(Latch::NONE, Ordering::AcqRel);
        (raw != Latch::NONE)
            .then(|| WireReason::from_raw(i64::from(raw)).unwrap_or(WireReason::Internal))
    }
}

fn load_f64(a: &AtomicU64) -> f64 {
    f64::from_bits(a.load(Ordering::Relaxed))
}
fn store_f64(a: &AtomicU64, v: f64) {
    a.store(v.to_bits(), Ordering::Relaxed);
}

impl Live {
    /// Live values for `channels` DAQ channels.
    pub fn new(channels: usize) -> Self {
        Live {
            peaks: (0..channels).map(|_| AtomicU64::new(0)).collect(),
            ..Live::default()
        }
    }
    pub fn set_motion(&self, accel: f64, velocity: f64, position: f64) {
        store_f64(&self.accel_bits, accel);
        store_f64(&self.velocity_bits, velocity);
        store_f64(&self.position_bits, position);
    }
    pub fn velocity_mps(&self) -> f64 {
        load_f64(&self.velocity_bits)
    }
    pub fn position_m(&self) -> f64 {
        load_f64(&self.position_bits)
    }
    pub fn accel_mps2(&self) -> f64 {
        load_f64(&self.accel_bits)
    }
    /// Folds a value into channel `i`'s peak.
    pub fn peak_update(&self, i: usize, v: f64) {
        if let Some(p) = self.peaks.get(i)
            && v.is_finite()
            && v.abs() > load_f64(p).abs()
        {
            store_f64(p, v);
        }
    }
    pub fn peak(&self, i: usize) -> f64 {
        self.peaks.get(i).map_or(0.0, load_f64)
    }
    pub fn reset_peaks(&self) {
        for p in &self.peaks {
            store_f64(p, 0.0);
        }
    }
    pub fn state(&self) -> HostState {
        HostState::from_raw(i64::from(self.host_state.load(Ordering::Relaxed))).unwrap_or_default()
    }
}

/// One input of the lockstep simulator: the measured sled acceleration at
/// `t_s` after fire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimInput {
    pub t_s: f64,
    pub accel_g: f64,
}

/// Text of up to 120 bytes built on the stack (for events pushed from the
/// control thread without allocating).
#[derive(Clone, Copy)]
pub struct StackText {
    len: usize,
    buf: [u8; 120],
}

impl Default for StackText {
    fn default() -> Self {
        StackText {
            len: 0,
            buf: [0; 120],
        }
    }
}

impl std::fmt::Debug for StackText {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl StackText {
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.buf[..self.len]).unwrap_or("")
    }
}

impl std::fmt::Write for StackText {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        // Cut at a character boundary when full; never fail (a cut event
        // text is better than none).
        let room = self.buf.len() - self.len;
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fmt::Write;

    #[test]
    fn stack_text_cuts_at_a_char_boundary() {
        let mut t = StackText::default();
        for _ in 0..100 {
            let _ = write!(t, "é{}", 1);
        }
        assert!(t.as_str().len() <= 120);
        assert!(t.as_str().starts_with("é1é1"));
    }

    #[test]
    fn fault_bits_read_as_words() {
        assert_eq!(sled_fault_text(0), "none");
        assert_eq!(sled_fault_text(0b10_0000_0010), "OverTravel, Internal");
        assert_eq!(daq_fault_text(0b1001), "Adc, SyncLost");
    }

    #[test]
    fn items_are_small() {
        assert!(std::mem::size_of::<RxToCtl>() <= 96);
        assert!(std::mem::size_of::<CtlEvent>() <= 64);
    }
}
