//! Seat presets: every code of Table II by its report name, written with
//! units, handed out as code → value in the report's unit
//! ([`sled_model::table2::CodeSpec::unit`]: lb, in, s, rad and their
//! products), which is what the simulator's parameter struct is built from.
//!
//! ```toml
//! [seat]
//! name = "B"
//! description = "Table II column B: the standard case"
//! source = "USAAVLABS TR 67-17, Table II"
//! # base = "B"   # optional: start from a Table II column and override codes
//!
//! [codes]
//! AM23 = "50 lb*in"
//! CAB1 = "200 lb/in"      # or "35.03 N/mm": any unit of the same dimension
//! U = 0.70                # pure numbers without unit
//! ```

use std::collections::BTreeMap;

use sled_model::table2::{self, CodeSpec, Column};
use sled_units::Expected;

use crate::walk::{Ctx, Located, Table, quote_list, suggest, value_in_unit};

/// A seat preset: Table II codes and their values in the report's units.
#[derive(Debug, Clone, PartialEq)]
pub struct SeatPreset {
    /// Name (`A`, `B`, `C`, or a lab's own).
    pub name: String,
    /// What it is.
    pub description: String,
    /// Where the values come from.
    pub source: String,
    /// Code → value in [`CodeSpec::unit`].
    pub values: BTreeMap<&'static str, f64>,
    /// The preset's `[uncertainty]`: distributions that replace or extend
    /// the shipped ones for this seat (`crate::uncertainty::resolve`).
    pub uncertainty: Option<crate::UncertaintySpec>,
}

impl SeatPreset {
    /// A Table II column exactly as `sled_model::table2` reads it.
    pub fn from_column(col: Column) -> SeatPreset {
        let letter = match col {
            Column::A => "A",
            Column::B => "B",
            Column::C => "C",
        };
        SeatPreset {
            name: letter.to_string(),
            description: format!("Table II column {letter}"),
            source: "USAAVLABS TR 67-17, Table II, as read in sled_model::table2".into(),
            values: table2::CODES
                .iter()
                .map(|s| (s.code, s.value(col)))
                .collect(),
            uncertainty: None,
        }
    }

    /// A code's value in its report unit.
    pub fn value(&self, code: &str) -> Option<f64> {
        self.values.get(code).copied()
    }

    /// The report unit a code's value is held in.
    pub fn unit(code: &str) -> Option<&'static str> {
        table2::spec(code).map(|s| s.unit)
    }

    /// W1 + … + W8, lb.
    pub fn passenger_weight_lb(&self) -> f64 {
        (1..=8)
            .filter_map(|i| self.values.get(format!("W{i}").as_str()).copied())
            .sum()
    }

    /// WS, lb.
    pub fn seat_weight_lb(&self) -> f64 {
        self.value("WS").unwrap_or(0.0)
    }

    /// Passenger plus seat, lb: what a load-limiter setting in G's multiplies
    /// (25 g × 226.4 lb = 5660 lb for column B).
    pub fn occupied_weight_lb(&self) -> f64 {
        self.passenger_weight_lb() + self.seat_weight_lb()
    }

    /// This preset with some codes replaced.
    pub fn with_overrides(&self, overrides: &BTreeMap<&'static str, f64>) -> SeatPreset {
        let mut p = self.clone();
        for (k, v) in overrides {
            p.values.insert(k, *v);
        }
        p
    }
}

/// Reads one code's value: the code must be in Table II and the value of
/// its dimension; returns it in the report unit.
pub(crate) fn parse_code(
    ctx: &mut Ctx<'_>,
    table_path: &str,
    key: &Located<String>,
    v: &toml::Spanned<toml::de::DeValue<'_>>,
) -> Option<(&'static CodeSpec, f64)> {
    let field = format!("{table_path}.{}", key.value);
    let Some(spec) = table2::spec(&key.value) else {
        let codes: Vec<&str> = table2::CODES.iter().map(|s| s.code).collect();
        let hint = match suggest(&key.value, &codes) {
            Some(s) => format!("did you mean `{s}`?"),
            None => "codes are Table II's, upper case (AM23, CAB1, W1, …)".into(),
        };
        ctx.error(
            &key.span,
            &field,
            format!("unknown Table II code `{}`; {hint}", key.value),
        );
        return None;
    };
    let exp = match Expected::unit_like(spec.unit) {
        Ok(e) => e,
        Err(e) => {
            ctx.error(
                &key.span,
                &field,
                format!("internal: Table II unit `{}`: {e}", spec.unit),
            );
            return None;
        }
    };
    let q = value_in_unit(ctx, &field, v, spec.unit, &exp)?;
    let value = q.value;
    if spec.code.starts_with('W') && value <= 0.0 {
        ctx.error(
            &q.span,
            &field,
            format!("a weight must be > 0, got {value} lb"),
        );
        return None;
    }
    Some((spec, value))
}

/// Reads a seat preset from its root table.
pub(crate) fn parse(mut root: Table<'_, '_>, ctx: &mut Ctx<'_>) -> Option<SeatPreset> {
    let (name, description, source, base) = match root.table(ctx, "seat") {
        Some(mut t) => {
            let n = t.string(ctx, "name");
            let d = t.opt_string(ctx, "description");
            let s = t.opt_string(ctx, "source");
            let b = t.opt_choice(ctx, "base", &["A", "B", "C"]);
            t.finish(ctx);
            (n, d, s, b)
        }
        None => (None, None, None, None),
    };
    let base_col = base.as_ref().and_then(|b| Column::from_letter(&b.value));
    let mut values: BTreeMap<&'static str, f64> = match base_col {
        Some(c) => SeatPreset::from_column(c).values,
        None => BTreeMap::new(),
    };
    let mut ok = true;
    match root.table(ctx, "codes") {
        Some(mut t) => {
            // Codes written but invalid are reported once, not also as missing.
            let mut written = std::collections::BTreeSet::new();
            for (key, v) in t.entries() {
                written.insert(key.value.clone());
                match parse_code(ctx, "codes", &key, v) {
                    Some((spec, value)) => {
                        values.insert(spec.code, value);
                    }
                    None => ok = false,
                }
            }
            let missing: Vec<&str> = table2::CODES
                .iter()
                .map(|s| s.code)
                .filter(|c| !values.contains_key(c) && !written.contains(*c))
                .collect();
            if !missing.is_empty() {
                ctx.error(
                    &t.span(),
                    "codes",
                    format!(
                        "missing Table II codes {}: a preset gives every code, or names a `base` column (A, B or C) in [seat] to start from",
                        quote_list(&missing)
                    ),
                );
                ok = false;
            }
            t.finish(ctx);
        }
        None => ok = false,
    }
    let uncertainty = crate::uncertainty::parse_section(&mut root, ctx);
    root.finish(ctx);
    if !ok {
        return None;
    }
    let uncertainty = uncertainty?;
    Some(SeatPreset {
        name: name?.value,
        description: description.map(|d| d.value).unwrap_or_default(),
        source: source.map(|s| s.value).unwrap_or_default(),
        values,
        uncertainty,
    })
}
