//! The simulator's inputs in the lab's terms: a catalog pulse as the
//! model's input ([`ShapePulse`]), seat presets as model parameters, Table
//! II code overrides, and the parsers of values with units (every one
//! through `sled-units`).

use std::path::Path;

use sled_config::{SeatPreset, builtin, load};
use sled_model::{PulseInput, SeatParams, table2};
use sled_pulse::{Catalog, Pulse, Shape};
use sled_units::{Dimension, Expected, parse_as, parse_in, parse_one_of};

use crate::error::{Context, Result, StudyError};

/// The report's asterisk on a Chapter 2 data sheet: "seat damping
/// coefficients are zero in computer program" — the leg dampers CAY2F and
/// CAY2R (column C's values; CAX2 is the horizontal limiter's and stays).
pub use sled_model::study::ZERO_DAMPING_CODES as ZERO_DAMPING;

// ---------------------------------------------------------------- values

/// A Table II code and its value in the code's report unit.
#[derive(Debug, Clone, PartialEq)]
pub struct CodeValue {
    /// The Table II code (`CAY2F`).
    pub code: &'static str,
    /// Its value in the code's Table II unit.
    pub value: f64,
}

/// `CODE=VALUE`: the value with any unit of the code's dimension, or a bare
/// number in the code's Table II unit.
pub fn set_arg(text: &str) -> Result<CodeValue, String> {
    let (code, value) = text
        .split_once('=')
        .ok_or_else(|| format!("`{text}` is not CODE=VALUE (e.g. CAY2F=\"0 lb*s/in\")"))?;
    let spec = code_spec(code.trim())?;
    let value = code_value(spec, value)?;
    Ok(CodeValue {
        code: spec.code,
        value,
    })
}

/// A Table II code by name, with the nearest known one when it is unknown.
pub fn code_spec(code: &str) -> Result<&'static table2::CodeSpec, String> {
    table2::spec(code).ok_or_else(|| {
        let codes: Vec<&str> = table2::CODES.iter().map(|s| s.code).collect();
        match sled_config::walk::suggest(code, &codes) {
            Some(s) => format!("unknown Table II code `{code}` (did you mean `{s}`?)"),
            None => {
                format!("unknown Table II code `{code}` (codes are Table II's: AM23, CAB1, W1, …)")
            }
        }
    })
}

/// A value for `spec`: any unit of its dimension, or a bare number in its unit.
pub fn code_value(spec: &table2::CodeSpec, text: &str) -> Result<f64, String> {
    let t = text.trim();
    if let Ok(v) = t.parse::<f64>()
        && v.is_finite()
    {
        return Ok(v);
    }
    parse_in(t, spec.unit).map_err(|e| format!("{}: {e}", spec.code))
}

/// A load-limiter setting: a force or G's of passenger-plus-seat weight,
/// read as a test file reads it ([`sled_config::LoadLimiter::from_quantity`]).
pub fn load_limiter_arg(text: &str) -> Result<sled_config::LoadLimiter, String> {
    let q = parse_one_of(
        text,
        &[
            Expected::dim(Dimension::FORCE),
            Expected::described(
                Dimension::ACCELERATION,
                "G's of passenger-plus-seat weight (e.g. `25g`)",
                "g",
            ),
        ],
    )
    .map_err(|e| e.to_string())?;
    let ll = sled_config::LoadLimiter::from_quantity(&q);
    let v = match ll.model() {
        sled_model::LoadLimiter::Lbf(v) | sled_model::LoadLimiter::G(v) => v,
    };
    if v.is_nan() || v <= 0.0 {
        return Err(format!(
            "the load-limiter setting must be positive, got `{text}`"
        ));
    }
    Ok(ll)
}

/// A length, in inches.
pub fn length_in_arg(text: &str) -> Result<f64, String> {
    let q = parse_as(text, &Expected::dim(Dimension::LENGTH)).map_err(|e| e.to_string())?;
    let v = q.value_si() / sled_units::constants::INCH_M;
    if v < 0.0 {
        return Err(format!("must not be negative, got `{text}`"));
    }
    Ok(v)
}

/// A positive time, in seconds.
pub fn time_s_arg(text: &str) -> Result<f64, String> {
    let q = parse_as(text, &Expected::dim(Dimension::TIME)).map_err(|e| e.to_string())?;
    let v = q.value_si();
    if v.is_nan() || v <= 0.0 {
        return Err(format!("must be a positive time, got `{text}`"));
    }
    Ok(v)
}

// ---------------------------------------------------------------- pulses and seats

/// A pulse by catalog id (`fig17:3`, `fig3:LL2(...)`, `far25.562:test2`) or
/// by a path to a `.csv` or `.toml` pulse file.
pub fn pulse(id: &str, catalog: &Catalog) -> Result<Pulse> {
    match load::resolve_pulse(id, catalog, Path::new(".")) {
        Ok(p) => Ok(p),
        // The catalog's own message names the id and what exists.
        Err(e @ sled_config::ConfigError::Pulse(_)) => Err(e.into()),
        Err(e) => Err(e).with_context(|| format!("pulse file `{id}`")),
    }
}

/// A catalog pulse as the simulator's input, ending integration steps on its
/// corners.
#[derive(Debug, Clone)]
pub struct ShapePulse {
    shape: Shape,
    breaks_s: Vec<f64>,
}

impl ShapePulse {
    /// The input for `shape`.
    pub fn new(shape: &Shape) -> ShapePulse {
        let mut breaks_s = Vec::new();
        corners(shape, 0.0, &mut breaks_s);
        breaks_s.retain(|t| t.is_finite() && *t > 0.0);
        breaks_s.sort_by(f64::total_cmp);
        breaks_s.dedup();
        ShapePulse {
            shape: shape.clone(),
            breaks_s,
        }
    }
}

impl PulseInput for ShapePulse {
    fn pulse_g(&self, t_s: f64) -> f64 {
        self.shape.accel_g(t_s)
    }
    fn breakpoints_s(&self) -> Vec<f64> {
        self.breaks_s.clone()
    }
}

/// Where a shape has a corner (or a peak): the integrator ends steps there.
/// `sled-pulse` computes the same times for its peak search but keeps them
/// private (asked for in the simcli report).
fn corners(shape: &Shape, offset: f64, out: &mut Vec<f64>) {
    match shape {
        Shape::Triangle {
            duration_s, rise_s, ..
        }
        | Shape::HalfSine {
            duration_s, rise_s, ..
        }
        | Shape::Haversine {
            duration_s, rise_s, ..
        } => out.extend([offset + rise_s, offset + duration_s]),
        Shape::Trapezoid {
            rise_s,
            plateau_s,
            fall_s,
            ..
        } => out.extend([
            offset + rise_s,
            offset + rise_s + plateau_s,
            offset + rise_s + plateau_s + fall_s,
        ]),
        Shape::Rectangle { duration_s, .. } => out.push(offset + duration_s),
        Shape::Spiked { base, spikes } => {
            corners(base, offset, out);
            for s in spikes {
                out.extend([offset + s.start_s, offset + s.start_s + s.duration_s]);
            }
        }
        Shape::Repeated {
            pulse,
            count,
            period_s,
        } => {
            for i in 0..*count {
                corners(pulse, offset + f64::from(i) * period_s, out);
            }
        }
        Shape::Sum { parts } => {
            for p in parts {
                out.push(offset + p.start_s);
                corners(&p.shape, offset + p.start_s, out);
            }
        }
        Shape::Tabulated(t) => out.extend(t.times().iter().map(|x| offset + x)),
    }
}

/// A seat preset by name (`A`, `B`, `C`) or file.
pub fn seat_preset(arg: &str) -> Result<SeatPreset> {
    let t = arg.trim();
    if t.len() == 1 && table2::Column::from_letter(t).is_some() {
        return builtin::seat_preset(t).with_context(|| format!("seat preset `{t}`"));
    }
    load::load_seat(Path::new(t)).with_context(|| format!("--seat `{t}`"))
}

/// The simulator's parameters for a preset.
pub fn seat_params(preset: &SeatPreset) -> Result<SeatParams> {
    SeatParams::from_codes(preset.values.iter().map(|(k, v)| (*k, *v)))
        .with_context(|| format!("seat preset `{}`", preset.name))
}

/// `params` with `codes` set to zero (the report's asterisk: [`ZERO_DAMPING`]).
pub fn zero_codes(params: &mut SeatParams, codes: &[&str]) -> Result<()> {
    for c in codes {
        params.set_code(c, 0.0)?;
    }
    Ok(())
}

/// Sets each override, naming the code when it is refused.
pub fn apply_overrides(params: &mut SeatParams, overrides: &[CodeValue]) -> Result<()> {
    for o in overrides {
        params
            .set_code(o.code, o.value)
            .with_context(|| format!("--set {}", o.code))?;
    }
    Ok(())
}

/// An error from a list parser, naming the argument and item.
pub(crate) fn item_error(arg: &str, item: &str, why: String) -> StudyError {
    StudyError::Invalid(format!("{arg} `{item}`: {why}"))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn load_limiter_settings_read_as_test_files_read_them() {
        // A force is kept in newtons and a G setting as G's; the model sees
        // the one conversion of sled-config.
        let f = load_limiter_arg("5660lbf").unwrap();
        match f.model() {
            sled_model::LoadLimiter::Lbf(v) => assert!((v - 5660.0).abs() < 1e-9, "{v}"),
            other => panic!("{other:?}"),
        }
        let g = load_limiter_arg("25g").unwrap();
        match g.model() {
            sled_model::LoadLimiter::G(v) => assert!((v - 25.0).abs() < 1e-12, "{v}"),
            other => panic!("{other:?}"),
        }
        let e = load_limiter_arg("-5lbf").unwrap_err();
        assert!(e.contains("must be positive"), "{e}");
        assert!(load_limiter_arg("5in").is_err());
    }

    #[test]
    fn corners_of_a_triangle_end_the_steps() {
        let shape = Shape::Triangle {
            peak_g: 20.0,
            rise_s: 0.05,
            duration_s: 0.1,
        };
        assert_eq!(ShapePulse::new(&shape).breakpoints_s(), vec![0.05, 0.1]);
    }

    #[test]
    fn unknown_codes_are_named_with_a_suggestion() {
        let e = set_arg("CAY2G=0").unwrap_err();
        assert!(e.contains("unknown Table II code `CAY2G`"), "{e}");
        assert!(e.contains("did you mean"), "{e}");
        assert_eq!(set_arg("RB=9000").unwrap().value, 9000.0);
    }
}
