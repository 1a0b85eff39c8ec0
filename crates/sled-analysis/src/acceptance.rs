//! Pulse acceptance: a measured sled acceleration pulse judged against a
//! test's rule, pass or fail with the numbers.
//!
//! The rule is the catalog's: [`PulseRule::from_acceptance`] takes a
//! `sled_pulse::AcceptanceRule` (for example `far25.562:test2`: the peak must
//! reach 16 g no later than 0.09 s after impact, with a velocity change of at
//! least 44 ft/s, and stay at or above AC 25.562-1B's ideal triangle's rising
//! edge until it peaks). The 14 CFR 25.562 presets build the same rules
//! without a catalog.
//!
//! How each number is measured (the choices a reader of the rule must
//! make, written down):
//!
//! * the pulse is the sled acceleration in g as a positive deceleration
//!   magnitude (docs/architecture.md), filtered as the rule's channel
//!   class asks (CFC 60 for sled acceleration) before it is judged;
//! * "impact" is the onset: the first crossing of the rule's onset level
//!   (0.5 g for the catalog's rules), interpolated; it is also the time zero
//!   of the comparison of curves ([`crate::time_zero`]);
//! * the peak is the largest value after the onset, the rise time is from
//!   the onset to the (first) peak;
//! * ΔV is `g·∫a dt` over the whole pulse: from the zero crossing before the
//!   onset to the zero crossing after the peak (interpolated, trapezoids),
//!   each tail below the onset level reaching out at most a quarter of the
//!   pulse's width above the onset level (so a zero offset in a quiet
//!   pre-shot window or coast is not integrated for a second), flagged when
//!   the cap or the end of the record cuts it. The whole pulse, not the part
//!   above the onset level, because a pulse's ΔV is its whole area: the
//!   catalog's ideal pulses carry exactly their ΔV (the Part 23 ideals carry
//!   just the minimum), and a measured copy of one must not fail by the two
//!   corners below 0.5 g. A whole-record integral is not used either: a
//!   measured sled record ends braked to rest, so it integrates to about 0;
//! * the corridor (lower and upper polylines over time after the onset) is
//!   checked at every sample it spans; a lower bound marked "until peak"
//!   holds only until the pulse's peak, so a pulse that rises at least as
//!   fast as the ideal triangle passes it however it falls; within a
//!   tolerance.

use serde::Serialize;
use sled_pulse::{AcceptanceRule, Corridor, CorridorPoint};

use crate::curve::{Curve, Polarity, TimeZeroRule, time_zero};
use crate::error::{AnalysisError, Result};

/// Standard gravity (m/s² per g), from `sled-units` (the one copy).
pub use sled_units::STANDARD_GRAVITY_MPS2;
/// One international foot (m).
pub const FOOT_M: f64 = 0.3048;
/// How far the tails of a pulse below the onset level may reach, as a
/// fraction of the pulse's width above the onset level.
pub const MAX_TAIL_FRACTION: f64 = 0.25;

/// Over which part of an ideal triangle the measured pulse must be at or
/// above it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvelopeSpan {
    /// Its rising edge, until the measured pulse peaks.
    #[default]
    Rise,
    /// The whole base of the triangle.
    Whole,
}

/// An ideal triangular pulse starting at the onset, as a lower corridor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IdealTriangle {
    pub peak_g: f64,
    pub rise_time_s: f64,
    /// From start to end (s), at least the rise time.
    pub base_s: f64,
    pub span: EnvelopeSpan,
}

impl IdealTriangle {
    /// The triangle's value (g) at `dt_s` after its start.
    pub fn value_g(&self, dt_s: f64) -> f64 {
        if dt_s <= 0.0 || dt_s >= self.base_s {
            0.0
        } else if dt_s <= self.rise_time_s {
            self.peak_g * dt_s / self.rise_time_s
        } else {
            self.peak_g * (self.base_s - dt_s) / (self.base_s - self.rise_time_s)
        }
    }

    /// The triangle as a lower corridor: its rising edge until the pulse
    /// peaks, or the whole triangle.
    pub fn corridor(&self) -> Corridor {
        let p = |t_s, g| CorridorPoint { t_s, g };
        match self.span {
            EnvelopeSpan::Rise => Corridor {
                lower: vec![p(0.0, 0.0), p(self.rise_time_s, self.peak_g)],
                upper: Vec::new(),
                lower_until_peak: true,
            },
            EnvelopeSpan::Whole => Corridor {
                lower: vec![
                    p(0.0, 0.0),
                    p(self.rise_time_s, self.peak_g),
                    p(self.base_s, 0.0),
                ],
                upper: Vec::new(),
                lower_until_peak: false,
            },
        }
    }
}

/// What a sled pulse must do to be accepted: the numbers of a catalog
/// acceptance rule ([`PulseRule::from_acceptance`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PulseRule {
    /// The rule's id (`far25.562:test2`) or name.
    pub name: String,
    /// The peak must reach at least this (g).
    pub min_peak_g: f64,
    /// The peak must come no later than this after the onset (s).
    pub max_rise_time_s: f64,
    /// The velocity change must be at least this (m/s).
    pub min_delta_v_mps: f64,
    /// The level whose first crossing is the onset ("impact"), g.
    pub onset_g: f64,
    /// Bounds over time after the onset, if the rule has them.
    pub corridor: Option<Corridor>,
    /// How far outside the corridor the pulse may be (g).
    pub tolerance_g: f64,
}

impl PulseRule {
    /// The rule a catalog pulse carries (`sled_pulse::Pulse::acceptance`).
    pub fn from_acceptance(rule: &AcceptanceRule) -> Self {
        Self {
            name: rule.id.clone(),
            min_peak_g: rule.peak_g_min,
            max_rise_time_s: rule.rise_time_s_max,
            min_delta_v_mps: rule.delta_v_mps_min,
            onset_g: rule.onset_g,
            corridor: rule.corridor.clone(),
            tolerance_g: 0.0,
        }
    }

    /// 14 CFR 25.562(b)(1), test 1 (the combined down/forward test, floor
    /// canted 30°): 14 g within 0.08 s, ΔV ≥ 35 ft/s; ideal triangle 14 g,
    /// 0.08 s rise, 0.16 s base. The same as the catalog's `far25.562:test1`.
    pub fn cfr_25_562_test_1() -> Self {
        Self::cfr_25_562("far25.562:test1", 14.0, 0.08, 35.0)
    }

    /// 14 CFR 25.562(b)(2), test 2 (longitudinal): 16 g within 0.09 s,
    /// ΔV ≥ 44 ft/s; ideal triangle 16 g, 0.09 s rise, 0.18 s base. The
    /// same as the catalog's `far25.562:test2`.
    pub fn cfr_25_562_test_2() -> Self {
        Self::cfr_25_562("far25.562:test2", 16.0, 0.09, 44.0)
    }

    fn cfr_25_562(name: &str, peak_g: f64, rise_time_s: f64, delta_v_ftps: f64) -> Self {
        let triangle = IdealTriangle {
            peak_g,
            rise_time_s,
            base_s: 2.0 * rise_time_s,
            span: EnvelopeSpan::Rise,
        };
        Self {
            name: name.to_string(),
            min_peak_g: peak_g,
            max_rise_time_s: rise_time_s,
            min_delta_v_mps: delta_v_ftps * FOOT_M,
            onset_g: crate::curve::DEFAULT_TIME_ZERO_THRESHOLD_G,
            corridor: Some(triangle.corridor()),
            tolerance_g: 0.0,
        }
    }

    fn validate(&self) -> Result<()> {
        let positive = [
            ("min_peak_g", self.min_peak_g),
            ("max_rise_time_s", self.max_rise_time_s),
            ("min_delta_v_mps", self.min_delta_v_mps),
            ("onset_g", self.onset_g),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(AnalysisError::InvalidParameter {
                    name,
                    problem: format!("{v} is not a positive number"),
                });
            }
        }
        if !(self.tolerance_g.is_finite() && self.tolerance_g >= 0.0) {
            return Err(AnalysisError::InvalidParameter {
                name: "tolerance_g",
                problem: format!("{} is not a non-negative number", self.tolerance_g),
            });
        }
        if let Some(c) = &self.corridor {
            for (which, line) in [("lower", &c.lower), ("upper", &c.upper)] {
                let finite = line.iter().all(|p| p.t_s.is_finite() && p.g.is_finite());
                let ordered = line.windows(2).all(|w| w[1].t_s >= w[0].t_s);
                if !(finite && ordered) {
                    return Err(AnalysisError::InvalidParameter {
                        name: "corridor",
                        problem: format!(
                            "the {which} bound {line:?} needs finite points in time order"
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Whether a requirement is a floor or a ceiling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Bound {
    AtLeast,
    AtMost,
}

/// One requirement: what was measured, what is required, by how much it
/// passed (positive) or failed (negative).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Criterion {
    pub measured: f64,
    pub required: f64,
    pub bound: Bound,
    pub margin: f64,
    pub passed: bool,
}

impl Criterion {
    fn new(measured: f64, required: f64, bound: Bound) -> Self {
        let margin = match bound {
            Bound::AtLeast => measured - required,
            Bound::AtMost => required - measured,
        };
        Self {
            measured,
            required,
            bound,
            margin,
            passed: margin >= 0.0,
        }
    }
}

/// The measured pulse against the rule's corridor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CorridorCheck {
    /// The largest amount (g) the pulse is below the lower bound where that
    /// applies (negative: above it everywhere; 0 without a lower bound).
    pub worst_shortfall_g: f64,
    /// Where that is (s, on the pulse's clock).
    pub shortfall_at_s: f64,
    /// The largest amount (g) the pulse is above the upper bound (negative:
    /// below it everywhere; 0 without an upper bound).
    pub worst_excess_g: f64,
    /// Where that is (s, on the pulse's clock).
    pub excess_at_s: f64,
    pub tolerance_g: f64,
    /// The record covers every part of the bounds that applies.
    pub covered: bool,
    pub passed: bool,
}

/// A pulse judged against a rule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PulseAcceptance {
    pub rule: String,
    /// The onset ("impact", time zero) on the pulse's clock (s).
    pub time_zero_s: f64,
    /// The peak's time on the pulse's clock (s).
    pub peak_time_s: f64,
    /// The first return below the onset level after the peak (s).
    pub onset_end_s: f64,
    /// Start and end of the ΔV integration on the pulse's clock (s).
    pub pulse_start_s: f64,
    pub pulse_end_s: f64,
    /// The tail before the onset was cut at [`MAX_TAIL_FRACTION`] of the
    /// pulse's width (or by the start of the record) before it reached 0 g.
    pub pulse_start_cut: bool,
    /// The tail after the peak was cut before it reached 0 g.
    pub pulse_end_cut: bool,
    /// The pulse had not come back below the onset level by the end of the
    /// record; ΔV and the width are then up to the end of the record.
    pub pulse_end_is_record_end: bool,
    pub peak_g: Criterion,
    pub rise_time_s: Criterion,
    pub delta_v_mps: Criterion,
    pub corridor: Option<CorridorCheck>,
    pub passed: bool,
}

/// Judges a measured sled pulse (g, positive deceleration magnitude,
/// already filtered) against `rule`.
pub fn judge_pulse(pulse_g: Curve<'_>, rule: &PulseRule) -> Result<PulseAcceptance> {
    rule.validate()?;
    let zero = TimeZeroRule {
        threshold_g: rule.onset_g,
        polarity: Polarity::Positive,
    };
    let t0 = time_zero(pulse_g, &zero)?;
    let (t, a) = (pulse_g.time_s(), pulse_g.values());
    let last_s = t[t.len() - 1];
    // First sample after the onset; the crossing lies before it.
    let first = t.partition_point(|&x| x <= t0);
    let mut peak_index = first;
    for i in first..a.len() {
        if a[i] > a[peak_index] {
            peak_index = i;
        }
    }
    let (peak_g, peak_time_s) = (a[peak_index], t[peak_index]);

    let below = (peak_index + 1..a.len()).find(|&i| a[i] < rule.onset_g);
    let (onset_end_s, pulse_end_is_record_end) = match below {
        Some(i) => (crossing(t, a, i - 1, i, rule.onset_g), false),
        None => (last_s, true),
    };
    let reach = MAX_TAIL_FRACTION * (onset_end_s - t0);

    // The tails down to 0 g, each at most `reach` long.
    let earliest = (t0 - reach).max(t[0]);
    let (pulse_start_s, pulse_start_cut) = match (0..first).rev().find(|&i| a[i] <= 0.0) {
        Some(i) if i + 1 < a.len() => {
            let z = crossing(t, a, i, i + 1, 0.0);
            if z >= earliest {
                (z, false)
            } else {
                (earliest, true)
            }
        }
        _ => (earliest, true),
    };
    let latest = (onset_end_s + reach).min(last_s);
    let (pulse_end_s, pulse_end_cut) = if pulse_end_is_record_end {
        (last_s, true)
    } else {
        match (peak_index + 1..a.len()).find(|&i| a[i] <= 0.0) {
            Some(i) => {
                let z = crossing(t, a, i - 1, i, 0.0);
                if z <= latest {
                    (z, false)
                } else {
                    (latest, true)
                }
            }
            None => (latest, true),
        }
    };
    let delta_v_mps = STANDARD_GRAVITY_MPS2 * integrate(pulse_g, pulse_start_s, pulse_end_s);

    let corridor = rule
        .corridor
        .as_ref()
        .map(|c| check_corridor(pulse_g, c, t0, peak_time_s, rule.tolerance_g));

    let peak = Criterion::new(peak_g, rule.min_peak_g, Bound::AtLeast);
    let rise = Criterion::new(peak_time_s - t0, rule.max_rise_time_s, Bound::AtMost);
    let dv = Criterion::new(delta_v_mps, rule.min_delta_v_mps, Bound::AtLeast);
    let passed = peak.passed && rise.passed && dv.passed && corridor.is_none_or(|c| c.passed);
    Ok(PulseAcceptance {
        rule: rule.name.clone(),
        time_zero_s: t0,
        peak_time_s,
        onset_end_s,
        pulse_start_s,
        pulse_end_s,
        pulse_start_cut,
        pulse_end_cut,
        pulse_end_is_record_end,
        peak_g: peak,
        rise_time_s: rise,
        delta_v_mps: dv,
        corridor,
        passed,
    })
}

/// Where the line from sample `i` to sample `j` crosses `level`.
fn crossing(t: &[f64], a: &[f64], i: usize, j: usize, level: f64) -> f64 {
    let (x0, x1) = (a[i], a[j]);
    if x1 == x0 {
        return t[j];
    }
    let w = ((level - x0) / (x1 - x0)).clamp(0.0, 1.0);
    t[i] + (t[j] - t[i]) * w
}

/// The polyline's value at `dt_s`, `None` outside its span.
fn polyline(points: &[CorridorPoint], dt_s: f64) -> Option<f64> {
    let (first, last) = (points.first()?, points.last()?);
    if dt_s < first.t_s || dt_s > last.t_s {
        return None;
    }
    for w in points.windows(2) {
        if dt_s >= w[0].t_s && dt_s <= w[1].t_s {
            let span = w[1].t_s - w[0].t_s;
            if span <= 0.0 {
                return Some(w[0].g.max(w[1].g));
            }
            return Some(w[0].g + (w[1].g - w[0].g) * (dt_s - w[0].t_s) / span);
        }
    }
    Some(first.g)
}

fn check_corridor(
    pulse_g: Curve<'_>,
    c: &Corridor,
    t0: f64,
    peak_time_s: f64,
    tolerance_g: f64,
) -> CorridorCheck {
    let (t, a) = (pulse_g.time_s(), pulse_g.values());
    let last_s = t[t.len() - 1];
    // Absolute end of each bound's span (the lower one stops at the peak when asked).
    let lower_end = c.lower.last().map(|p| {
        let end = t0 + p.t_s;
        if c.lower_until_peak {
            end.min(peak_time_s)
        } else {
            end
        }
    });
    let upper_end = c.upper.last().map(|p| t0 + p.t_s);
    let covered = lower_end.is_none_or(|e| e <= last_s) && upper_end.is_none_or(|e| e <= last_s);
    let mut shortfall = (f64::NEG_INFINITY, t0);
    let mut excess = (f64::NEG_INFINITY, t0);
    let mut consider = |time: f64, value: f64| {
        let dt = time - t0;
        if lower_end.is_some_and(|e| time <= e)
            && let Some(lo) = polyline(&c.lower, dt)
            && lo - value > shortfall.0
        {
            shortfall = (lo - value, time);
        }
        if let Some(hi) = polyline(&c.upper, dt)
            && value - hi > excess.0
        {
            excess = (value - hi, time);
        }
    };
    for (&time, &value) in t.iter().zip(a).filter(|&(&time, _)| time >= t0) {
        consider(time, value);
    }
    // The ends of the spans fall between samples: check them there too.
    for end in [lower_end, upper_end].into_iter().flatten() {
        if let Some(v) = pulse_g.value_at(end) {
            consider(end, v);
        }
    }
    let finish = |(worst, at): (f64, f64), present: bool| {
        if present && worst > f64::NEG_INFINITY {
            (worst, at)
        } else {
            (0.0, t0)
        }
    };
    let (worst_shortfall_g, shortfall_at_s) = finish(shortfall, !c.lower.is_empty());
    let (worst_excess_g, excess_at_s) = finish(excess, !c.upper.is_empty());
    CorridorCheck {
        worst_shortfall_g,
        shortfall_at_s,
        worst_excess_g,
        excess_at_s,
        tolerance_g,
        covered,
        passed: covered && worst_shortfall_g <= tolerance_g && worst_excess_g <= tolerance_g,
    }
}

/// `∫ v dt` from `from_s` to `to_s` (both on the curve) by trapezoids, the
/// end values interpolated.
fn integrate(curve: Curve<'_>, from_s: f64, to_s: f64) -> f64 {
    let (t, v) = (curve.time_s(), curve.values());
    let (Some(v_from), Some(v_to)) = (curve.value_at(from_s), curve.value_at(to_s)) else {
        return 0.0;
    };
    let mut sum = 0.0;
    let (mut t_prev, mut v_prev) = (from_s, v_from);
    for (&ti, &vi) in t.iter().zip(v).filter(|&(&ti, _)| ti > from_s && ti < to_s) {
        sum += 0.5 * (vi + v_prev) * (ti - t_prev);
        t_prev = ti;
        v_prev = vi;
    }
    sum + 0.5 * (v_to + v_prev) * (to_s - t_prev)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sampled triangle pulse starting at `start_s`, with a little
    /// pre-pulse quiet.
    fn triangle(
        peak_g: f64,
        rise_s: f64,
        base_s: f64,
        start_s: f64,
        fs: f64,
        len_s: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let tri = IdealTriangle {
            peak_g,
            rise_time_s: rise_s,
            base_s,
            span: EnvelopeSpan::Rise,
        };
        let n = (len_s * fs) as usize;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / fs).collect();
        let a = t.iter().map(|&x| tri.value_g(x - start_s)).collect();
        (t, a)
    }

    #[test]
    fn a_generous_pulse_passes_test_2_with_its_numbers() {
        // 17 g at 0.085 s, base 0.19 s: ΔV = ½·17·g·0.19 = 15.84 m/s.
        let (t, a) = triangle(17.0, 0.085, 0.19, 0.01, 10_000.0, 0.3);
        let c = Curve::new(&t, &a).unwrap();
        let r = judge_pulse(c, &PulseRule::cfr_25_562_test_2()).unwrap();
        assert!(r.passed, "{r:#?}");
        // Time zero where the triangle reaches 0.5 g.
        assert!((r.time_zero_s - (0.01 + 0.085 * 0.5 / 17.0)).abs() < 1e-9);
        assert!((r.peak_g.measured - 17.0).abs() < 1e-9);
        assert!((r.rise_time_s.measured - (0.085 - 0.085 * 0.5 / 17.0)).abs() < 1e-9);
        // The whole triangle, zero to zero: its exact area (the corners
        // sit on samples, so trapezoids are exact).
        assert!((r.pulse_start_s - 0.01).abs() < 1e-9 && (r.pulse_end_s - 0.2).abs() < 1e-9);
        let full = 0.5 * 17.0 * 0.19;
        assert!((r.delta_v_mps.measured - STANDARD_GRAVITY_MPS2 * full).abs() < 1e-9);
        assert!(!r.pulse_end_is_record_end && !r.pulse_start_cut && !r.pulse_end_cut);
        let corridor = r.corridor.unwrap();
        assert!(
            corridor.passed && corridor.covered && corridor.worst_shortfall_g < 0.0,
            "{corridor:?}"
        );
    }

    #[test]
    fn a_slow_weak_pulse_fails_each_criterion_and_the_corridor() {
        // 15 g at 0.12 s, base 0.2 s: too low, too late, ΔV 14.7 m/s passes.
        let (t, a) = triangle(15.0, 0.12, 0.2, 0.01, 10_000.0, 0.3);
        let c = Curve::new(&t, &a).unwrap();
        let r = judge_pulse(c, &PulseRule::cfr_25_562_test_2()).unwrap();
        assert!(!r.passed);
        assert!(!r.peak_g.passed && (r.peak_g.margin + 1.0).abs() < 1e-9);
        assert!(!r.rise_time_s.passed);
        assert!(r.delta_v_mps.passed);
        let corridor = r.corridor.unwrap();
        assert!(!corridor.passed && corridor.worst_shortfall_g > 0.0);
        // The largest shortfall is at the ideal triangle's peak, 0.09 s after time zero.
        assert!(
            (corridor.shortfall_at_s - (r.time_zero_s + 0.09)).abs() < 1e-9,
            "{corridor:?}"
        );
    }

    #[test]
    fn a_pulse_cut_off_by_the_record_is_flagged() {
        let (t, a) = triangle(16.5, 0.08, 0.3, 0.01, 10_000.0, 0.2);
        let c = Curve::new(&t, &a).unwrap();
        let r = judge_pulse(c, &PulseRule::cfr_25_562_test_2()).unwrap();
        assert!(r.pulse_end_is_record_end && r.pulse_end_cut);
        assert!((r.pulse_end_s - t[t.len() - 1]).abs() < 1e-12);
    }

    #[test]
    fn an_offset_before_and_after_the_pulse_is_not_integrated() {
        // The same triangle riding on +0.2 g (a bad zero): the tails stop at
        // a quarter of the width above 0.5 g instead of running through the
        // whole quiet window.
        let (t, mut a) = triangle(17.0, 0.085, 0.19, 0.5, 10_000.0, 1.5);
        a.iter_mut().for_each(|x| *x += 0.2);
        let c = Curve::new(&t, &a).unwrap();
        let r = judge_pulse(c, &PulseRule::cfr_25_562_test_2()).unwrap();
        assert!(r.pulse_start_cut && r.pulse_end_cut, "{r:#?}");
        let width = r.onset_end_s - r.time_zero_s;
        assert!((r.time_zero_s - r.pulse_start_s - 0.25 * width).abs() < 1e-9);
        assert!((r.pulse_end_s - r.onset_end_s - 0.25 * width).abs() < 1e-9);
        // The area is the triangle's plus the offset over 1.5 widths, not 1.5 s of it.
        let expected = 0.5 * 17.0 * 0.19 + 0.2 * (r.pulse_end_s - r.pulse_start_s);
        assert!(
            (r.delta_v_mps.measured / STANDARD_GRAVITY_MPS2 - expected).abs() < 0.02,
            "{} against {expected}",
            r.delta_v_mps.measured / STANDARD_GRAVITY_MPS2
        );
    }

    #[test]
    fn an_upper_bound_is_checked() {
        let mut rule = PulseRule::cfr_25_562_test_2();
        rule.corridor = Some(Corridor {
            lower: Vec::new(),
            upper: vec![
                CorridorPoint { t_s: 0.0, g: 20.0 },
                CorridorPoint { t_s: 0.2, g: 20.0 },
            ],
            lower_until_peak: false,
        });
        let (t, a) = triangle(21.0, 0.085, 0.19, 0.01, 10_000.0, 0.3);
        let r = judge_pulse(Curve::new(&t, &a).unwrap(), &rule).unwrap();
        let c = r.corridor.unwrap();
        assert!(!c.passed && (c.worst_excess_g - 1.0).abs() < 1e-9, "{c:?}");
        assert_eq!(c.worst_shortfall_g, 0.0);
        rule.tolerance_g = 1.0;
        let r = judge_pulse(Curve::new(&t, &a).unwrap(), &rule).unwrap();
        assert!(r.corridor.unwrap().passed);
    }

    #[test]
    fn rule_presets_carry_the_regulation_numbers() {
        let r1 = PulseRule::cfr_25_562_test_1();
        assert_eq!((r1.min_peak_g, r1.max_rise_time_s), (14.0, 0.08));
        assert!((r1.min_delta_v_mps - 10.668).abs() < 1e-9);
        let r2 = PulseRule::cfr_25_562_test_2();
        assert!((r2.min_delta_v_mps - 13.4112).abs() < 1e-9);
        assert_eq!(r2.onset_g, 0.5);
        let lower = &r2.corridor.as_ref().unwrap().lower;
        assert_eq!((lower[1].t_s, lower[1].g), (0.09, 16.0));
        let mut bad = PulseRule::cfr_25_562_test_2();
        bad.min_peak_g = 0.0;
        let (t, a) = triangle(17.0, 0.085, 0.19, 0.01, 10_000.0, 0.3);
        assert!(judge_pulse(Curve::new(&t, &a).unwrap(), &bad).is_err());
        let mut unordered = PulseRule::cfr_25_562_test_2();
        unordered.corridor.as_mut().unwrap().lower.reverse();
        assert!(judge_pulse(Curve::new(&t, &a).unwrap(), &unordered).is_err());
    }

    #[test]
    fn the_whole_triangle_as_a_lower_bound() {
        let tri = IdealTriangle {
            peak_g: 16.0,
            rise_time_s: 0.09,
            base_s: 0.18,
            span: EnvelopeSpan::Whole,
        };
        let mut rule = PulseRule::cfr_25_562_test_2();
        rule.corridor = Some(tri.corridor());
        // An early peak that falls away faster than the triangle fails the whole-base check.
        let (t, a) = triangle(17.0, 0.05, 0.15, 0.01, 10_000.0, 0.3);
        let r = judge_pulse(Curve::new(&t, &a).unwrap(), &rule).unwrap();
        assert!(!r.corridor.unwrap().passed);
        rule.corridor = Some(
            IdealTriangle {
                span: EnvelopeSpan::Rise,
                ..tri
            }
            .corridor(),
        );
        let r = judge_pulse(Curve::new(&t, &a).unwrap(), &rule).unwrap();
        assert!(r.corridor.unwrap().passed);
    }
}
