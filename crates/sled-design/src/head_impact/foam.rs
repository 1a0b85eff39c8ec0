//! The crushable-foam dynamic stress–strain curves of Figure 160 and the
//! five cushion materials of Table VII.
//!
//! Figure 160 is not in the text. Table VII gives, for each foam, a dynamic
//! yield stress S_y, a maximum allowable stress S_b and three strain points
//! a, b, c "shown on the curves in Figure 160"; the text adds that a good
//! foam has "a horizontal plateau throughout a large range of strain" and that
//! the strain limit of the study is 0.80 (= b for every foam). Our reading:
//!
//! ```text
//!  stress
//!   S_b |                              *   (b, S_b)
//!       |                         *
//!       |                    *             rising part (linear, or parabolic)
//!   S_y |   *-------------*                plateau from a to c
//!       |  /
//!       | /                                linear elastic to (a, S_y)
//!       +--a-------------c--------------b---- strain
//! ```
//!
//! Beyond b the rising part continues with the same law (the report stops at
//! b; we only need it to tell how far past the limit an impact goes).
//! Stress in psi, strain in in/in.

use serde::Serialize;

use crate::{DesignError, positive};

/// How the curve rises from the end of the plateau (c, S_y) to (b, S_b).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RiseShape {
    /// A straight line (the default; it reproduces the report's 2-in example).
    Linear,
    /// A parabola tangent to the plateau at c (a softer start, stiffer end).
    Parabolic,
}

impl RiseShape {
    /// The names, as `sledctl design head-impact --rise` spells them.
    pub const NAMES: [(&'static str, RiseShape); 2] = [
        ("linear", RiseShape::Linear),
        ("parabolic", RiseShape::Parabolic),
    ];
}

/// A dynamic stress–strain curve of the Figure 160 family.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FoamCurve {
    /// S_y, dynamic yield (plateau) stress, psi.
    pub yield_stress_psi: f64,
    /// S_b, maximum allowable stress, reached at strain b, psi.
    pub max_stress_psi: f64,
    /// a, strain at the end of the linear elastic part.
    pub yield_strain: f64,
    /// c, strain at the end of the plateau.
    pub plateau_end_strain: f64,
    /// b, strain at which the stress reaches S_b.
    pub max_stress_strain: f64,
    /// Shape of the rise from c to b.
    pub rise: RiseShape,
}

/// One row of Table VII.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TableViiFoam {
    /// Foam number, 1 to 5.
    pub number: u32,
    /// The curve (with a linear rise).
    pub curve: FoamCurve,
    /// The report's design-parameter figure for this foam.
    pub figure: u32,
    /// What the report says the foam is.
    pub description: &'static str,
}

const fn table_vii_curve(yield_stress_psi: f64, max_stress_psi: f64) -> FoamCurve {
    FoamCurve {
        yield_stress_psi,
        max_stress_psi,
        yield_strain: 0.05,
        plateau_end_strain: 0.30,
        max_stress_strain: 0.80,
        rise: RiseShape::Linear,
    }
}

/// Table VII, cushion material characteristics. (The OCR gives Figure 165
/// for both foams 4 and 5; the figure list makes foam 5 Figure 166.)
pub const TABLE_VII: [TableViiFoam; 5] = [
    TableViiFoam {
        number: 1,
        curve: table_vii_curve(85.0, 186.0),
        figure: 162,
        description: "3.0 lb/cu ft Styrofoam (real, Reference 4)",
    },
    TableViiFoam {
        number: 2,
        curve: table_vii_curve(40.0, 90.0),
        figure: 163,
        description: "hypothetical rigid foam",
    },
    TableViiFoam {
        number: 3,
        curve: table_vii_curve(30.0, 66.0),
        figure: 164,
        description: "hypothetical rigid foam",
    },
    TableViiFoam {
        number: 4,
        curve: table_vii_curve(20.0, 44.0),
        figure: 165,
        description: "hypothetical rigid foam",
    },
    TableViiFoam {
        number: 5,
        curve: table_vii_curve(20.0, 60.0),
        figure: 166,
        description: "2.25 lb/cu ft foam plastic (real, Reference 5)",
    },
];

impl FoamCurve {
    /// A checked curve: stresses positive with S_b ≥ S_y, and strain points
    /// in the order 0 < a < c < b ≤ 1.
    pub fn new(
        yield_stress_psi: f64,
        max_stress_psi: f64,
        yield_strain: f64,
        plateau_end_strain: f64,
        max_stress_strain: f64,
        rise: RiseShape,
    ) -> Result<Self, DesignError> {
        let curve = FoamCurve {
            yield_stress_psi,
            max_stress_psi,
            yield_strain,
            plateau_end_strain,
            max_stress_strain,
            rise,
        };
        curve.validate()?;
        Ok(curve)
    }

    /// Table VII foam `number` (1 to 5).
    pub fn table_vii(number: u32) -> Result<Self, DesignError> {
        TABLE_VII
            .iter()
            .find(|f| f.number == number)
            .map(|f| f.curve)
            .ok_or(DesignError::UnknownFoam(number))
    }

    /// Checks the curve's parameters.
    pub fn validate(&self) -> Result<(), DesignError> {
        positive(
            "S_y (foam dynamic yield stress)",
            "psi",
            self.yield_stress_psi,
        )?;
        positive(
            "S_b (foam maximum allowable stress)",
            "psi",
            self.max_stress_psi,
        )?;
        if self.max_stress_psi < self.yield_stress_psi {
            return Err(DesignError::invalid(
                "S_b (foam maximum allowable stress)",
                self.max_stress_psi,
                "psi",
                format!("must not be less than S_y = {} psi", self.yield_stress_psi),
            ));
        }
        let (a, c, b) = (
            self.yield_strain,
            self.plateau_end_strain,
            self.max_stress_strain,
        );
        let ordered =
            [a, b, c].iter().all(|s| s.is_finite()) && 0.0 < a && a < c && c < b && b <= 1.0;
        if !ordered {
            return Err(DesignError::StrainOrder { a, c, b });
        }
        Ok(())
    }

    /// The same curve shape scaled to another yield stress (S_b/S_y kept):
    /// the family of Figure 167.
    pub fn with_yield_stress(&self, yield_stress_psi: f64) -> Self {
        let ratio = self.max_stress_psi / self.yield_stress_psi;
        FoamCurve {
            yield_stress_psi,
            max_stress_psi: ratio * yield_stress_psi,
            ..*self
        }
    }

    /// Stress at `strain`, psi (zero for strain ≤ 0).
    pub fn stress_psi(&self, strain: f64) -> f64 {
        let FoamCurve {
            yield_stress_psi: sy,
            max_stress_psi: sb,
            yield_strain: a,
            ..
        } = *self;
        let (c, b) = (self.plateau_end_strain, self.max_stress_strain);
        if strain <= 0.0 {
            0.0
        } else if strain <= a {
            sy * strain / a
        } else if strain <= c {
            sy
        } else {
            let u = (strain - c) / (b - c);
            match self.rise {
                RiseShape::Linear => sy + (sb - sy) * u,
                RiseShape::Parabolic => sy + (sb - sy) * u * u,
            }
        }
    }

    /// Energy absorbed per unit volume up to `strain`, ∫σ dε, in·lb/in³.
    pub fn energy_density_psi(&self, strain: f64) -> f64 {
        let FoamCurve {
            yield_stress_psi: sy,
            max_stress_psi: sb,
            yield_strain: a,
            ..
        } = *self;
        let (c, b) = (self.plateau_end_strain, self.max_stress_strain);
        if strain <= 0.0 {
            return 0.0;
        }
        if strain <= a {
            return 0.5 * sy * strain * strain / a;
        }
        let elastic = 0.5 * sy * a;
        if strain <= c {
            return elastic + sy * (strain - a);
        }
        let plateau = sy * (c - a);
        let width = b - c;
        let u = (strain - c) / width;
        let rise = match self.rise {
            RiseShape::Linear => width * (sy * u + 0.5 * (sb - sy) * u * u),
            RiseShape::Parabolic => width * (sy * u + (sb - sy) * u * u * u / 3.0),
        };
        elastic + plateau + rise
    }

    /// Strains at which the curve changes law (for piecewise quadrature).
    pub(crate) fn breakpoints(&self) -> [f64; 3] {
        [
            self.yield_strain,
            self.plateau_end_strain,
            self.max_stress_strain,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rise_shapes_are_named() {
        assert_eq!(RiseShape::NAMES[0], ("linear", RiseShape::Linear));
        assert_eq!(RiseShape::NAMES[1], ("parabolic", RiseShape::Parabolic));
    }
    use proptest::prelude::*;

    #[test]
    fn table_vii_values() {
        let f3 = FoamCurve::table_vii(3).unwrap();
        assert_eq!((f3.yield_stress_psi, f3.max_stress_psi), (30.0, 66.0));
        assert_eq!(f3.stress_psi(0.025), 15.0);
        assert_eq!(f3.stress_psi(0.2), 30.0);
        assert!((f3.stress_psi(0.80) - 66.0).abs() < 1e-12);
        assert!((f3.stress_psi(0.55) - 48.0).abs() < 1e-12);
        // Four of the five foams keep S_b/S_y ≈ 2.2, as the text says.
        let ratios: Vec<f64> = TABLE_VII
            .iter()
            .map(|f| f.curve.max_stress_psi / f.curve.yield_stress_psi)
            .collect();
        assert_eq!(
            ratios.iter().filter(|r| (**r - 2.2).abs() < 0.06).count(),
            4,
            "{ratios:?}"
        );
        assert!(matches!(
            FoamCurve::table_vii(6),
            Err(DesignError::UnknownFoam(6))
        ));
    }

    #[test]
    fn strain_points_out_of_order_are_refused() {
        for (a, c, b) in [
            (0.3, 0.05, 0.8),
            (0.05, 0.9, 0.8),
            (0.0, 0.3, 0.8),
            (0.05, 0.3, 1.2),
        ] {
            let err = FoamCurve::new(30.0, 66.0, a, c, b, RiseShape::Linear).unwrap_err();
            assert!(matches!(err, DesignError::StrainOrder { .. }), "{err}");
            assert!(err.to_string().contains("out of order"));
        }
        assert!(FoamCurve::new(30.0, 20.0, 0.05, 0.3, 0.8, RiseShape::Linear).is_err());
        assert!(FoamCurve::new(-30.0, 66.0, 0.05, 0.3, 0.8, RiseShape::Linear).is_err());
    }

    proptest! {
        /// The closed-form energy density is the integral of the stress.
        #[test]
        fn energy_density_is_integral_of_stress(strain in 0.0f64..0.95, parabolic in proptest::bool::ANY) {
            let mut f = FoamCurve::table_vii(1).unwrap();
            if parabolic { f.rise = RiseShape::Parabolic; }
            let n = 20_000;
            let h = strain / n as f64;
            let numeric: f64 = (0..n).map(|i| f.stress_psi((i as f64 + 0.5) * h) * h).sum();
            prop_assert!((numeric - f.energy_density_psi(strain)).abs() < 1e-6 * (1.0 + numeric));
        }

        /// The stress never falls as the strain grows.
        #[test]
        fn stress_is_monotonic(e1 in 0.0f64..1.0, de in 0.0f64..0.5) {
            let f = FoamCurve::table_vii(5).unwrap();
            prop_assert!(f.stress_psi(e1 + de) >= f.stress_psi(e1));
        }
    }
}
