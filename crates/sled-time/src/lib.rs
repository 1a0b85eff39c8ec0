//! The injected clock of the whole project (docs/architecture.md, "Time"):
//! the one timestamp type ([`Timestamp`]), the [`Clock`] trait, the OS's
//! monotonic clock ([`MonotonicClock`], the only place here that reads the
//! OS's time) and the manual clock of tests and the co-simulation
//! ([`ManualClock`]). Below every other crate: `sled-can` re-exports it as
//! `sled_can::clock`, and `sled-host`'s OS timer (`rt`) reads it.
//!
//! Engines never read a clock: they get time from a [`Clock`] handed to
//! them, so a test can drive them with a [`ManualClock`] and a recorded shot
//! replays the same way. [`MonotonicClock`] is the system's
//! `CLOCK_MONOTONIC`, shared by every process on the machine, which is why
//! the virtual bus stamps frames with it and why transports convert kernel
//! receive timestamps onto it.

mod date;

pub use date::{Date, today_utc};

use std::fmt;
use std::ops::{Add, Sub};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// A point in time: nanoseconds since the clock's origin (boot, for the
/// monotonic clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Timestamp(u64);

impl Timestamp {
    pub const ZERO: Timestamp = Timestamp(0);

    pub const fn from_nanos(ns: u64) -> Self {
        Self(ns)
    }

    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    pub const fn as_micros(self) -> u64 {
        self.0 / 1000
    }

    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// Time from `earlier` to `self`, zero if `earlier` is later.
    pub fn saturating_duration_since(self, earlier: Timestamp) -> Duration {
        Duration::from_nanos(self.0.saturating_sub(earlier.0))
    }

    pub fn checked_duration_since(self, earlier: Timestamp) -> Option<Duration> {
        self.0.checked_sub(earlier.0).map(Duration::from_nanos)
    }
}

impl Add<Duration> for Timestamp {
    type Output = Timestamp;
    fn add(self, d: Duration) -> Timestamp {
        Timestamp(
            self.0
                .saturating_add(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)),
        )
    }
}

impl Sub<Duration> for Timestamp {
    type Output = Timestamp;
    fn sub(self, d: Duration) -> Timestamp {
        Timestamp(
            self.0
                .saturating_sub(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)),
        )
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{:09}",
            self.0 / 1_000_000_000,
            self.0 % 1_000_000_000
        )
    }
}

/// A source of time.
pub trait Clock: Send + Sync + fmt::Debug {
    fn now(&self) -> Timestamp;

    /// Blocks until the clock reads at least `deadline`.
    fn sleep_until(&self, deadline: Timestamp);

    /// Whether this clock follows real time (so waits can be real waits).
    fn is_real_time(&self) -> bool {
        false
    }
}

fn clock_ns(id: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock ids used here
    // exist on every Linux kernel this builds for.
    unsafe { libc::clock_gettime(id, &mut ts) };
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

/// `CLOCK_MONOTONIC` now.
pub fn monotonic_now() -> Timestamp {
    Timestamp(clock_ns(libc::CLOCK_MONOTONIC))
}

/// `CLOCK_REALTIME` now, nanoseconds since the Unix epoch.
pub fn realtime_now_ns() -> u64 {
    clock_ns(libc::CLOCK_REALTIME)
}

/// Wall-clock nanoseconds since the Unix epoch of a monotonic timestamp
/// (for log files), using the current offset between the two clocks.
pub fn monotonic_to_realtime_ns(t: Timestamp) -> u64 {
    let mono = clock_ns(libc::CLOCK_MONOTONIC);
    let real = clock_ns(libc::CLOCK_REALTIME);
    (real as i128 - mono as i128 + i128::from(t.0)).max(0) as u64
}

/// Monotonic timestamp of a wall-clock time (kernel socket timestamps).
pub fn realtime_to_monotonic(realtime_ns: u64) -> Timestamp {
    let mono = clock_ns(libc::CLOCK_MONOTONIC);
    let real = clock_ns(libc::CLOCK_REALTIME);
    Timestamp((i128::from(realtime_ns) - real as i128 + mono as i128).max(0) as u64)
}

/// The system's monotonic clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now(&self) -> Timestamp {
        monotonic_now()
    }

    fn sleep_until(&self, deadline: Timestamp) {
        let ts = libc::timespec {
            tv_sec: (deadline.0 / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline.0 % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; a null remainder is allowed
            // with TIMER_ABSTIME.
            let r = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            if r != libc::EINTR {
                return;
            }
        }
    }

    fn is_real_time(&self) -> bool {
        true
    }
}

/// A clock that moves only when told to: for tests and deterministic
/// simulation.
///
/// With [`ManualClock::new`], [`Clock::sleep_until`] blocks until another
/// thread advances the clock past the deadline. With
/// [`ManualClock::auto_advancing`], sleeping jumps the clock to the deadline
/// at once, which runs a single-threaded simulation as fast as it computes.
#[derive(Debug)]
pub struct ManualClock {
    now: Mutex<u64>,
    moved: Condvar,
    auto: bool,
}

impl ManualClock {
    pub fn new(start: Timestamp) -> Self {
        Self {
            now: Mutex::new(start.0),
            moved: Condvar::new(),
            auto: false,
        }
    }

    pub fn auto_advancing(start: Timestamp) -> Self {
        Self {
            auto: true,
            ..Self::new(start)
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, u64> {
        // A poisoned clock still holds a valid time.
        self.now.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Moves the clock forward by `d`.
    pub fn advance(&self, d: Duration) {
        let mut now = self.lock();
        *now = (Timestamp(*now) + d).0;
        self.moved.notify_all();
    }

    /// Sets the clock; it never goes backwards.
    pub fn set(&self, t: Timestamp) {
        let mut now = self.lock();
        *now = (*now).max(t.0);
        self.moved.notify_all();
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Timestamp {
        Timestamp(*self.lock())
    }

    fn sleep_until(&self, deadline: Timestamp) {
        let mut now = self.lock();
        if self.auto {
            *now = (*now).max(deadline.0);
            self.moved.notify_all();
            return;
        }
        while *now < deadline.0 {
            now = self.moved.wait(now).unwrap_or_else(|p| p.into_inner());
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;

    #[test]
    fn monotonic_clock_moves_forward_and_sleeps_to_a_deadline() {
        let c = MonotonicClock;
        let t0 = c.now();
        let deadline = t0 + Duration::from_millis(2);
        c.sleep_until(deadline);
        assert!(c.now() >= deadline);
        assert!(c.is_real_time());
    }

    #[test]
    fn manual_clock_only_moves_when_told() {
        let c = Arc::new(ManualClock::new(Timestamp::from_nanos(1000)));
        assert_eq!(c.now().as_nanos(), 1000);
        c.advance(Duration::from_micros(5));
        assert_eq!(c.now().as_nanos(), 6000);
        c.set(Timestamp::from_nanos(10));
        assert_eq!(c.now().as_nanos(), 6000, "never backwards");
        let c2 = Arc::clone(&c);
        let t = std::thread::spawn(move || c2.sleep_until(Timestamp::from_nanos(50_000)));
        std::thread::sleep(Duration::from_millis(5));
        assert!(!t.is_finished());
        c.advance(Duration::from_micros(100));
        t.join().unwrap();
    }

    #[test]
    fn auto_advancing_clock_jumps_to_the_deadline() {
        let c = ManualClock::auto_advancing(Timestamp::ZERO);
        c.sleep_until(Timestamp::from_nanos(5_000_000));
        assert_eq!(c.now().as_nanos(), 5_000_000);
    }

    #[test]
    fn wall_clock_conversion_round_trips() {
        let t = monotonic_now();
        let back = realtime_to_monotonic(monotonic_to_realtime_ns(t));
        assert!(back.as_nanos().abs_diff(t.as_nanos()) < 1_000_000);
        assert!(realtime_now_ns() > 1_600_000_000_000_000_000);
    }
}
