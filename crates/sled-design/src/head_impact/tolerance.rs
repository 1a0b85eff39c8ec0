//! The human-tolerance limit of Chapter 4: the Wayne State concussion
//! tolerance curve (average head acceleration against pulse duration) and
//! the report's "triangular pulse" lower line.
//!
//! **The curve.** Gurdjian, E. S., Roberts, V. L. and Thomas, L. M. (1966),
//! "Tolerance curves of acceleration and intracranial pressure and protective
//! index in experimental head injury", J. Trauma 6(5):600–604,
//! doi:10.1097/00005373-196609000-00005 (the report's references 2 and 3 are
//! Gurdjian's and Lissner's). We did not find, through the search tool, a
//! numeric digitisation of that curve whose source we could name; the one
//! table we found (an unattributed script) lies about twice above the curve's
//! standard representation at 10–30 ms, so we did not use it. We use instead
//! the published analytic representation of the curve by Gadd (1966, "Use of a
//! weighted-impulse criterion for estimating injury hazard", SAE 660793):
//! the severity index ∫a^2.5 dt = 1000 fits the Wayne State curve from 2.5 to
//! 50 ms, i.e. for a pulse of constant acceleration `a_WSTC(T) =
//! (1000 / T)^0.4` G with T in seconds. Below 2.5 ms we keep the power law;
//! beyond 50 ms we hold the 50-ms value (the curve flattens there).
//!
//! **The lower line.** The report plots two lines and designs to the lower
//! one, "the human tolerance limit based on average acceleration of a
//! triangular pulse", and it states one point on it: 62 G at 13.6 ms (foam 3,
//! 6 in, k = 1.5). Its pulses rise to a maximum and drop to zero (the report
//! ends them when the relative velocity reaches zero), so they are roughly
//! right triangles whose average is half their peak. Reading the Wayne State
//! ordinate as the peak of such a pulse puts the lower line at 0.5 × the
//! curve; equating Gadd's severity index of a triangle with that of the
//! constant pulse puts it at 3.5^0.4 / 2 = 0.825 × the curve. The report's own
//! point lies at 0.70 × the curve, between the two; we take the lower line as
//! `factor × a_WSTC(T)` with the factor fitted to that one stated point
//! (the default), and offer the two readings above and the curve itself.

use serde::Serialize;

use crate::{DesignError, positive};

/// The point the report states on its lower tolerance line: (13.6 ms, 62 G).
pub const REPORT_LOWER_LINE_POINT: (f64, f64) = (0.0136, 62.0);

/// Gadd's severity-index threshold that represents the Wayne State curve.
pub const GADD_SEVERITY_INDEX: f64 = 1000.0;

/// Durations over which Gadd fitted the Wayne State curve, s.
pub const GADD_FIT_RANGE_S: (f64, f64) = (0.0025, 0.050);

/// The Wayne State curve as represented by Gadd (1966): the tolerable
/// average acceleration of a pulse of `duration_s`, in G.
pub fn wayne_state_g(duration_s: f64) -> f64 {
    let t = duration_s.min(GADD_FIT_RANGE_S.1);
    (GADD_SEVERITY_INDEX / t).powf(0.4)
}

/// Which reading of the report's tolerance line to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToleranceLine {
    /// The report's lower line, fitted to its stated point (62 G at 13.6 ms).
    ReportLower,
    /// The Wayne State curve itself (the upper line).
    WayneState,
    /// Half the curve: the curve read as the peak of a triangular pulse.
    TriangleHalf,
    /// The triangle with Gadd's severity index equal to the constant pulse's.
    TriangleEqualSeverity,
}

impl ToleranceLine {
    /// The names, as `sledctl design head-impact --tolerance` spells them.
    pub const NAMES: [(&'static str, ToleranceLine); 4] = [
        ("report-lower", ToleranceLine::ReportLower),
        ("wayne-state", ToleranceLine::WayneState),
        ("triangle-half", ToleranceLine::TriangleHalf),
        (
            "triangle-equal-severity",
            ToleranceLine::TriangleEqualSeverity,
        ),
    ];

    /// One line saying what the line is, for a command's help.
    pub fn help(self) -> &'static str {
        match self {
            ToleranceLine::ReportLower => {
                "The report's lower line, through its stated 62 G at 13.6 ms"
            }
            ToleranceLine::WayneState => {
                "The Wayne State curve itself (Gadd's SI = 1000 representation)"
            }
            ToleranceLine::TriangleHalf => {
                "Half the curve (curve read as the peak of a triangular pulse)"
            }
            ToleranceLine::TriangleEqualSeverity => {
                "The triangle with the same Gadd severity index as the constant pulse"
            }
        }
    }
}

/// A tolerance limit: `factor × a_WSTC(T)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ToleranceCurve {
    /// Which reading this is (for reports).
    pub line: Option<ToleranceLine>,
    /// Multiplier on the Wayne State curve.
    pub factor: f64,
}

impl Default for ToleranceCurve {
    fn default() -> Self {
        ToleranceCurve::from_line(ToleranceLine::ReportLower)
    }
}

impl ToleranceCurve {
    /// One of the named readings.
    pub fn from_line(line: ToleranceLine) -> Self {
        let factor = match line {
            ToleranceLine::ReportLower => {
                let (t, g) = REPORT_LOWER_LINE_POINT;
                g / wayne_state_g(t)
            }
            ToleranceLine::WayneState => 1.0,
            ToleranceLine::TriangleHalf => 0.5,
            ToleranceLine::TriangleEqualSeverity => 3.5f64.powf(0.4) / 2.0,
        };
        ToleranceCurve {
            line: Some(line),
            factor,
        }
    }

    /// A custom multiplier on the Wayne State curve.
    pub fn with_factor(factor: f64) -> Result<Self, DesignError> {
        Ok(ToleranceCurve {
            line: None,
            factor: positive("tolerance factor", "", factor)?,
        })
    }

    /// The tolerable average deceleration for a pulse of `duration_s`, G.
    pub fn limit_g(&self, duration_s: f64) -> f64 {
        self.factor * wayne_state_g(duration_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerance_lines_are_named_and_described() {
        let names: Vec<&str> = ToleranceLine::NAMES.iter().map(|(n, _)| *n).collect();
        assert_eq!(
            names,
            [
                "report-lower",
                "wayne-state",
                "triangle-half",
                "triangle-equal-severity"
            ]
        );
        assert_eq!(
            ToleranceLine::NAMES[3].1,
            ToleranceLine::TriangleEqualSeverity
        );
        assert!(
            ToleranceLine::WayneState
                .help()
                .starts_with("The Wayne State curve")
        );
    }

    #[test]
    fn gadd_representation() {
        // (1000 / 0.010)^0.4 = 100 G at 10 ms.
        assert!((wayne_state_g(0.010) - 100.0).abs() < 1e-9);
        // Flat beyond 50 ms.
        assert_eq!(wayne_state_g(0.2), wayne_state_g(0.05));
        // Severity index of a constant pulse on the curve is 1000.
        let t: f64 = 0.004;
        assert!((wayne_state_g(t).powf(2.5) * t - 1000.0).abs() < 1e-6);
    }

    #[test]
    fn report_lower_line_passes_through_its_stated_point() {
        let tol = ToleranceCurve::default();
        assert!((tol.limit_g(0.0136) - 62.0).abs() < 1e-9);
        // It lies between the two triangle readings.
        let half = ToleranceCurve::from_line(ToleranceLine::TriangleHalf).factor;
        let equal = ToleranceCurve::from_line(ToleranceLine::TriangleEqualSeverity).factor;
        assert!(
            half < tol.factor && tol.factor < equal,
            "{half} {} {equal}",
            tol.factor
        );
        assert!((tol.factor - 0.70).abs() < 0.01, "{}", tol.factor);
    }
}
