//! The report's design tools: the Chapter 3 load limiter (Eq. 67) and
//! floor-distortion estimates (Eqs. 68–77), and the Chapter 4 head-impact
//! program. Pure: no I/O, no clock.
//!
//! Units are the report's throughout: inches, pounds (force), psi, seconds,
//! radians; decelerations in G with g = 386.088 in/s². Every public number
//! carries its unit in its name. How each damaged equation was read, and how
//! close each worked example of the report comes, is in `docs/model.md`
//! ("Chapter 3 and 4 design tools") and `docs/validation.md`.

pub mod error;
pub mod floor;
pub mod head_impact;
pub mod load_limiter;
pub mod tools;

pub use error::DesignError;

/// Standard gravity in the report's units, in/s² (9.80665 m/s²).
pub const G_IN_PER_S2: f64 = 386.088;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(
    name: &'static str,
    unit: &'static str,
    value: f64,
) -> Result<f64, DesignError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DesignError::invalid(
            name,
            value,
            unit,
            "must be a finite number greater than zero",
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(
    name: &'static str,
    unit: &'static str,
    value: f64,
) -> Result<f64, DesignError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(DesignError::invalid(
            name,
            value,
            unit,
            "must be a finite number, zero or more",
        ))
    }
}
