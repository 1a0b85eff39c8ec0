//! Unit symbols and unit expressions (`lb*s/in`, `m/s^2`, `Mbit/s`).
//!
//! An expression is a sequence of symbols joined by `*` (or `·`, or `-`
//! between two symbols, the report's `lb-in.-sec`), each optionally raised to
//! an integer power (`^2`, `^-1`, `²`, `³`); a `/` divides by the one symbol
//! that follows it, left to right as UCUM reads it: `lb*s/in` is lb·s·in⁻¹
//! and `lb/in*s` is lb·in⁻¹·s. A trailing abbreviation dot (`in.`) is ignored.
//!
//! Two symbols are ambiguous in this domain and are read as follows:
//! - `g` is standard gravity (9.80665 m/s²), never the gram: crash pulses and
//!   load-limiter settings are written in G's. Masses are written in `kg` or
//!   `lb`/`lbm`.
//! - `lb` is pound-force, as Table II of the report uses it for weights and
//!   forces. Where the dimension a field expects can only be met by reading
//!   `lb` as pound-mass (a payload mass written `400 lb`, an inertia written
//!   `lb*in^2`), it is read as pound-mass, 0.45359237 kg. `lbf` and `lbm` are
//!   never ambiguous.

use crate::constants::{
    FOOT_M, INCH_M, POUND_FORCE_N, POUND_MASS_KG, PSI_PA, SLUG_KG, STANDARD_GRAVITY_MPS2,
};
use crate::dimension::Dimension;
use crate::error::UnitError;

/// One unit symbol: its SI scale and dimension.
#[derive(Debug, Clone, Copy)]
struct Symbol {
    names: &'static [&'static str],
    scale: f64,
    dim: Dimension,
}

const fn s(names: &'static [&'static str], scale: f64, dim: Dimension) -> Symbol {
    Symbol { names, scale, dim }
}

const DEG_RAD: f64 = std::f64::consts::PI / 180.0;

/// Every symbol the parser knows. Prefixed forms are listed explicitly: a
/// general prefix rule would make `min`, `mm` and `ms` guesswork.
const SYMBOLS: &[Symbol] = &[
    // length
    s(&["m"], 1.0, Dimension::LENGTH),
    s(&["mm"], 1e-3, Dimension::LENGTH),
    s(&["cm"], 1e-2, Dimension::LENGTH),
    s(&["km"], 1e3, Dimension::LENGTH),
    s(&["um", "µm", "μm"], 1e-6, Dimension::LENGTH),
    s(&["in", "inch", "inches"], INCH_M, Dimension::LENGTH),
    s(&["ft", "feet", "foot"], FOOT_M, Dimension::LENGTH),
    // velocity written as one symbol (exact: 5280 ft per 3600 s)
    s(&["mph"], 5280.0 * FOOT_M / 3600.0, Dimension::VELOCITY),
    // time
    s(&["s", "sec"], 1.0, Dimension::TIME),
    s(&["ms", "msec"], 1e-3, Dimension::TIME),
    s(&["us", "µs", "μs"], 1e-6, Dimension::TIME),
    s(&["min"], 60.0, Dimension::TIME),
    s(&["h"], 3600.0, Dimension::TIME),
    // mass (`lb` is resolved separately)
    s(&["kg"], 1.0, Dimension::MASS),
    s(&["lbm"], POUND_MASS_KG, Dimension::MASS),
    s(&["slug"], SLUG_KG, Dimension::MASS),
    // force
    s(&["N"], 1.0, Dimension::FORCE),
    s(&["daN"], 10.0, Dimension::FORCE),
    s(&["kN"], 1e3, Dimension::FORCE),
    s(&["lbf"], POUND_FORCE_N, Dimension::FORCE),
    // acceleration: standard gravity
    s(&["g", "G"], STANDARD_GRAVITY_MPS2, Dimension::ACCELERATION),
    // frequency
    s(&["Hz"], 1.0, Dimension::FREQUENCY),
    s(&["kHz"], 1e3, Dimension::FREQUENCY),
    s(&["MHz"], 1e6, Dimension::FREQUENCY),
    // angle
    s(&["rad"], 1.0, Dimension::ANGLE),
    s(&["mrad"], 1e-3, Dimension::ANGLE),
    s(&["deg", "°"], DEG_RAD, Dimension::ANGLE),
    // information and bit rate
    s(
        &["bit"],
        1.0,
        Dimension {
            info: 1,
            ..Dimension::NONE
        },
    ),
    s(
        &["kbit"],
        1e3,
        Dimension {
            info: 1,
            ..Dimension::NONE
        },
    ),
    s(
        &["Mbit"],
        1e6,
        Dimension {
            info: 1,
            ..Dimension::NONE
        },
    ),
    s(&["bps"], 1.0, Dimension::DATA_RATE),
    s(&["kbps"], 1e3, Dimension::DATA_RATE),
    s(&["Mbps"], 1e6, Dimension::DATA_RATE),
    // pressure
    s(&["Pa"], 1.0, Dimension::PRESSURE),
    s(&["kPa"], 1e3, Dimension::PRESSURE),
    s(&["MPa"], 1e6, Dimension::PRESSURE),
    s(&["GPa"], 1e9, Dimension::PRESSURE),
    s(&["psi"], PSI_PA, Dimension::PRESSURE),
    // material strengths and moduli (`35ksi`, `10Msi`)
    s(&["ksi"], 1e3 * PSI_PA, Dimension::PRESSURE),
    s(&["Msi"], 1e6 * PSI_PA, Dimension::PRESSURE),
    // electric potential
    s(&["V"], 1.0, Dimension::VOLTAGE),
    s(&["mV"], 1e-3, Dimension::VOLTAGE),
    s(&["uV", "µV", "μV"], 1e-6, Dimension::VOLTAGE),
    // pure numbers
    s(&["1"], 1.0, Dimension::NONE),
    s(&["%"], 0.01, Dimension::NONE),
];

/// How `lb` is read while resolving an expression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pound {
    Force,
    Mass,
}

fn lookup(name: &str, pound: Pound) -> Option<(f64, Dimension)> {
    if name == "lb" || name == "lbs" {
        return Some(match pound {
            Pound::Force => (POUND_FORCE_N, Dimension::FORCE),
            Pound::Mass => (POUND_MASS_KG, Dimension::MASS),
        });
    }
    SYMBOLS
        .iter()
        .find(|sym| sym.names.contains(&name))
        .map(|sym| (sym.scale, sym.dim))
}

/// A parsed unit: the text as written, its SI scale and its dimension.
///
/// `value_si = value_in_unit * scale`.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    text: String,
    scale: f64,
    dim: Dimension,
    /// Whether the expression used the ambiguous `lb`.
    has_pound: bool,
}

impl Unit {
    /// Parses a unit expression, reading `lb` as pound-force.
    pub fn parse(text: &str) -> Result<Unit, UnitError> {
        let factors = factors(text)?;
        resolve(text, &factors, Pound::Force)
    }

    /// Parses a unit expression meant to have dimension `want`. `lb` is
    /// pound-force unless only pound-mass gives `want` (see the module doc).
    /// The dimension is *not* checked here: the caller compares it.
    pub fn parse_for(text: &str, want: Dimension) -> Result<Unit, UnitError> {
        let factors = factors(text)?;
        let as_force = resolve(text, &factors, Pound::Force)?;
        if as_force.dim == want || !as_force.has_pound {
            return Ok(as_force);
        }
        let as_mass = resolve(text, &factors, Pound::Mass)?;
        if as_mass.dim == want {
            Ok(as_mass)
        } else {
            Ok(as_force)
        }
    }

    /// The unit as written (trimmed).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Multiply a value in this unit by this to get SI.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The unit's dimension.
    pub fn dimension(&self) -> Dimension {
        self.dim
    }

    /// Converts a value in this unit to SI.
    pub fn to_si(&self, value: f64) -> f64 {
        value * self.scale
    }

    /// Converts an SI value to this unit.
    pub fn from_si(&self, value_si: f64) -> f64 {
        value_si / self.scale
    }
}

/// One factor of an expression: a symbol and its exponent.
#[derive(Debug, Clone, PartialEq)]
struct Factor {
    name: String,
    exp: i8,
}

fn bad(text: &str, reason: impl Into<String>) -> UnitError {
    UnitError::BadUnit {
        text: text.to_string(),
        reason: reason.into(),
    }
}

fn is_symbol_char(c: char) -> bool {
    c.is_alphabetic() || c == '%' || c == '°'
}

/// Splits an expression into factors with signed exponents.
fn factors(text: &str) -> Result<Vec<Factor>, UnitError> {
    let t = text.trim();
    if t.is_empty() || t == "1" {
        return Ok(Vec::new());
    }
    let chars: Vec<char> = t.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    // Sign applied to the next factor: +1 after `*`, -1 after `/`.
    let mut sign: i8 = 1;
    let mut expect_symbol = true;
    // `1/s`: an empty numerator.
    if chars.len() > 2 && chars[0] == '1' && chars[1] == '/' {
        i = 2;
        sign = -1;
    }
    while i < chars.len() {
        let c = chars[i];
        if expect_symbol {
            if !is_symbol_char(c) {
                return Err(bad(t, format!("expected a unit symbol at `{c}`")));
            }
            let start = i;
            while i < chars.len() && is_symbol_char(chars[i]) {
                i += 1;
            }
            let name: String = chars[start..i].iter().collect();
            // The report abbreviates with a dot: `in.`, `lb-in.-sec`.
            if i < chars.len() && chars[i] == '.' {
                i += 1;
            }
            let mut exp: i8 = 1;
            if i < chars.len() {
                match chars[i] {
                    '^' => {
                        i += 1;
                        let start = i;
                        if i < chars.len() && (chars[i] == '-' || chars[i] == '+') {
                            i += 1;
                        }
                        while i < chars.len() && chars[i].is_ascii_digit() {
                            i += 1;
                        }
                        let digits: String = chars[start..i].iter().collect();
                        exp = digits
                            .parse::<i8>()
                            .map_err(|_| bad(t, format!("bad exponent after `{name}^`")))?;
                        if exp == 0 {
                            return Err(bad(t, format!("exponent 0 on `{name}`")));
                        }
                    }
                    '²' => {
                        exp = 2;
                        i += 1;
                    }
                    '³' => {
                        exp = 3;
                        i += 1;
                    }
                    _ => {}
                }
            }
            out.push(Factor {
                name,
                exp: exp.saturating_mul(sign),
            });
            expect_symbol = false;
        } else {
            sign = match c {
                '*' | '·' | '-' => 1,
                '/' => -1,
                c if c.is_whitespace() => {
                    return Err(bad(
                        t,
                        "spaces are not allowed inside a unit; join symbols with `*` or `/`",
                    ));
                }
                c => return Err(bad(t, format!("unexpected `{c}`"))),
            };
            i += 1;
            expect_symbol = true;
        }
    }
    if expect_symbol {
        return Err(bad(t, "the unit ends with an operator"));
    }
    Ok(out)
}

fn resolve(text: &str, factors: &[Factor], pound: Pound) -> Result<Unit, UnitError> {
    let mut scale = 1.0;
    let mut dim = Dimension::NONE;
    let mut has_pound = false;
    for f in factors {
        let (sc, dm) = lookup(&f.name, pound).ok_or_else(|| UnitError::UnknownUnit {
            unit: f.name.clone(),
            text: text.trim().to_string(),
            hint: hint_for(&f.name),
        })?;
        has_pound |= f.name == "lb" || f.name == "lbs";
        scale *= sc.powi(i32::from(f.exp));
        dim = dim * dm.powi(f.exp);
    }
    Ok(Unit {
        text: text.trim().to_string(),
        scale,
        dim,
        has_pound,
    })
}

/// A hint for a symbol people commonly mistype or expect to exist.
fn hint_for(name: &str) -> String {
    let hint = match name {
        "gram" | "grams" | "gr" => "; masses are written in kg or lb (`g` means standard gravity)",
        "sec." | "secs" | "seconds" | "second" => "; write `s`",
        "Gs" | "gs" | "gees" => "; write `g` (standard gravity)",
        "lbs." | "pound" | "pounds" => "; write `lbf` for a force or `lb` for a weight",
        "Nm" => "; write `N*m`",
        "kph" | "kmh" => "; write `km/h`, `m/s` or `ft/s`",
        "kbit_s" | "Mbit_s" => "; write `kbit/s` or `Mbit/s`",
        "KHz" | "khz" => "; write `kHz`",
        "hz" => "; write `Hz`",
        "n" => "; write `N` (newton)",
        "kn" | "KN" => "; write `kN`",
        "KSI" | "Ksi" => "; write `ksi`",
        "gpa" | "GPA" | "mpa" | "MPA" => "; write `GPa` or `MPa`",
        "LB" | "LBF" | "Lbf" => "; write `lbf`",
        "M" => "; write `m` (metre)",
        "S" => "; write `s` (second)",
        "IN" | "In" => "; write `in`",
        _ => "",
    };
    hint.to_string()
}

/// Every symbol the parser accepts, for documentation and `--help` text.
pub fn known_symbols() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = SYMBOLS
        .iter()
        .flat_map(|s| s.names.iter().copied())
        .collect();
    v.push("lb");
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(t: &str) -> Unit {
        match Unit::parse(t) {
            Ok(u) => u,
            Err(e) => panic!("{t}: {e}"),
        }
    }

    #[test]
    fn table_ii_units() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        assert!(close(unit("lb/in").scale(), POUND_FORCE_N / INCH_M));
        assert_eq!(unit("lb/in").dimension(), Dimension::STIFFNESS);
        assert_eq!(unit("lb/in^2").dimension(), Dimension::PRESSURE);
        assert_eq!(
            unit("lb/in^3").dimension(),
            Dimension::FORCE / Dimension::LENGTH.powi(3)
        );
        assert_eq!(unit("lb*s/in").dimension(), Dimension::DAMPING);
        assert_eq!(unit("lb*in").dimension(), Dimension::MOMENT);
        assert_eq!(unit("lb*in*s").dimension(), Dimension::ROTATIONAL_DAMPING);
        assert_eq!(unit("lb*in*s^2").dimension(), Dimension::INERTIA);
        assert_eq!(unit("rad").dimension(), Dimension::ANGLE);
        assert_eq!(unit("deg").dimension(), Dimension::ANGLE);
        assert_eq!(unit("1").dimension(), Dimension::NONE);
        // the report's own spelling
        assert_eq!(
            unit("lb-in.-sec").dimension(),
            Dimension::ROTATIONAL_DAMPING
        );
        assert!(close(unit("lb-in.-sec").scale(), unit("lb*in*s").scale()));
    }

    #[test]
    fn left_to_right_division() {
        assert_eq!(unit("m/s^2").dimension(), Dimension::ACCELERATION);
        assert_eq!(unit("m/s/s").dimension(), Dimension::ACCELERATION);
        assert_eq!(unit("lb/in*s").dimension(), Dimension::DAMPING);
        assert_eq!(unit("kg·m²").dimension(), Dimension::INERTIA);
        assert_eq!(unit("Mbit/s").dimension(), Dimension::DATA_RATE);
        assert_eq!(unit("g/s").dimension(), Dimension::JERK);
    }

    #[test]
    fn pound_mass_only_where_needed() {
        let m = Unit::parse_for("lb", Dimension::MASS).unwrap();
        assert_eq!(m.dimension(), Dimension::MASS);
        assert!((m.scale() - POUND_MASS_KG).abs() < 1e-15);
        let f = Unit::parse_for("lb", Dimension::FORCE).unwrap();
        assert_eq!(f.dimension(), Dimension::FORCE);
        let i = Unit::parse_for("lb*in^2", Dimension::INERTIA).unwrap();
        assert_eq!(i.dimension(), Dimension::INERTIA);
        // lbf stays a force even where a mass is wanted: the caller reports it
        let lbf = Unit::parse_for("lbf", Dimension::MASS).unwrap();
        assert_eq!(lbf.dimension(), Dimension::FORCE);
    }

    #[test]
    fn material_and_vehicle_units() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        assert!(close(unit("ksi").scale(), 1e3 * PSI_PA));
        assert!(close(unit("Msi").scale(), 1e6 * PSI_PA));
        assert_eq!(unit("GPa").dimension(), Dimension::PRESSURE);
        assert!(close(unit("mph").scale(), 0.44704));
        assert_eq!(unit("mph").dimension(), Dimension::VELOCITY);
        assert_eq!(
            unit("in*lb/rad").dimension(),
            Dimension::MOMENT / Dimension::ANGLE
        );
    }

    #[test]
    fn bad_expressions() {
        assert!(matches!(
            Unit::parse("lb s"),
            Err(UnitError::BadUnit { .. })
        ));
        assert!(matches!(Unit::parse("m/"), Err(UnitError::BadUnit { .. })));
        assert!(matches!(Unit::parse("m^x"), Err(UnitError::BadUnit { .. })));
        match Unit::parse("grams") {
            Err(UnitError::UnknownUnit { hint, .. }) => assert!(hint.contains("gravity")),
            other => panic!("{other:?}"),
        }
    }
}
