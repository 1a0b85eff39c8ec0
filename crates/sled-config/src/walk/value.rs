//! Reading one TOML value: a quantity with its unit (in SI, or in a given unit), a string, a
//! choice among options, a boolean, an integer or a number; and the range checks. Each
//! problem becomes a diagnostic at the value, and the reader gets `None`.

use sled_units::{Expected, parse_as};

use toml::Spanned;
use toml::de::DeValue;

use super::words::{fmt_num, quote_list, suggest, type_name};
use super::{Ctx, Located};

/// Number of a TOML integer or float.
fn as_f64(v: &DeValue<'_>) -> Option<f64> {
    match v {
        DeValue::Integer(i) => i64::from_str_radix(&i.as_str().replace('_', ""), i.radix())
            .ok()
            .map(|x| x as f64),
        DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
        _ => None,
    }
}

/// Reads a quantity from a value.
pub fn value_quantity(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Spanned<DeValue<'_>>,
    exp: &Expected,
) -> Option<Located<f64>> {
    match v.get_ref() {
        DeValue::String(s) => match parse_as(s, exp) {
            Ok(q) => Some(Located {
                value: q.value_si(),
                span: v.span(),
            }),
            Err(e) => {
                ctx.error(&v.span(), field, e.to_string());
                None
            }
        },
        other => {
            if let (true, Some(x)) = (exp.dimension().is_none(), as_f64(other)) {
                return Some(Located {
                    value: x,
                    span: v.span(),
                });
            }
            let key = field.rsplit('.').next().unwrap_or(field);
            let unit = if exp.example().is_empty() {
                "<unit>"
            } else {
                exp.example()
            };
            let example = match as_f64(other) {
                Some(x) => format!("{key} = \"{x} {unit}\""),
                None => format!("{key} = \"<number> {unit}\""),
            };
            ctx.error(
                &v.span(),
                field,
                format!(
                    "expected {} written as a string with its unit (e.g. `{example}`), got {}",
                    exp.describe(),
                    type_name(other)
                ),
            );
            None
        }
    }
}

/// Reads a value in `unit` (exact when written in that unit; see
/// [`sled_units::parse_in`]); TOML numbers only where `unit` is a pure number.
pub fn value_in_unit(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Spanned<DeValue<'_>>,
    unit: &str,
    exp: &Expected,
) -> Option<Located<f64>> {
    match v.get_ref() {
        DeValue::String(s) => match sled_units::parse_in(s, unit) {
            Ok(x) => Some(Located {
                value: x,
                span: v.span(),
            }),
            Err(e) => {
                ctx.error(&v.span(), field, e.to_string());
                None
            }
        },
        _ => value_quantity(ctx, field, v, exp),
    }
}

/// Reads a string from a value.
pub fn value_string(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Spanned<DeValue<'_>>,
) -> Option<Located<String>> {
    match v.get_ref() {
        DeValue::String(s) => Some(Located {
            value: s.to_string(),
            span: v.span(),
        }),
        other => {
            ctx.error(
                &v.span(),
                field,
                format!("expected a string, got {}", type_name(other)),
            );
            None
        }
    }
}

pub(super) fn value_choice(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Spanned<DeValue<'_>>,
    options: &[&str],
) -> Option<Located<String>> {
    let s = value_string(ctx, field, v)?;
    if options.contains(&s.value.as_str()) {
        return Some(s);
    }
    let hint = match suggest(&s.value, options) {
        Some(x) => format!(" (did you mean `{x}`?)"),
        None => String::new(),
    };
    ctx.error(
        &v.span(),
        field,
        format!(
            "expected one of {}, got `{}`{hint}",
            quote_list(options),
            s.value
        ),
    );
    None
}

pub(super) fn value_bool(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Spanned<DeValue<'_>>,
) -> Option<Located<bool>> {
    match v.get_ref() {
        DeValue::Boolean(b) => Some(Located {
            value: *b,
            span: v.span(),
        }),
        other => {
            ctx.error(
                &v.span(),
                field,
                format!("expected true or false, got {}", type_name(other)),
            );
            None
        }
    }
}

pub(super) fn value_integer(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Spanned<DeValue<'_>>,
    min: i64,
    max: i64,
) -> Option<Located<i64>> {
    let n = match v.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).ok(),
        _ => None,
    };
    match n {
        Some(n) if (min..=max).contains(&n) => Some(Located {
            value: n,
            span: v.span(),
        }),
        Some(n) => {
            ctx.error(
                &v.span(),
                field,
                format!("{n} is out of range: expected an integer from {min} to {max}"),
            );
            None
        }
        None => {
            ctx.error(
                &v.span(),
                field,
                format!(
                    "expected an integer from {min} to {max}, got {}",
                    type_name(v.get_ref())
                ),
            );
            None
        }
    }
}

pub(super) fn value_number(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Spanned<DeValue<'_>>,
) -> Option<Located<f64>> {
    match v.get_ref() {
        DeValue::String(s) => match parse_as(s, &Expected::dim(sled_units::Dimension::NONE)) {
            Ok(q) => Some(Located {
                value: q.value_si(),
                span: v.span(),
            }),
            Err(e) => {
                ctx.error(&v.span(), field, e.to_string());
                None
            }
        },
        other => match as_f64(other) {
            Some(x) if x.is_finite() => Some(Located {
                value: x,
                span: v.span(),
            }),
            _ => {
                ctx.error(
                    &v.span(),
                    field,
                    format!("expected a number, got {}", type_name(other)),
                );
                None
            }
        },
    }
}

/// Checks `lo ≤ value ≤ hi` (SI), reporting with the value shown in `unit`.
pub fn check_range(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &Located<f64>,
    lo: f64,
    hi: f64,
    unit: &str,
    why: &str,
) -> bool {
    if v.value >= lo && v.value <= hi {
        return true;
    }
    let show = |x: f64| -> String {
        match sled_units::Unit::parse(unit) {
            Ok(u) if !unit.is_empty() => format!("{} {unit}", fmt_num(u.from_si(x))),
            _ => fmt_num(x),
        }
    };
    ctx.error(
        &v.span,
        field,
        format!(
            "{} is out of range: expected {} to {}{}",
            show(v.value),
            show(lo),
            show(hi),
            if why.is_empty() {
                String::new()
            } else {
                format!(" ({why})")
            }
        ),
    );
    false
}

/// Checks `value ≥ 0`.
pub fn check_nonneg(ctx: &mut Ctx<'_>, field: &str, v: &Located<f64>, unit: &str) -> bool {
    if v.value >= 0.0 {
        return true;
    }
    let shown = match sled_units::Unit::parse(unit) {
        Ok(u) if !unit.is_empty() => format!("{} {unit}", fmt_num(u.from_si(v.value))),
        _ => fmt_num(v.value),
    };
    ctx.error(
        &v.span,
        field,
        format!("{shown} is out of range: must not be negative"),
    );
    false
}

/// Checks `value > 0`.
pub fn check_positive(ctx: &mut Ctx<'_>, field: &str, v: &Located<f64>, unit: &str) -> bool {
    if v.value > 0.0 && v.value.is_finite() {
        return true;
    }
    let shown = match sled_units::Unit::parse(unit) {
        Ok(u) if !unit.is_empty() => format!("{} {unit}", fmt_num(u.from_si(v.value))),
        _ => fmt_num(v.value),
    };
    ctx.error(
        &v.span,
        field,
        format!("{shown} is out of range: must be > 0"),
    );
    false
}
