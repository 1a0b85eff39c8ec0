//! The design tools' quantities in the report's units (Chapters 3 and 4):
//! each parser takes any unit of its dimension and hands out the value in
//! the unit the report computes in — in, psi, lb, in/s, rad, s, in·lb/rad —
//! and a plain number is already in that unit. `sledctl design` reads every
//! value it is given through these (one place for the design tools' units;
//! its `--help` lists the same).

use crate::{
    Dimension, Expected, STANDARD_GRAVITY_MPS2, UnitError, convert_value, parse_in_or_bare,
};

/// A length, in.
pub fn length_in(text: &str) -> Result<f64, UnitError> {
    parse_in_or_bare(text, "in", &Expected::dim(Dimension::LENGTH))
}

/// A stress, psi (also ksi, MPa, GPa).
pub fn stress_psi(text: &str) -> Result<f64, UnitError> {
    let stress = Expected::described(Dimension::PRESSURE, "a stress (psi, ksi, MPa, GPa)", "psi");
    parse_in_or_bare(text, "psi", &stress)
}

/// A weight, lb; a mass (`5.6kg`) is taken as its weight under standard
/// gravity.
pub fn weight_lb(text: &str) -> Result<f64, UnitError> {
    let weight = Expected::described(Dimension::FORCE, "a weight (lb, N, or a mass in kg)", "lb");
    match parse_in_or_bare(text, "lbf", &weight) {
        Err(e @ UnitError::WrongDimension { .. }) => {
            let mass_kg =
                parse_in_or_bare(text, "kg", &Expected::dim(Dimension::MASS)).map_err(|_| e)?;
            convert_value(mass_kg * STANDARD_GRAVITY_MPS2, "N", "lbf")
        }
        r => r,
    }
}

/// A velocity, in/s.
pub fn velocity_in_s(text: &str) -> Result<f64, UnitError> {
    parse_in_or_bare(text, "in/s", &Expected::dim(Dimension::VELOCITY))
}

/// An angle, rad.
pub fn angle_rad(text: &str) -> Result<f64, UnitError> {
    parse_in_or_bare(text, "rad", &Expected::dim(Dimension::ANGLE))
}

/// A time, s.
pub fn time_s(text: &str) -> Result<f64, UnitError> {
    parse_in_or_bare(text, "s", &Expected::dim(Dimension::TIME))
}

/// A torsional rigidity, in·lb/rad.
pub fn rigidity_in_lb_per_rad(text: &str) -> Result<f64, UnitError> {
    let rigidity = Expected::described(
        Dimension::MOMENT / Dimension::ANGLE,
        "a torsional rigidity (in*lb/rad, N*m/rad)",
        "in*lb/rad",
    );
    parse_in_or_bare(text, "in*lb/rad", &rigidity)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_with_units() {
        assert_eq!(length_in("0.125in").unwrap(), 0.125);
        assert_eq!(length_in("0.125").unwrap(), 0.125);
        assert!((length_in("3.175mm").unwrap() - 0.125).abs() < 1e-12);
        assert_eq!(stress_psi("10e6psi").unwrap(), 1.0e7);
        assert!((stress_psi("35ksi").unwrap() - 35_000.0).abs() < 1e-9);
        assert_eq!(stress_psi("1e7").unwrap(), 1.0e7);
        assert!((stress_psi("68.9476GPa").unwrap() / 1.0e7 - 1.0).abs() < 1e-6);
        assert!((velocity_in_s("8.8138m/s").unwrap() - 347.0).abs() < 1e-3);
        assert!((angle_rad("180deg").unwrap() - std::f64::consts::PI).abs() < 1e-12);
        assert!((time_s("5us").unwrap() - 5e-6).abs() < 1e-18);
        assert_eq!(length_in("-1in").unwrap(), -1.0);
        assert!((rigidity_in_lb_per_rad("50000 in*lb/rad").unwrap() - 50_000.0).abs() < 1e-9);
        assert!((rigidity_in_lb_per_rad("5649.24N*m/rad").unwrap() - 50_000.0).abs() < 0.1);
    }

    #[test]
    fn wrong_units_are_named() {
        let err = length_in("3psi").unwrap_err().to_string();
        assert_eq!(
            err, "expected a length (in, mm, m), got a pressure (`3psi`)",
            "{err}"
        );
        let err = stress_psi("abc").unwrap_err().to_string();
        assert!(err.contains("is not a number with a unit"), "{err}");
        let err = weight_lb("3in").unwrap_err().to_string();
        assert!(
            err.contains("expected a weight (lb, N, or a mass in kg)"),
            "{err}"
        );
        assert_eq!(
            time_s("5").unwrap(),
            5.0,
            "a plain number is in the report's unit"
        );
    }

    #[test]
    fn weights_and_masses() {
        assert_eq!(weight_lb("12.3lb").unwrap(), 12.3);
        assert_eq!(weight_lb("12.3").unwrap(), 12.3);
        assert!((weight_lb("54.7N").unwrap() - 12.297).abs() < 1e-3);
        // A mass in kg is its weight under standard gravity.
        assert!((weight_lb("5.6kg").unwrap() - 5.6 / 0.453_592_37).abs() < 1e-9);
        assert!((velocity_in_s("20mph").unwrap() - 352.0).abs() < 1e-9);
        assert!((stress_psi("240MPa").unwrap() - 34_809.0).abs() < 1.0);
    }
}
