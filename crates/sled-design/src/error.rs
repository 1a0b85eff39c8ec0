//! The one error type of `sled-design`. Every variant names the parameter
//! (with the report's symbol) and what is wrong with it, so the binary can
//! print it as is.

use thiserror::Error;

/// Why a design calculation was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// A parameter is out of its physical range.
    #[error("{name} = {value}{unit_sep}{unit}: {problem}", unit_sep = if unit.is_empty() { "" } else { " " })]
    InvalidParameter {
        /// The parameter, e.g. `t (flange thickness)`.
        name: &'static str,
        /// The value given, in `unit`.
        value: f64,
        /// The unit the value is in (empty for dimensionless).
        unit: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// Eq. 67: the friction term n·μ·d/√(c²+d²) reaches 1, so the fixture
    /// would lock instead of limiting the load.
    #[error(
        "Eq. 67 denominator 1 - n*mu*d/sqrt(c^2+d^2) = {denominator:.4} is not positive \
         (n = {n}, mu = {mu}, d = {d_in} in, c = {c_in} in): friction would lock the \
         fixture; reduce n, mu or the undulation slope d/c"
    )]
    FrictionLock {
        /// 1 − n·μ·d/√(c²+d²).
        denominator: f64,
        /// Number of clamped undulations.
        n: f64,
        /// Friction coefficient.
        mu: f64,
        /// Undulation depth, in.
        d_in: f64,
        /// Crest-to-valley distance, in.
        c_in: f64,
    },
    /// Eq. 67: the undulation depth does not exceed the elastic deflection,
    /// so the flange is never bent plastically and the device does not limit.
    #[error(
        "d = {d_in} in does not exceed the elastic deflection at first yield d_yp = {d_yp_in:.5} in: \
         the flange would spring back instead of yielding (Eq. 67 needs d > d_yp)"
    )]
    NoYield {
        /// Undulation depth, in.
        d_in: f64,
        /// Elastic deflection at first yield, in.
        d_yp_in: f64,
    },
    /// A Table VII foam number that the report does not list.
    #[error("foam {0} is not in Table VII: the report lists foams 1 to 5")]
    UnknownFoam(u32),
    /// The strain points of a foam curve (Figure 160, Table VII) are not in
    /// the order 0 < a < c < b ≤ 1.
    #[error(
        "foam strain points out of order: need 0 < a (end of elastic) < c (end of plateau) < \
         b (strain at S_b) <= 1, got a = {a}, c = {c}, b = {b}"
    )]
    StrainOrder {
        /// End of the linear elastic part.
        a: f64,
        /// End of the plateau.
        c: f64,
        /// Strain at the maximum allowable stress S_b.
        b: f64,
    },
    /// The head crushes the cushion completely before it stops.
    #[error(
        "the cushion bottoms out (strain 1.0) at {time_s:.4} s with the head still moving at \
         {velocity_in_s:.1} in/s: this cushion cannot stop this impact"
    )]
    BottomedOut {
        /// Time of bottoming, s.
        time_s: f64,
        /// Head velocity relative to the seat back at bottoming, in/s.
        velocity_in_s: f64,
    },
    /// A load-limiter input neither given nor taken from a Table IV case
    /// (named by the command's flag, as the tools' texts are).
    #[error("--{flag} is required (or start from --case 1|2)")]
    Missing {
        /// The flag: n, mu, d, c, t, r, E, Syp or b.
        flag: &'static str,
    },
    /// A Table IV case the report does not list.
    #[error("Table IV has cases 1 and 2, not {0}")]
    UnknownCase(u8),
    /// A value given as text that cannot be read (its unit, its form).
    #[error("{0}")]
    Input(String),
    /// A root search found no solution in its bracket.
    #[error("no solution: {0}")]
    NoSolution(String),
    /// One step of a larger computation failed (a point of a design curve).
    /// The cause is in the text, so it is not also a `source`.
    #[error("{context}: {cause}")]
    Within {
        /// Which step, e.g. "optimum thickness of foam 3 at k = 1.5".
        context: String,
        /// What went wrong there.
        cause: Box<DesignError>,
    },
}

impl DesignError {
    pub(crate) fn within(context: impl Into<String>, cause: DesignError) -> Self {
        DesignError::Within {
            context: context.into(),
            cause: Box::new(cause),
        }
    }

    pub(crate) fn invalid(
        name: &'static str,
        value: f64,
        unit: &'static str,
        problem: impl Into<String>,
    ) -> Self {
        DesignError::InvalidParameter {
            name,
            value,
            unit,
            problem: problem.into(),
        }
    }
}
