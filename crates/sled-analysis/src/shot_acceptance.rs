//! Judging the measured sled pulse after a shot: the one evaluator the host
//! (its post-shot verdict, `sledctl tune`) and the report both call, so the
//! run's summary and the report of the same shot always agree.
//!
//! The measured sled acceleration (the sled node's `SLED_Motion`, on the
//! host clock) is resampled onto a uniform grid at the control rate, filtered
//! at CFC 60 (SAE J211-1 for sled acceleration; `sled_analysis::filter_cfc`)
//! and judged:
//!
//! - against the test's **regulatory rule** when it has one (the test's
//!   `acceptance`, else the pulse's own, e.g. `far25.562:test2`), through
//!   `sled_analysis::judge_pulse` (peak, rise time, ΔV, ideal triangle);
//! - otherwise against a **tracking rule** around the target pulse (the
//!   report's Figure 17 pulses have no regulatory rule): the peak and the ΔV
//!   within ±5 % of the target's and the time of the peak within 10 ms of
//!   the target's, each counted from the pulse's own time zero (the first
//!   0.5 g crossing). This is what `sledctl tune` learns towards.

use serde::Serialize;
use sled_pulse::{AcceptanceRule, Shape};
use sled_units::STANDARD_GRAVITY_MPS2 as G;

use crate::curve::{TimeBase, resample_linear};
use crate::error::{AnalysisError, Result};
use crate::{
    Cfc, Curve, FilterOptions, PulseRule, TimeZeroRule, filter_cfc, judge_pulse, time_zero,
};

/// Tolerances of the tracking rule.
pub const TRACK_PEAK_FRACTION: f64 = 0.05;
pub const TRACK_DELTA_V_FRACTION: f64 = 0.05;
pub const TRACK_PEAK_TIME_S: f64 = 0.010;

/// What a measured pulse is judged by.
#[derive(Debug, Clone, PartialEq)]
pub enum Acceptance {
    /// A regulatory rule (from the catalog).
    Rule(AcceptanceRule),
    /// The target pulse within the tracking tolerances.
    Tracking {
        pulse_id: String,
        peak_g: f64,
        /// Onset (0.5 g) to peak, s.
        peak_after_onset_s: f64,
        delta_v_mps: f64,
    },
}

impl Acceptance {
    /// The test's rule if it names one, else the pulse's own, else tracking
    /// of the target shape.
    pub fn choose(rule: Option<AcceptanceRule>, pulse_id: &str, target: &Shape) -> Acceptance {
        match rule {
            Some(r) => Acceptance::Rule(r),
            None => {
                let (t_peak, peak) = target.peak();
                let dt = 1e-5;
                let onset = (0..)
                    .map(|k| k as f64 * dt)
                    .take_while(|t| *t <= t_peak)
                    .find(|t| target.accel_g(*t) >= 0.5)
                    .unwrap_or(0.0);
                Acceptance::Tracking {
                    pulse_id: pulse_id.to_string(),
                    peak_g: peak,
                    peak_after_onset_s: t_peak - onset,
                    delta_v_mps: target.delta_v_mps(),
                }
            }
        }
    }

    /// A name for people.
    pub fn name(&self) -> String {
        match self {
            Acceptance::Rule(r) => r.id.clone(),
            Acceptance::Tracking { pulse_id, .. } => format!(
                "tracking of {pulse_id} (peak and ΔV within ±{:.0} %, peak time within {:.0} ms)",
                TRACK_PEAK_FRACTION * 100.0,
                TRACK_PEAK_TIME_S * 1e3
            ),
        }
    }
}

/// One requirement and how it came out.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub name: String,
    pub measured: String,
    pub required: String,
    pub ok: bool,
}

/// The measured pulse judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub rule: String,
    pub passed: bool,
    pub peak_g: f64,
    /// Time zero to peak, s.
    pub rise_time_s: f64,
    pub delta_v_mps: f64,
    pub checks: Vec<Check>,
    /// Why the measured data are not valid for acceptance (too many missing samples:
    /// `invalid: N samples missing on X`); never `passed` then.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub invalid: Option<String>,
    /// A regulatory rule's full result (criteria with margins, corridor,
    /// the pulse's span), for the report's table; `None` for tracking.
    #[serde(skip)]
    pub detail: Option<crate::PulseAcceptance>,
}

impl Verdict {
    /// Marks the verdict invalid: whatever the checks say, the shot does not pass on data
    /// that are not there.
    pub fn mark_invalid(&mut self, why: String) {
        self.passed = false;
        self.invalid = Some(why);
    }

    /// `pass`, `FAIL` or `INVALID`, for people.
    pub fn word(&self) -> &'static str {
        match (&self.invalid, self.passed) {
            (Some(_), _) => "INVALID",
            (None, true) => "pass",
            (None, false) => "FAIL",
        }
    }
}

/// The measured sled acceleration (s from fire, m/s²) on a uniform grid of
/// `dt_s`, in g, CFC 60 filtered: `(t0_s, dt_s, values_g)`.
pub fn filtered_pulse_g(samples: &[(f64, f64)], dt_s: f64) -> Result<(f64, Vec<f64>)> {
    let mut s: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|(t, a)| t.is_finite() && a.is_finite())
        .collect();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    s.dedup_by(|a, b| a.0 <= b.0);
    if s.len() < 16 {
        return Err(AnalysisError::TooShort {
            what: "the measured sled acceleration (nothing to judge)",
            needed: 16,
            got: s.len(),
        });
    }
    let t: Vec<f64> = s.iter().map(|p| p.0).collect();
    let g: Vec<f64> = s.iter().map(|p| p.1 / G).collect();
    let curve = Curve::new(&t, &g)?;
    let base = TimeBase::spanning(t[0], t[t.len() - 1], dt_s)?;
    let uniform = resample_linear(curve, 0.0, &base)?;
    let f = filter_cfc(
        &uniform,
        1.0 / dt_s,
        Cfc::new(60.0)?,
        &FilterOptions::default(),
    )?;
    Ok((base.start_s, f.values))
}

/// What a shot of `pulse` is judged by: the test's rule if it names one,
/// else the pulse's own (a regulatory pulse), else tracking of its shape.
/// The host's plan and the report both choose here.
pub fn for_pulse(test_rule: Option<AcceptanceRule>, pulse: &sled_pulse::Pulse) -> Acceptance {
    Acceptance::choose(
        test_rule.or_else(|| pulse.acceptance.clone()),
        &pulse.id,
        &pulse.shape,
    )
}

/// Judges the measured pulse.
pub fn judge(acceptance: &Acceptance, samples: &[(f64, f64)], dt_s: f64) -> Result<Verdict> {
    let (t0, g) = filtered_pulse_g(samples, dt_s)?;
    let t: Vec<f64> = (0..g.len()).map(|k| t0 + k as f64 * dt_s).collect();
    let curve = Curve::new(&t, &g)?;
    match acceptance {
        Acceptance::Rule(r) => {
            let rule = PulseRule::from_acceptance(r);
            let a = judge_pulse(curve, &rule)?;
            let mut checks = vec![
                Check {
                    name: "peak".into(),
                    measured: format!("{:.2} g", a.peak_g.measured),
                    required: format!("≥ {:.2} g", a.peak_g.required),
                    ok: a.peak_g.passed,
                },
                Check {
                    name: "rise time".into(),
                    measured: format!("{:.4} s", a.rise_time_s.measured),
                    required: format!("≤ {:.4} s", a.rise_time_s.required),
                    ok: a.rise_time_s.passed,
                },
                Check {
                    name: "ΔV".into(),
                    measured: format!("{:.3} m/s", a.delta_v_mps.measured),
                    required: format!("≥ {:.3} m/s", a.delta_v_mps.required),
                    ok: a.delta_v_mps.passed,
                },
            ];
            if let Some(c) = a.corridor {
                checks.push(Check {
                    name: "corridor".into(),
                    measured: format!(
                        "worst shortfall {:.2} g, worst excess {:.2} g",
                        c.worst_shortfall_g, c.worst_excess_g
                    ),
                    required: format!("≤ {:.2} g", c.tolerance_g),
                    ok: c.passed,
                });
            }
            Ok(Verdict {
                rule: r.id.clone(),
                passed: a.passed,
                peak_g: a.peak_g.measured,
                rise_time_s: a.rise_time_s.measured,
                delta_v_mps: a.delta_v_mps.measured,
                checks,
                invalid: None,
                detail: Some(a),
            })
        }
        Acceptance::Tracking {
            peak_g,
            peak_after_onset_s,
            delta_v_mps,
            ..
        } => {
            let zero = TimeZeroRule::default();
            let tz = time_zero(curve, &zero)?;
            // Peak after time zero; ΔV over the whole pulse (to the return
            // below the threshold), as judge_pulse integrates it.
            let rule = PulseRule {
                name: acceptance.name(),
                min_peak_g: peak_g * (1.0 - TRACK_PEAK_FRACTION),
                max_rise_time_s: peak_after_onset_s + TRACK_PEAK_TIME_S,
                min_delta_v_mps: delta_v_mps * (1.0 - TRACK_DELTA_V_FRACTION),
                onset_g: zero.threshold_g,
                corridor: None,
                tolerance_g: 0.0,
            };
            let a = judge_pulse(curve, &rule)?;
            let m_peak = a.peak_g.measured;
            let m_rise = a.peak_time_s - tz;
            let m_dv = a.delta_v_mps.measured;
            let within = |m: f64, target: f64, frac: f64| (m - target).abs() <= frac * target.abs();
            let checks = vec![
                Check {
                    name: "peak".into(),
                    measured: format!("{m_peak:.2} g"),
                    required: format!("{peak_g:.2} g ± {:.0} %", TRACK_PEAK_FRACTION * 100.0),
                    ok: within(m_peak, *peak_g, TRACK_PEAK_FRACTION),
                },
                Check {
                    name: "peak time".into(),
                    measured: format!("{m_rise:.4} s after onset"),
                    required: format!("{peak_after_onset_s:.4} s ± {TRACK_PEAK_TIME_S:.3} s"),
                    ok: (m_rise - peak_after_onset_s).abs() <= TRACK_PEAK_TIME_S,
                },
                Check {
                    name: "ΔV".into(),
                    measured: format!("{m_dv:.3} m/s"),
                    required: format!(
                        "{delta_v_mps:.3} m/s ± {:.0} %",
                        TRACK_DELTA_V_FRACTION * 100.0
                    ),
                    ok: within(m_dv, *delta_v_mps, TRACK_DELTA_V_FRACTION),
                },
            ];
            Ok(Verdict {
                rule: acceptance.name(),
                passed: checks.iter().all(|c| c.ok),
                peak_g: m_peak,
                rise_time_s: m_rise,
                delta_v_mps: m_dv,
                checks,
                invalid: None,
                detail: None,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn sampled(shape: &Shape, scale: f64, delay_s: f64) -> Vec<(f64, f64)> {
        (0..1200)
            .map(|k| {
                let t = k as f64 * 1e-3 - 0.2;
                (t, scale * shape.accel_g(t - delay_s) * G)
            })
            .collect()
    }

    #[test]
    fn tracking_passes_the_target_and_fails_a_weak_pulse() {
        let shape = Shape::triangle(20.0, 0.2);
        let acc = Acceptance::choose(None, "fig17:3", &shape);
        let ok = judge(&acc, &sampled(&shape, 1.0, 0.5), 1e-3).unwrap();
        assert!(ok.passed, "{ok:#?}");
        assert!((ok.delta_v_mps - shape.delta_v_mps()).abs() < 0.02 * shape.delta_v_mps());
        let weak = judge(&acc, &sampled(&shape, 0.9, 0.5), 1e-3).unwrap();
        assert!(!weak.passed);
        let failed: Vec<&str> = weak
            .checks
            .iter()
            .filter(|c| !c.ok)
            .map(|c| c.name.as_str())
            .collect();
        assert!(
            failed.contains(&"peak") && failed.contains(&"ΔV"),
            "{failed:?}"
        );
        // Too strong fails too: tracking is two-sided.
        assert!(
            !judge(&acc, &sampled(&shape, 1.1, 0.5), 1e-3)
                .unwrap()
                .passed
        );
    }

    #[test]
    fn a_regulatory_rule_is_judged_by_sled_analysis() {
        let catalog = sled_config::builtin::catalog().unwrap();
        let p = catalog.resolve("far25.562:test2").unwrap();
        let acc = Acceptance::choose(p.acceptance.clone(), &p.id, &p.shape);
        assert!(matches!(acc, Acceptance::Rule(_)));
        let strong = Shape::triangle(18.0, 0.18);
        let v = judge(&acc, &sampled(&strong, 1.0, 0.5), 1e-3).unwrap();
        assert!(v.passed, "{v:#?}");
        let v = judge(&acc, &sampled(&strong, 0.8, 0.5), 1e-3).unwrap();
        assert!(!v.passed);
        assert!(v.checks.iter().any(|c| c.name == "peak" && !c.ok));
    }

    #[test]
    fn too_few_samples_is_an_error() {
        let acc = Acceptance::choose(None, "x", &Shape::triangle(20.0, 0.2));
        assert!(judge(&acc, &[(0.0, 1.0)], 1e-3).is_err());
    }
}
