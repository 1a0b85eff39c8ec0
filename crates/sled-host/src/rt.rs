//! Real-time support for the control thread: what the OS grants, periodic
//! wake-ups on absolute deadlines, and timing statistics that never allocate.
//!
//! The control loop asks for SCHED_FIFO, locked memory and a CPU of its own;
//! the OS may refuse any of them (no privilege, one core, a container). A
//! refusal is not fatal — the loop still runs, with worse jitter — but the run
//! must say what it got, so [`RtGrant`] records each outcome with its reason
//! and goes into the record.
//!
//! Deadlines are absolute (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`):
//! a late wake-up does not shift every later tick, and a tick that is missed
//! entirely is counted as an overrun rather than silently skipped.

use std::fmt;

/// What the control thread asks the OS for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtRequest {
    /// SCHED_FIFO priority (1–99); `None` keeps the default scheduler.
    pub fifo_priority: Option<i32>,
    /// Lock all current and future pages in memory (`mlockall`).
    pub lock_memory: bool,
    /// Pin the control thread to this CPU.
    pub cpu: Option<usize>,
}

impl Default for RtRequest {
    fn default() -> Self {
        RtRequest {
            fifo_priority: Some(80),
            lock_memory: true,
            cpu: None,
        }
    }
}

/// What one request got: `Ok(what)` or `Err(why not)`; `None` if not asked.
pub type Grant = Option<Result<String, String>>;

/// What the OS granted, item by item.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RtGrant {
    pub fifo: Grant,
    pub mlock: Grant,
    pub affinity: Grant,
}

impl fmt::Display for RtGrant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let one = |f: &mut fmt::Formatter<'_>, name: &str, g: &Grant| match g {
            None => write!(f, "{name}: not requested"),
            Some(Ok(what)) => write!(f, "{name}: granted ({what})"),
            Some(Err(why)) => write!(f, "{name}: refused ({why})"),
        };
        one(f, "SCHED_FIFO", &self.fifo)?;
        write!(f, "; ")?;
        one(f, "mlockall", &self.mlock)?;
        write!(f, "; ")?;
        one(f, "CPU affinity", &self.affinity)
    }
}

fn errno_text() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Applies `req` to the calling thread (and, for `mlockall`, the process).
/// Never fails: each refusal is recorded in the returned grant.
pub fn apply(req: &RtRequest) -> RtGrant {
    let mut grant = RtGrant::default();
    if req.lock_memory {
        // SAFETY: mlockall takes only flags and affects this process.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        grant.mlock = Some(if rc == 0 {
            Ok("current and future pages".into())
        } else {
            Err(errno_text())
        });
    }
    if let Some(cpu) = req.cpu {
        grant.affinity = Some(pin_to_cpu(cpu));
    }
    if let Some(prio) = req.fifo_priority {
        let param = libc::sched_param {
            sched_priority: prio,
        };
        // SAFETY: pthread_self() is always valid for the calling thread and
        // `param` outlives the call.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        grant.fifo = Some(if rc == 0 {
            Ok(format!("priority {prio}"))
        } else {
            Err(std::io::Error::from_raw_os_error(rc).to_string())
        });
    }
    grant
}

/// Lowers the calling thread's scheduling priority to `nice` (0 to 19) for
/// background work beside a shot (the prediction corridor), so it never
/// competes with the receive thread and the supervisor, which run at the
/// default priority. Linux keeps the nice value per thread, so
/// `setpriority(PRIO_PROCESS, 0, ..)` changes this thread only. Best effort:
/// the error is returned for the caller to say.
pub fn lower_this_thread_priority(nice: i32) -> Result<(), String> {
    // SAFETY: setpriority has no memory preconditions; 0 names the caller.
    let rc = unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, nice.clamp(0, 19)) };
    if rc == 0 { Ok(()) } else { Err(errno_text()) }
}

fn pin_to_cpu(cpu: usize) -> Result<String, String> {
    // SAFETY: sysconf has no preconditions.
    let online = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    if online > 0 && cpu >= online as usize {
        return Err(format!("CPU {cpu} does not exist ({online} online)"));
    }
    // SAFETY: cpu_set_t is plain data; CPU_SET writes inside it; the size
    // passed is its own.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Ok(format!("CPU {cpu}"))
    } else {
        Err(errno_text())
    }
}

/// Nanoseconds on CLOCK_MONOTONIC — the clock the deadlines use, read
/// through the project's one clock (`sled_time`).
pub fn monotonic_ns() -> u64 {
    sled_time::monotonic_now().as_nanos()
}

fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is valid for the call; a null remainder is allowed
        // with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        // EINTR: a signal (e.g. Ctrl-C) woke us early; the deadline is
        // absolute, so sleeping again is exact.
        if rc != libc::EINTR {
            return;
        }
    }
}

/// One wake-up of a [`Periodic`] timer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// Tick number since the start (counts missed ticks too).
    pub tick: u64,
    /// The deadline this wake-up was for, ns on CLOCK_MONOTONIC.
    pub deadline_ns: u64,
    /// When the thread actually ran, ns on CLOCK_MONOTONIC.
    pub woke_ns: u64,
    /// Ticks skipped because the previous one ran past them.
    pub missed: u64,
}

impl Wake {
    /// How late the wake-up was.
    pub fn lateness_ns(&self) -> u64 {
        self.woke_ns.saturating_sub(self.deadline_ns)
    }
}

/// A periodic timer on absolute deadlines.
#[derive(Debug, Clone)]
pub struct Periodic {
    period_ns: u64,
    start_ns: u64,
    tick: u64,
}

impl Periodic {
    /// A timer whose first deadline is one period from now.
    pub fn new(period_ns: u64) -> Self {
        Self::starting_at(period_ns, monotonic_ns())
    }

    /// A timer whose tick 0 is at `start_ns`.
    pub fn starting_at(period_ns: u64, start_ns: u64) -> Self {
        assert!(period_ns > 0, "a periodic timer needs a positive period");
        Periodic {
            period_ns,
            start_ns,
            tick: 0,
        }
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Sleeps until the next deadline. If the caller ran past one or more
    /// deadlines, they are counted in [`Wake::missed`] and the timer moves to
    /// the next deadline still in the future, keeping the phase.
    pub fn wait(&mut self) -> Wake {
        self.tick += 1;
        let mut deadline = self.start_ns + self.tick * self.period_ns;
        let now = monotonic_ns();
        let mut missed = 0;
        if now > deadline + self.period_ns {
            missed = (now - deadline) / self.period_ns;
            self.tick += missed;
            deadline = self.start_ns + self.tick * self.period_ns;
        }
        sleep_until_ns(deadline);
        Wake {
            tick: self.tick,
            deadline_ns: deadline,
            woke_ns: monotonic_ns(),
            missed,
        }
    }
}

/// Timing statistics of a periodic loop, with a fixed-size histogram so that
/// recording a tick never allocates: 1 µs bins up to 10 ms, one overflow bin.
#[derive(Debug, Clone)]
pub struct LoopStats {
    bins: Box<[u32; Self::BINS + 1]>,
    count: u64,
    max_ns: u64,
    sum_ns: u128,
    overruns: u64,
    missed: u64,
    streak: u32,
    worst_streak: u32,
}

impl Default for LoopStats {
    fn default() -> Self {
        Self::new()
    }
}

/// A summary of [`LoopStats`], in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LoopSummary {
    pub ticks: u64,
    pub lateness_mean_us: f64,
    pub lateness_p50_us: f64,
    pub lateness_p99_us: f64,
    pub lateness_max_us: f64,
    /// Ticks whose work ended after the next deadline.
    pub overruns: u64,
    /// Deadlines skipped entirely.
    pub missed: u64,
    /// The longest run of consecutive overruns.
    pub worst_overrun_streak: u32,
}

impl LoopStats {
    const BINS: usize = 10_000;

    /// Empty statistics (allocates its histogram once, here).
    pub fn new() -> Self {
        LoopStats {
            bins: Box::new([0; Self::BINS + 1]),
            count: 0,
            max_ns: 0,
            sum_ns: 0,
            overruns: 0,
            missed: 0,
            streak: 0,
            worst_streak: 0,
        }
    }

    /// Records one tick: how late it woke, and whether its work finished
    /// after the next deadline (an overrun). Returns the current streak of
    /// consecutive overruns, which the loop compares with its abort limit.
    pub fn record(&mut self, wake: &Wake, work_end_ns: u64, period_ns: u64) -> u32 {
        let late = wake.lateness_ns();
        let bin = ((late / 1_000) as usize).min(Self::BINS);
        self.bins[bin] = self.bins[bin].saturating_add(1);
        self.count += 1;
        self.sum_ns += late as u128;
        self.max_ns = self.max_ns.max(late);
        self.missed += wake.missed;
        let overran = work_end_ns > wake.deadline_ns + period_ns || wake.missed > 0;
        if overran {
            self.overruns += 1;
            self.streak += 1;
            self.worst_streak = self.worst_streak.max(self.streak);
        } else {
            self.streak = 0;
        }
        self.streak
    }

    /// Overruns so far (cheap: for every tick; [`LoopStats::summary`] walks
    /// the histogram).
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    fn percentile_us(&self, p: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let target = ((self.count as f64) * p).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= target {
                // The upper edge of the bin: never understate lateness. The
                // overflow bin reports the true maximum.
                return if i == Self::BINS {
                    self.max_ns as f64 / 1e3
                } else {
                    ((i + 1) as f64).min(self.max_ns as f64 / 1e3)
                };
            }
        }
        self.max_ns as f64 / 1e3
    }

    /// The summary so far.
    pub fn summary(&self) -> LoopSummary {
        LoopSummary {
            ticks: self.count,
            lateness_mean_us: if self.count == 0 {
                0.0
            } else {
                self.sum_ns as f64 / self.count as f64 / 1e3
            },
            lateness_p50_us: self.percentile_us(0.50),
            lateness_p99_us: self.percentile_us(0.99),
            lateness_max_us: self.max_ns as f64 / 1e3,
            overruns: self.overruns,
            missed: self.missed,
            worst_overrun_streak: self.worst_streak,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wake(deadline_ns: u64, woke_ns: u64, missed: u64) -> Wake {
        Wake {
            tick: 0,
            deadline_ns,
            woke_ns,
            missed,
        }
    }

    #[test]
    fn stats_percentiles_and_overrun_streaks() {
        let mut s = LoopStats::new();
        let period = 1_000_000;
        // 98 punctual ticks (3 µs late), then 2 very late ones that overrun.
        for i in 0..98u64 {
            let d = i * period;
            assert_eq!(s.record(&wake(d, d + 3_000, 0), d + 200_000, period), 0);
        }
        let d = 98 * period;
        assert_eq!(
            s.record(&wake(d, d + 1_500_000, 0), d + 2_100_000, period),
            1
        );
        let d = 99 * period;
        assert_eq!(
            s.record(&wake(d, d + 20_000_000, 3), d + 20_100_000, period),
            2
        );
        let sum = s.summary();
        assert_eq!(sum.ticks, 100);
        assert_eq!(sum.lateness_p50_us, 4.0, "upper edge of the 3 µs bin");
        assert_eq!(sum.lateness_p99_us, 1501.0);
        assert_eq!(sum.lateness_max_us, 20_000.0);
        assert_eq!(sum.overruns, 2);
        assert_eq!(sum.missed, 3);
        assert_eq!(sum.worst_overrun_streak, 2);
        // A punctual tick ends the streak.
        let d = 120 * period;
        assert_eq!(s.record(&wake(d, d, 0), d + 1, period), 0);
        assert_eq!(s.summary().worst_overrun_streak, 2);
    }

    #[test]
    fn periodic_keeps_phase_and_counts_missed_deadlines() {
        let period = 2_000_000; // 2 ms: coarse enough for a loaded CI machine
        let mut p = Periodic::new(period);
        let first = p.wait();
        assert_eq!(first.tick, 1);
        assert!(
            first.woke_ns >= first.deadline_ns,
            "woke before its deadline"
        );
        // Run past three deadlines: the next wait counts them as missed and
        // lands on a later deadline of the same phase.
        let busy_until = first.deadline_ns + 7 * period + period / 2;
        while monotonic_ns() < busy_until {
            std::hint::spin_loop();
        }
        let w = p.wait();
        assert!(
            w.missed >= 6,
            "missed {} deadlines, expected >= 6",
            w.missed
        );
        assert_eq!(
            (w.deadline_ns - first.deadline_ns) % period,
            0,
            "phase kept"
        );
        assert!(
            w.deadline_ns + period > busy_until,
            "landed on the last deadline before now"
        );
    }

    #[test]
    fn grant_reports_each_outcome() {
        // Affinity to a CPU that cannot exist is refused with a reason; the
        // other requests are reported whatever this machine allows.
        let g = apply(&RtRequest {
            fifo_priority: None,
            lock_memory: false,
            cpu: Some(100_000),
        });
        assert!(g.fifo.is_none() && g.mlock.is_none());
        match &g.affinity {
            Some(Err(why)) => assert!(why.contains("does not exist"), "{why}"),
            other => panic!("expected a refusal, got {other:?}"),
        }
        let text = g.to_string();
        assert!(text.contains("SCHED_FIFO: not requested"), "{text}");
        assert!(text.contains("CPU affinity: refused"), "{text}");
    }
}
