//! The report's head-impact design curves as data: Figures 157/158 (both
//! limit lines against thickness), 159 (the optimum cushion of each Table VII
//! foam) and 167 (the yield stress that makes a thickness optimum), each for
//! the report's head-mass parameters where the figure has several.
//!
//! Units: in, psi, in/s.

use serde::Serialize;

use super::design::{limit_lines, optimum_thickness, required_yield_stress};
use super::foam::{FoamCurve, TABLE_VII};
use super::head::Head;
use super::simulate::ImpactSettings;
use crate::error::DesignError;

/// The head-mass parameters k the report draws Figures 159 and 167 for.
pub const REPORT_KS: [f64; 3] = [1.0, 1.5, 2.0];

/// The thicknesses of Figure 167, in.
pub const FIG167_THICKNESSES_IN: [f64; 8] = [1.0, 1.5, 2.0, 2.75, 3.5, 4.5, 6.0, 8.0];

/// The thickness Figures 157/158 centre on when none is given, in.
pub const FIG157_DEFAULT_THICKNESS_IN: f64 = 6.0;

/// One of the report's design curves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DesignCurve {
    /// Figures 157/158: strain-limit and tolerance-limit velocity against
    /// thickness for one foam and k.
    Fig157,
    /// Figure 159: optimum thickness and limiting velocity of Table VII
    /// foams 1–5 for each of [`REPORT_KS`].
    Fig159,
    /// Figure 167: the dynamic yield stress that makes each thickness
    /// optimum, for each of [`REPORT_KS`] (the shape of the given foam).
    Fig167,
}

impl DesignCurve {
    /// The names, as `sledctl design head-impact --design-curve` spells them.
    pub const NAMES: [(&'static str, DesignCurve); 3] = [
        ("fig157", DesignCurve::Fig157),
        ("fig159", DesignCurve::Fig159),
        ("fig167", DesignCurve::Fig167),
    ];

    /// What the curve shows, for a command's help.
    pub fn help(self) -> &'static str {
        match self {
            DesignCurve::Fig157 => {
                "Figures 157/158: strain-limit and tolerance-limit velocity against thickness for this foam and k"
            }
            DesignCurve::Fig159 => {
                "Figure 159: optimum thickness and limiting velocity of Table VII foams 1–5 for k = 1.0, 1.5, 2.0"
            }
            DesignCurve::Fig167 => {
                "Figure 167: the dynamic yield stress that makes each thickness optimum, for k = 1.0, 1.5, 2.0 (foam shape of --foam)"
            }
        }
    }
}

/// One point of a design curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Head-mass parameter.
    pub k: f64,
    /// Table VII foam number, where the point is one foam's.
    pub foam: Option<u32>,
    /// Original cushion thickness, in.
    pub thickness_in: f64,
    /// Dynamic yield stress of the foam, psi.
    pub yield_stress_psi: f64,
    /// The limiting head velocity, in/s.
    pub velocity_in_s: f64,
    /// Figures 157/158: the strain-limit velocity, in/s.
    pub strain_limit_velocity_in_s: Option<f64>,
    /// Figures 157/158: the tolerance-limit velocity, in/s (none where the
    /// cushion bottoms out first).
    pub tolerance_limit_velocity_in_s: Option<f64>,
}

/// A line of a design curve's plot: its label and its (x, y) points.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveLine {
    /// The legend text.
    pub label: String,
    /// (x, y) in the plot's units (in; in/s or psi).
    pub points: Vec<(f64, f64)>,
}

/// A computed design curve: every point, and the lines to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveData {
    /// Every point, in the order computed.
    pub points: Vec<CurvePoint>,
    /// The plot's lines.
    pub lines: Vec<CurveLine>,
}

/// The thicknesses Figures 157/158 are drawn at around `thickness_in`: 24
/// steps of an eighth of it, up to three times it.
pub fn limit_line_thicknesses_in(thickness_in: f64) -> Vec<f64> {
    (1..=24)
        .map(|i| thickness_in * 0.125 * f64::from(i))
        .collect()
}

/// Computes `curve` for `foam` and `head` (whose k is used by Figures
/// 157/158; 159 and 167 use [`REPORT_KS`]). `foam_number` labels the points
/// of Figures 157/158; `thickness_in` centres them (default
/// [`FIG157_DEFAULT_THICKNESS_IN`]).
pub fn design_curve(
    curve: DesignCurve,
    foam: &FoamCurve,
    foam_number: Option<u32>,
    thickness_in: Option<f64>,
    head: &Head,
    settings: &ImpactSettings,
) -> Result<CurveData, DesignError> {
    let head_with = |k: f64| Head {
        mass_parameter_k: k,
        ..*head
    };
    let mut points = Vec::new();
    let mut lines = Vec::new();
    match curve {
        DesignCurve::Fig157 => {
            let l = thickness_in.unwrap_or(FIG157_DEFAULT_THICKNESS_IN);
            for p in limit_lines(foam, head, &limit_line_thicknesses_in(l), settings)? {
                points.push(CurvePoint {
                    k: head.mass_parameter_k,
                    foam: foam_number,
                    thickness_in: p.thickness_in,
                    yield_stress_psi: foam.yield_stress_psi,
                    velocity_in_s: p.limits.limiting_velocity_in_s,
                    strain_limit_velocity_in_s: Some(p.limits.strain_limit_velocity_in_s),
                    tolerance_limit_velocity_in_s: p.limits.tolerance_limit_velocity_in_s,
                });
            }
            let line = |label: &str, pick: fn(&CurvePoint) -> Option<f64>| CurveLine {
                label: label.to_string(),
                points: points
                    .iter()
                    .filter_map(|p| pick(p).map(|v| (p.thickness_in, v)))
                    .collect(),
            };
            lines.push(line("strain limit", |p| p.strain_limit_velocity_in_s));
            lines.push(line("tolerance limit", |p| p.tolerance_limit_velocity_in_s));
        }
        DesignCurve::Fig159 => {
            for k in REPORT_KS {
                let mut line = Vec::new();
                for f in TABLE_VII {
                    let o = optimum_thickness(&f.curve, &head_with(k), settings).map_err(|e| {
                        DesignError::within(
                            format!("optimum thickness of foam {} at k = {k}", f.number),
                            e,
                        )
                    })?;
                    line.push((o.thickness_in, o.velocity_in_s));
                    points.push(CurvePoint {
                        k,
                        foam: Some(f.number),
                        thickness_in: o.thickness_in,
                        yield_stress_psi: o.yield_stress_psi,
                        velocity_in_s: o.velocity_in_s,
                        strain_limit_velocity_in_s: None,
                        tolerance_limit_velocity_in_s: None,
                    });
                }
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                lines.push(CurveLine {
                    label: format!("k = {k} (foams 1-5)"),
                    points: line,
                });
            }
        }
        DesignCurve::Fig167 => {
            for k in REPORT_KS {
                let mut line = Vec::new();
                for l in FIG167_THICKNESSES_IN {
                    let p =
                        required_yield_stress(foam, l, &head_with(k), settings).map_err(|e| {
                            DesignError::within(
                                format!("required yield stress at {l} in, k = {k}"),
                                e,
                            )
                        })?;
                    line.push((l, p.yield_stress_psi));
                    points.push(CurvePoint {
                        k,
                        foam: None,
                        thickness_in: l,
                        yield_stress_psi: p.yield_stress_psi,
                        velocity_in_s: p.velocity_in_s,
                        strain_limit_velocity_in_s: None,
                        tolerance_limit_velocity_in_s: None,
                    });
                }
                lines.push(CurveLine {
                    label: format!("k = {k}"),
                    points: line,
                });
            }
        }
    }
    Ok(CurveData { points, lines })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_curves_are_named_and_described() {
        assert_eq!(DesignCurve::NAMES[1], ("fig159", DesignCurve::Fig159));
        assert!(DesignCurve::Fig167.help().starts_with("Figure 167:"));
        assert!(DesignCurve::Fig157.help().starts_with("Figures 157/158:"));
    }

    fn setup() -> (FoamCurve, Head, ImpactSettings) {
        let foam = FoamCurve::table_vii(3).unwrap_or_else(|e| panic!("{e}"));
        let head = Head::with_k(1.5).unwrap_or_else(|e| panic!("{e}"));
        (foam, head, ImpactSettings::default())
    }

    #[test]
    fn fig157_has_both_lines_on_24_thicknesses() {
        let (foam, head, settings) = setup();
        let d = design_curve(
            DesignCurve::Fig157,
            &foam,
            Some(3),
            Some(2.0),
            &head,
            &settings,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(d.points.len(), 24);
        assert_eq!(d.points[0].thickness_in, 0.25);
        assert_eq!(d.points[23].thickness_in, 6.0);
        assert_eq!(d.lines.len(), 2);
        assert_eq!(d.lines[0].points.len(), 24);
        assert!(d.points.iter().all(|p| p.foam == Some(3) && p.k == 1.5));
    }

    #[test]
    fn fig167_one_line_per_report_k() {
        let (foam, head, settings) = setup();
        let d = design_curve(DesignCurve::Fig167, &foam, None, None, &head, &settings)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(d.points.len(), 3 * FIG167_THICKNESSES_IN.len());
        let labels: Vec<_> = d.lines.iter().map(|l| l.label.as_str()).collect();
        assert_eq!(labels, ["k = 1", "k = 1.5", "k = 2"]);
    }
}
