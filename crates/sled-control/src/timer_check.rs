//! The pre-shot timer check: can this host keep its control loop's time?
//!
//! A shared or overloaded machine (a VM paused by its host, another
//! real-time process) misses deadlines; a sled flown from such a host gets
//! its setpoints late and its heartbeat watchdog may trip mid-pulse. Before
//! arming, the runner hands this judge the lateness of every control tick
//! run so far (connect, upload and the pre-shot window: a few thousand
//! ticks at 1 kHz) and the rig's tolerance (`[control] late_tick`,
//! `max_late_fraction`). On a real interface a host beyond it is refused
//! with its figures; on a virtual bus (`vbus:`, kernel vcan: the mock rig)
//! it is a warning, because a mock shot on a noisy build machine is still
//! worth flying and no sled is on such a bus.
//!
//! Pure: the figures come in, a verdict with its sentence goes out.

/// What the control thread measured (`Live::ticks`, `late_ticks`,
/// `max_lateness_ns`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TimerSample {
    /// Ticks run so far (missed ones included).
    pub ticks: u64,
    /// Ticks that woke later than `Tolerance::late_tick_s`.
    pub late_ticks: u64,
    /// The worst lateness of a tick, ns.
    pub max_lateness_ns: u64,
}

/// The rig's tolerance (`[control]` of the rig file).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Lateness past which a tick is late, s.
    pub late_tick_s: f64,
    /// The largest fraction of late ticks that may still arm.
    pub max_late_fraction: f64,
}

/// Fewer ticks than this say too little about the timer to arm a real sled
/// on (at 1 kHz, a fifth of a second).
pub const MIN_TICKS: u64 = 200;

/// The judgement, each with the sentence the operator and the record get.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    Ok(String),
    /// Beyond tolerance, but not enforced (a virtual bus: no sled on it).
    Warn(String),
    /// Beyond tolerance on a real interface: arming is refused.
    Refuse(String),
}

/// Judges `s` against `tol`; `enforce` is true on a real interface.
pub fn judge(s: &TimerSample, tol: &Tolerance, enforce: bool) -> Verdict {
    let late_ms = tol.late_tick_s * 1e3;
    let max_ms = s.max_lateness_ns as f64 * 1e-6;
    if s.ticks < MIN_TICKS {
        let text = format!(
            "control timer: only {} ticks run before arming (at least {MIN_TICKS} are needed to judge it)",
            s.ticks
        );
        return if enforce {
            Verdict::Refuse(text)
        } else {
            Verdict::Warn(text)
        };
    }
    let fraction = s.late_ticks as f64 / s.ticks as f64;
    let figures = format!(
        "{} of {} ticks ({:.2} %) woke more than {late_ms:.2} ms late, worst {max_ms:.2} ms; the rig allows {:.2} %",
        s.late_ticks,
        s.ticks,
        fraction * 100.0,
        tol.max_late_fraction * 100.0
    );
    if fraction <= tol.max_late_fraction {
        Verdict::Ok(format!("control timer: {figures}"))
    } else if enforce {
        Verdict::Refuse(format!(
            "{figures} (the machine is overloaded or paused by its host)"
        ))
    } else {
        Verdict::Warn(format!(
            "control timer: {figures}; a real interface would refuse to arm, a virtual one (no sled on it) only warns"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: Tolerance = Tolerance {
        late_tick_s: 1e-3,
        max_late_fraction: 0.01,
    };

    fn sample(ticks: u64, late_ticks: u64) -> TimerSample {
        TimerSample {
            ticks,
            late_ticks,
            max_lateness_ns: 6_624_000,
        }
    }

    #[test]
    fn a_timer_within_tolerance_arms_on_any_interface() {
        for enforce in [true, false] {
            let v = judge(&sample(3000, 30), &TOL, enforce);
            assert!(
                matches!(&v, Verdict::Ok(t) if t.contains("30 of 3000 ticks (1.00 %)")),
                "{v:?}"
            );
        }
    }

    /// The figures measured here on 2026-12-19: 230 of 5000 deadlines
    /// missed by more than 1 ms (4.6 %), worst 6.6 ms.
    #[test]
    fn a_timer_that_misses_deadlines_is_refused_on_a_real_interface_naming_the_figures() {
        let v = judge(&sample(5000, 230), &TOL, true);
        let Verdict::Refuse(why) = v else {
            panic!("{v:?}")
        };
        for want in [
            "230 of 5000 ticks",
            "4.60 %",
            "1.00 ms late",
            "worst 6.62 ms",
            "allows 1.00 %",
        ] {
            assert!(why.contains(want), "{want:?} not in {why:?}");
        }
    }

    #[test]
    fn on_the_virtual_bus_the_same_timer_only_warns() {
        let v = judge(&sample(5000, 230), &TOL, false);
        assert!(
            matches!(&v, Verdict::Warn(t) if t.contains("4.60 %")),
            "{v:?}"
        );
    }

    #[test]
    fn too_few_ticks_cannot_vouch_for_the_timer() {
        assert!(matches!(
            judge(&sample(50, 0), &TOL, true),
            Verdict::Refuse(_)
        ));
        assert!(matches!(
            judge(&sample(50, 0), &TOL, false),
            Verdict::Warn(_)
        ));
        assert!(matches!(
            judge(&sample(MIN_TICKS, 0), &TOL, true),
            Verdict::Ok(_)
        ));
    }
}
