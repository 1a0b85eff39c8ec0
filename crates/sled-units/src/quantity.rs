//! Quantities: a value in SI with its dimension, parsed from text such as
//! `5660 lbf`, `25 kN`, `200 ms` or `0.2` and checked against what a field
//! expects.

use std::fmt;
use std::str::FromStr;

use crate::dimension::Dimension;
use crate::error::UnitError;
use crate::unit::Unit;

/// A physical quantity: its value in SI base units and its dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    value_si: f64,
    dim: Dimension,
}

impl Quantity {
    /// A quantity from an SI value.
    pub fn new(value_si: f64, dim: Dimension) -> Quantity {
        Quantity { value_si, dim }
    }

    /// A quantity from a value in a unit (`Quantity::of(5660.0, "lbf")`).
    /// `lb` is pound-force here; use [`Quantity::of_dim`] to let it mean
    /// pound-mass where a mass is meant.
    pub fn of(value: f64, unit: &str) -> Result<Quantity, UnitError> {
        let u = Unit::parse(unit)?;
        Ok(Quantity::new(u.to_si(value), u.dimension()))
    }

    /// Like [`Quantity::of`], reading `lb` as pound-mass where only that
    /// gives `want`.
    pub fn of_dim(value: f64, unit: &str, want: Dimension) -> Result<Quantity, UnitError> {
        let u = Unit::parse_for(unit, want)?;
        Ok(Quantity::new(u.to_si(value), u.dimension()))
    }

    /// Parses `"<number> <unit>"` (the space is optional: `5660lbf`). A
    /// number alone is a pure number. `lb` is pound-force.
    pub fn parse(text: &str) -> Result<Quantity, UnitError> {
        let (value, unit) = split_number(text)?;
        let u = Unit::parse(unit)?;
        Ok(Quantity::new(u.to_si(value), u.dimension()))
    }

    /// The value in SI base units (m, kg, s, N, rad, bit, V and their
    /// products).
    pub fn value_si(&self) -> f64 {
        self.value_si
    }

    /// The dimension.
    pub fn dimension(&self) -> Dimension {
        self.dim
    }

    /// The value in `unit`, which must have the same dimension.
    pub fn to(&self, unit: &str) -> Result<f64, UnitError> {
        convert(*self, unit)
    }

    /// `"<value> <unit>"` with `decimals` digits after the point.
    pub fn format_in(&self, unit: &str, decimals: usize) -> Result<String, UnitError> {
        let v = self.to(unit)?;
        Ok(format!("{v:.decimals$} {unit}"))
    }
}

impl FromStr for Quantity {
    type Err = UnitError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Quantity::parse(s)
    }
}

/// The SI unit a quantity is shown in by `Display`.
fn si_unit(dim: Dimension) -> String {
    let named = [
        (Dimension::NONE, ""),
        (Dimension::MASS, "kg"),
        (Dimension::LENGTH, "m"),
        (Dimension::TIME, "s"),
        (Dimension::VELOCITY, "m/s"),
        (Dimension::ACCELERATION, "m/s^2"),
        (Dimension::JERK, "m/s^3"),
        (Dimension::FORCE, "N"),
        (Dimension::FREQUENCY, "Hz"),
        (Dimension::STIFFNESS, "N/m"),
        (Dimension::DAMPING, "N*s/m"),
        (Dimension::MOMENT, "N*m"),
        (Dimension::ROTATIONAL_DAMPING, "N*m*s"),
        (Dimension::INERTIA, "kg*m^2"),
        (Dimension::PRESSURE, "Pa"),
        (Dimension::ANGLE, "rad"),
        (Dimension::DATA_RATE, "bit/s"),
        (Dimension::VOLTAGE, "V"),
    ];
    named
        .iter()
        .find(|(d, _)| *d == dim)
        .map(|(_, u)| (*u).to_string())
        .unwrap_or_else(|| dim.to_string())
}

impl fmt::Display for Quantity {
    /// The SI value and unit, e.g. `25176.0 N`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = si_unit(self.dim);
        if unit.is_empty() {
            write!(f, "{}", self.value_si)
        } else {
            write!(f, "{} {unit}", self.value_si)
        }
    }
}

/// Splits text into its leading number and the (trimmed) unit after it.
pub(crate) fn split_number(text: &str) -> Result<(f64, &str), UnitError> {
    let t = text.trim();
    let b = t.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let mut digits = 0;
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'_') {
        digits += usize::from(b[i].is_ascii_digit());
        i += 1;
    }
    if i < b.len() && b[i] == b'.' {
        i += 1;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'_') {
            digits += usize::from(b[i].is_ascii_digit());
            i += 1;
        }
    }
    if digits == 0 {
        return Err(UnitError::NotAQuantity {
            text: t.to_string(),
        });
    }
    // An exponent only if a digit follows `e`, `e+` or `e-`: `2 eV` is not one.
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        if j < b.len() && b[j].is_ascii_digit() {
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            i = j;
        }
    }
    let number: String = t[..i].chars().filter(|c| *c != '_').collect();
    let value: f64 = number.parse().map_err(|_| UnitError::NotAQuantity {
        text: t.to_string(),
    })?;
    if !value.is_finite() {
        return Err(UnitError::NotFinite {
            text: t.to_string(),
        });
    }
    Ok((value, t[i..].trim()))
}

/// What a field expects: a dimension and how to say it in a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Expected {
    dim: Dimension,
    what: String,
    example: String,
}

impl Expected {
    /// Expects `dim`, described by its name and usual units, e.g.
    /// "a force (lbf, N, kN)".
    pub fn dim(dim: Dimension) -> Expected {
        let what = match dim.examples() {
            Some(ex) if !dim.is_none() => format!("{} ({ex})", dim.describe()),
            _ => dim.describe(),
        };
        let example = dim
            .examples()
            .and_then(|ex| ex.split(',').next())
            .unwrap_or("")
            .trim()
            .to_string();
        Expected { dim, what, example }
    }

    /// Expects the dimension of `unit`, described by that unit, e.g.
    /// "a quantity in lb/in^3". `lb` in `unit` is pound-force.
    pub fn unit_like(unit: &str) -> Result<Expected, UnitError> {
        let u = Unit::parse(unit)?;
        let dim = u.dimension();
        let what = if dim.is_none() {
            "a pure number".to_string()
        } else {
            match dim.name() {
                Some(name) => format!("{name} in {unit} or an equivalent unit"),
                None => format!("a quantity in {unit} or an equivalent unit"),
            }
        };
        Ok(Expected {
            dim,
            what,
            example: unit.to_string(),
        })
    }

    /// Expects `dim`, described in the caller's own words.
    pub fn described(
        dim: Dimension,
        what: impl Into<String>,
        example: impl Into<String>,
    ) -> Expected {
        Expected {
            dim,
            what: what.into(),
            example: example.into(),
        }
    }

    /// The expected dimension.
    pub fn dimension(&self) -> Dimension {
        self.dim
    }

    /// How the expectation reads in a message.
    pub fn describe(&self) -> &str {
        &self.what
    }

    /// A unit to suggest in messages (`lbf` for a force), or empty.
    pub fn example(&self) -> &str {
        &self.example
    }

    /// Parses `text` as this quantity.
    pub fn parse(&self, text: &str) -> Result<Quantity, UnitError> {
        parse_as(text, self)
    }
}

/// Parses `text` and checks it has the dimension `expected` wants. A bare
/// number is accepted only where a pure number is expected; `lb` is read as
/// pound-mass where only that fits (see [`crate::unit`]).
pub fn parse_as(text: &str, expected: &Expected) -> Result<Quantity, UnitError> {
    parse_one_of(text, std::slice::from_ref(expected))
}

/// Parses `text` as any one of several quantities (a load-limiter setting is
/// a force or an acceleration in G's), trying them in order.
pub fn parse_one_of(text: &str, expected: &[Expected]) -> Result<Quantity, UnitError> {
    let (value, unit_text) = split_number(text)?;
    let what = || {
        expected
            .iter()
            .map(|e| e.what.as_str())
            .collect::<Vec<_>>()
            .join(" or ")
    };
    if unit_text.is_empty() {
        if expected.iter().any(|e| e.dim.is_none()) {
            return Ok(Quantity::new(value, Dimension::NONE));
        }
        return Err(UnitError::MissingUnit {
            expected: what(),
            text: text.trim().to_string(),
            example: expected
                .first()
                .map(|e| e.example.clone())
                .unwrap_or_default(),
        });
    }
    let mut first_dim = None;
    for e in expected {
        let u = Unit::parse_for(unit_text, e.dim)?;
        if u.dimension() == e.dim {
            return Ok(Quantity::new(u.to_si(value), u.dimension()));
        }
        first_dim.get_or_insert(u.dimension());
    }
    let got = first_dim.unwrap_or(Dimension::NONE);
    Err(UnitError::WrongDimension {
        expected: what(),
        got: format!("{} (`{}`)", got.describe(), text.trim()),
    })
}

/// Reads `text` as a value in `unit`: the same dimension is required, and a
/// value written in `unit` itself comes back exactly (the conversion is one
/// ratio of scales, 1 for the same unit), which keeps data files such as the
/// Table II presets bit-for-bit equal to their source.
pub fn parse_in(text: &str, unit: &str) -> Result<f64, UnitError> {
    let expected = Expected::unit_like(unit)?;
    let target = Unit::parse(unit)?;
    let (value, unit_text) = split_number(text)?;
    if unit_text.is_empty() {
        if target.dimension().is_none() {
            return Ok(value / target.scale());
        }
        return Err(UnitError::MissingUnit {
            expected: expected.describe().to_string(),
            text: text.trim().to_string(),
            example: unit.to_string(),
        });
    }
    let written = Unit::parse_for(unit_text, target.dimension())?;
    if written.dimension() != target.dimension() {
        return Err(UnitError::WrongDimension {
            expected: expected.describe().to_string(),
            got: format!("{} (`{}`)", written.dimension().describe(), text.trim()),
        });
    }
    Ok(value * (written.scale() / target.scale()))
}

/// Reads `text` as a value in `unit`, as [`parse_in`] does, except that a
/// bare number is already in `unit` (a command line whose plain numbers are
/// in the report's units: `--t 0.125` is 0.125 in). Messages say what is
/// expected in `expected`'s words. A value written in `unit` itself comes
/// back exactly.
pub fn parse_in_or_bare(text: &str, unit: &str, expected: &Expected) -> Result<f64, UnitError> {
    let target = Unit::parse_for(unit, expected.dimension())?;
    let (value, unit_text) = split_number(text)?;
    if unit_text.is_empty() {
        return Ok(value);
    }
    let written = Unit::parse_for(unit_text, target.dimension())?;
    if written.dimension() != target.dimension() {
        return Err(UnitError::WrongDimension {
            expected: expected.describe().to_string(),
            got: format!("{} (`{}`)", written.dimension().describe(), text.trim()),
        });
    }
    Ok(value * (written.scale() / target.scale()))
}

/// Reads a CAN bit rate in bit/s: `1 Mbit/s`, `500 kbit/s`, `500kbps`, the
/// shorthand of `ip link` and bus specs (`1M`, `500k`), or a bare number of
/// bit/s (`500000`). It must be above zero.
pub fn parse_bit_rate_bps(text: &str) -> Result<f64, UnitError> {
    let t = text.trim();
    // The shorthand is an SI prefix alone; `m` is read as `M` as people write it.
    let spelled = match t.strip_suffix(['M', 'm']) {
        Some(n) if n.ends_with(|c: char| c.is_ascii_digit() || c == '.') => format!("{n} Mbit/s"),
        _ => match t.strip_suffix(['k', 'K']) {
            Some(n) if n.ends_with(|c: char| c.is_ascii_digit() || c == '.') => {
                format!("{n} kbit/s")
            }
            _ => t.to_string(),
        },
    };
    let expected = Expected::described(
        Dimension::DATA_RATE,
        "a bit rate (1M, 500k, 500 kbit/s, 2000000)",
        "bit/s",
    );
    let bps = parse_in_or_bare(&spelled, "bit/s", &expected).map_err(|e| match e {
        // Say it in the words the user wrote.
        UnitError::NotAQuantity { .. } => UnitError::NotAQuantity {
            text: t.to_string(),
        },
        e => e,
    })?;
    if bps <= 0.0 {
        return Err(UnitError::OutOfRange {
            text: t.to_string(),
            why: "a bit rate must be above 0".to_string(),
        });
    }
    Ok(bps)
}

/// Reads a time span for a command-line option (`2s`, `500ms`, `250us`,
/// `1.5s`, `1min`): a unit is required and the time must not be negative.
pub fn parse_duration(text: &str) -> Result<std::time::Duration, UnitError> {
    let s = parse_as(text, &Expected::dim(Dimension::TIME))?.value_si();
    let out_of_range = |why: String| UnitError::OutOfRange {
        text: text.trim().to_string(),
        why,
    };
    if s < 0.0 {
        return Err(out_of_range("must be a positive time".to_string()));
    }
    std::time::Duration::try_from_secs_f64(s).map_err(|e| out_of_range(e.to_string()))
}

/// Reads a rate in Hz (`2000Hz`, `10kHz`; a bare number is in Hz), which
/// must not be negative.
pub fn parse_rate_hz(text: &str) -> Result<f64, UnitError> {
    let rate = Expected::described(Dimension::FREQUENCY, "a rate (Hz, kHz)", "Hz");
    let hz = parse_in_or_bare(text, "Hz", &rate)?;
    if hz < 0.0 {
        return Err(UnitError::OutOfRange {
            text: text.trim().to_string(),
            why: "a rate cannot be negative".to_string(),
        });
    }
    Ok(hz)
}

/// The value of `q` in `unit`. The unit must have the same dimension; `lb`
/// in `unit` is pound-mass where `q` is a mass-like quantity only that fits.
pub fn convert(q: Quantity, unit: &str) -> Result<f64, UnitError> {
    let u = Unit::parse_for(unit, q.dimension())?;
    if u.dimension() != q.dimension() {
        return Err(UnitError::WrongDimension {
            expected: format!("a quantity convertible to {unit}"),
            got: q.dimension().describe(),
        });
    }
    Ok(u.from_si(q.value_si()))
}

/// Converts a value between two units of the same dimension
/// (`convert_value(5660.0, "lbf", "kN")`). `lb` is pound-force unless the
/// other side is a mass.
pub fn convert_value(value: f64, from: &str, to: &str) -> Result<f64, UnitError> {
    let to_unit = Unit::parse(to)?;
    let from_unit = Unit::parse_for(from, to_unit.dimension())?;
    let to_unit = Unit::parse_for(to, from_unit.dimension())?;
    if from_unit.dimension() != to_unit.dimension() {
        return Err(UnitError::WrongDimension {
            expected: format!("a unit convertible to {to}"),
            got: format!("{} (`{from}`)", from_unit.dimension().describe()),
        });
    }
    Ok(to_unit.from_si(from_unit.to_si(value)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::*;

    #[test]
    fn durations_need_a_unit_and_a_sign() {
        use std::time::Duration;
        assert_eq!(parse_duration("500ms").unwrap(), Duration::from_millis(500));
        assert_eq!(parse_duration("2s").unwrap(), Duration::from_secs(2));
        assert_eq!(parse_duration("250us").unwrap(), Duration::from_micros(250));
        assert_eq!(parse_duration("1min").unwrap(), Duration::from_secs(60));
        let e = parse_duration("5").unwrap_err().to_string();
        assert!(e.contains("expected a time") && e.contains("`5 s`"), "{e}");
        let e = parse_duration(" -1s ").unwrap_err().to_string();
        assert_eq!(e, "`-1s`: must be a positive time");
        let e = parse_duration("5 kg").unwrap_err().to_string();
        assert!(e.contains("expected a time") && e.contains("a mass"), "{e}");
        assert!(parse_duration("1e300 s").is_err());
    }

    #[test]
    fn rates_are_in_hz_and_not_negative() {
        assert_eq!(parse_rate_hz("10kHz").unwrap(), 10e3);
        assert_eq!(parse_rate_hz("2000Hz").unwrap(), 2000.0);
        assert_eq!(parse_rate_hz("2000").unwrap(), 2000.0);
        let e = parse_rate_hz("2 s").unwrap_err().to_string();
        assert!(e.contains("expected a rate (Hz, kHz)"), "{e}");
        let e = parse_rate_hz("-5Hz").unwrap_err().to_string();
        assert_eq!(e, "`-5Hz`: a rate cannot be negative");
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn parses_the_brief_examples() {
        let cases: &[(&str, f64, Dimension)] = &[
            ("5660 lbf", 5660.0 * POUND_FORCE_N, Dimension::FORCE),
            ("25 kN", 25e3, Dimension::FORCE),
            (
                "25 g",
                25.0 * STANDARD_GRAVITY_MPS2,
                Dimension::ACCELERATION,
            ),
            ("0.2 s", 0.2, Dimension::TIME),
            ("200 ms", 0.2, Dimension::TIME),
            ("5 in", 0.127, Dimension::LENGTH),
            ("127 mm", 0.127, Dimension::LENGTH),
            ("1 Mbit/s", 1e6, Dimension::DATA_RATE),
            ("1 kHz", 1e3, Dimension::FREQUENCY),
            ("5660lbf", 5660.0 * POUND_FORCE_N, Dimension::FORCE),
            ("-2.0 in", -0.0508, Dimension::LENGTH),
            (".25 in", 0.00635, Dimension::LENGTH),
            ("1e3 N", 1e3, Dimension::FORCE),
            ("1_000 N", 1e3, Dimension::FORCE),
            ("0.2", 0.2, Dimension::NONE),
            (
                "14 deg",
                14.0 * std::f64::consts::PI / 180.0,
                Dimension::ANGLE,
            ),
        ];
        for (text, si, dim) in cases {
            let q = Quantity::parse(text).unwrap();
            assert!(close(q.value_si(), *si), "{text}: {} vs {si}", q.value_si());
            assert_eq!(q.dimension(), *dim, "{text}");
        }
    }

    #[test]
    fn wrong_dimension_says_what_was_expected() {
        let e = parse_as("5 in", &Expected::dim(Dimension::FORCE)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "expected a force (lbf, N, kN), got a length (`5 in`)"
        );
        let e = parse_as("5660", &Expected::dim(Dimension::FORCE)).unwrap_err();
        assert!(
            e.to_string()
                .contains("write it with its unit, e.g. `5660 lbf`"),
            "{e}"
        );
    }

    #[test]
    fn one_of_force_or_gs() {
        let ll = [
            Expected::dim(Dimension::FORCE),
            Expected::described(
                Dimension::ACCELERATION,
                "G's of passenger-plus-seat weight (g)",
                "g",
            ),
        ];
        assert_eq!(
            parse_one_of("25 g", &ll).unwrap().dimension(),
            Dimension::ACCELERATION
        );
        assert_eq!(
            parse_one_of("5660 lbf", &ll).unwrap().dimension(),
            Dimension::FORCE
        );
        let e = parse_one_of("3 s", &ll).unwrap_err().to_string();
        assert!(e.contains("a force (lbf, N, kN) or G's"), "{e}");
    }

    #[test]
    fn lb_is_a_mass_where_a_mass_is_expected() {
        let m = parse_as("400 lb", &Expected::dim(Dimension::MASS)).unwrap();
        assert!(close(m.value_si(), 400.0 * POUND_MASS_KG));
        let f = parse_as("400 lb", &Expected::dim(Dimension::FORCE)).unwrap();
        assert!(close(f.value_si(), 400.0 * POUND_FORCE_N));
        assert!(parse_as("400 lbf", &Expected::dim(Dimension::MASS)).is_err());
    }

    #[test]
    fn conversions() {
        let q = Quantity::parse("200 lb/in").unwrap();
        assert!(close(q.to("lb/in").unwrap(), 200.0));
        assert!(close(q.to("N/m").unwrap(), 200.0 * POUND_FORCE_N / INCH_M));
        assert!(close(
            convert_value(5660.0, "lbf", "kN").unwrap(),
            5660.0 * POUND_FORCE_N / 1e3
        ));
        assert!(close(
            convert_value(1.0, "kg", "lb").unwrap(),
            1.0 / POUND_MASS_KG
        ));
        assert!(close(
            convert_value(64.4, "ft/s", "m/s").unwrap(),
            19.629_12
        ));
        assert!(q.to("in").is_err());
        assert!(close(
            Quantity::parse("1.35 lb*in*s^2")
                .unwrap()
                .to("kg*m^2")
                .unwrap(),
            1.35 * POUND_FORCE_N * INCH_M
        ));
    }

    #[test]
    fn not_a_quantity() {
        assert!(matches!(
            Quantity::parse("lbf"),
            Err(UnitError::NotAQuantity { .. })
        ));
        assert!(matches!(
            Quantity::parse(""),
            Err(UnitError::NotAQuantity { .. })
        ));
        assert!(matches!(
            Quantity::parse("1e999 N"),
            Err(UnitError::NotFinite { .. })
        ));
    }

    #[test]
    fn bare_numbers_in_the_default_unit() {
        let len = Expected::dim(Dimension::LENGTH);
        assert_eq!(parse_in_or_bare("0.125", "in", &len).unwrap(), 0.125);
        assert_eq!(parse_in_or_bare("0.125in", "in", &len).unwrap(), 0.125);
        assert_eq!(parse_in_or_bare("15 in", "in", &len).unwrap(), 15.0);
        assert!(close(
            parse_in_or_bare("3.175mm", "in", &len).unwrap(),
            0.125
        ));
        let e = parse_in_or_bare("3psi", "in", &len)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "expected a length (in, mm, m), got a pressure (`3psi`)");
        let p = Expected::dim(Dimension::PRESSURE);
        assert_eq!(parse_in_or_bare("10e6psi", "psi", &p).unwrap(), 1.0e7);
        assert!(close(parse_in_or_bare("35ksi", "psi", &p).unwrap(), 35e3));
        assert!((parse_in_or_bare("68.9476GPa", "psi", &p).unwrap() / 1.0e7 - 1.0).abs() < 1e-6);
        let v = Expected::dim(Dimension::VELOCITY);
        assert!(close(parse_in_or_bare("20mph", "in/s", &v).unwrap(), 352.0));
        let w = Expected::dim(Dimension::FORCE);
        assert_eq!(parse_in_or_bare("12.3lb", "lbf", &w).unwrap(), 12.3);
        let k = Expected::dim(Dimension::MOMENT / Dimension::ANGLE);
        assert!(close(
            parse_in_or_bare("50000in*lb/rad", "lb*in/rad", &k).unwrap(),
            50_000.0
        ));
        assert!(matches!(
            parse_in_or_bare("abc", "in", &len),
            Err(UnitError::NotAQuantity { .. })
        ));
    }

    #[test]
    fn bit_rates() {
        assert_eq!(parse_bit_rate_bps("1M").unwrap(), 1e6);
        assert_eq!(parse_bit_rate_bps("500k").unwrap(), 500e3);
        assert_eq!(parse_bit_rate_bps("5000000").unwrap(), 5e6);
        assert_eq!(parse_bit_rate_bps("500 kbit/s").unwrap(), 500e3);
        assert_eq!(parse_bit_rate_bps("2Mbps").unwrap(), 2e6);
        assert!(matches!(
            parse_bit_rate_bps("fast"),
            Err(UnitError::NotAQuantity { .. })
        ));
        assert!(parse_bit_rate_bps("0").is_err());
        assert!(parse_bit_rate_bps("-1M").is_err());
        assert!(parse_bit_rate_bps("1 ms").is_err());
    }
}
