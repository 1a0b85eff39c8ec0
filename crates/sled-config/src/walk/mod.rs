//! A walker over a spanned TOML document that records every problem and
//! keeps going, so `sledctl config check` can report all errors of a file.
//!
//! Each typed reader asks a [`Table`] for the keys it knows; a missing key,
//! a value of the wrong type, a quantity with the wrong unit or a value out
//! of range becomes a [`Diagnostic`] at the value's (or the table header's)
//! line and column, and the reader gets `None` and carries on. When a table
//! is finished, every key nobody asked for is reported as unknown, with the
//! nearest known key as a suggestion. Syntax errors stop the walk: each one
//! is reported, but a half-parsed document would only add noise.
//!
//! The mock engineer's `[mock]` section and any later section use the same
//! walker: write a `fn parse(table: Table, ctx: &mut Ctx) -> Option<T>`.
//!
//! The parts: this file ([`Ctx`], [`Table`]: the walk and its keys), `value` (reading one
//! value: a quantity with its unit, a string, a choice, a number; range checks) and `words`
//! (how messages name things: TOML types, suggestions, lists, numbers).

mod value;
mod words;

pub use value::{
    check_nonneg, check_positive, check_range, value_in_unit, value_quantity, value_string,
};
pub use words::{fmt_num, quote_list, suggest};

use std::ops::Range;

use sled_units::{Expected, Quantity, parse_one_of};

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::error::Diagnostic;
use crate::source::Source;
use value::{value_bool, value_choice, value_integer, value_number};
use words::type_name;

/// A value with the byte span it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Located<T> {
    /// The value.
    pub value: T,
    /// Where it is in the file.
    pub span: Range<usize>,
}

/// Collects diagnostics for one file.
#[derive(Debug)]
pub struct Ctx<'s> {
    src: &'s Source,
    diags: Vec<Diagnostic>,
}

impl<'s> Ctx<'s> {
    /// A context for `src`.
    pub fn new(src: &'s Source) -> Ctx<'s> {
        Ctx {
            src,
            diags: Vec::new(),
        }
    }

    /// The source.
    pub fn source(&self) -> &'s Source {
        self.src
    }

    /// Records a problem at `span` in `field`.
    pub fn error(&mut self, span: &Range<usize>, field: &str, message: impl Into<String>) {
        let (line, column) = self.src.line_col(span.start);
        self.diags.push(Diagnostic {
            file: self.src.name().to_string(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
        });
    }

    /// Whether anything was recorded.
    pub fn has_errors(&self) -> bool {
        !self.diags.is_empty()
    }

    /// The diagnostics in file order, duplicates removed.
    pub fn into_diagnostics(mut self) -> Vec<Diagnostic> {
        self.diags.sort();
        self.diags.dedup();
        self.diags
    }
}

/// Parses the document, recording every syntax error. `None` when there
/// were any.
pub fn parse_document<'i>(src: &'i Source, ctx: &mut Ctx<'_>) -> Option<Spanned<DeTable<'i>>> {
    let (doc, errors) = DeTable::parse_recoverable(src.text());
    if errors.is_empty() {
        return Some(doc);
    }
    // One error per line: after the first, the parser's recovery mostly
    // reports consequences of it.
    let mut lines_seen = std::collections::BTreeSet::new();
    for e in errors {
        let span = e.span().unwrap_or(0..0);
        if lines_seen.insert(src.line_col(span.start).0) {
            ctx.error(&span, "", format!("TOML syntax: {}", e.message()));
        }
    }
    None
}

/// One table of the document being read.
#[derive(Debug)]
pub struct Table<'a, 'i> {
    path: String,
    span: Range<usize>,
    map: &'a DeTable<'i>,
    known: Vec<&'static str>,
    any_key: bool,
}

impl<'a, 'i> Table<'a, 'i> {
    /// The document's top-level table.
    pub fn root(doc: &'a Spanned<DeTable<'i>>) -> Table<'a, 'i> {
        Table {
            path: String::new(),
            span: 0..0,
            map: doc.get_ref(),
            known: Vec::new(),
            any_key: false,
        }
    }

    fn child(path: String, value: &'a Spanned<DeValue<'i>>) -> Option<Table<'a, 'i>> {
        match value.get_ref() {
            DeValue::Table(map) => Some(Table {
                path,
                span: value.span(),
                map,
                known: Vec::new(),
                any_key: false,
            }),
            _ => None,
        }
    }

    /// The span of `key`'s value without marking it known (the table's
    /// span when absent).
    pub fn peek_span(&self, key: &str) -> Range<usize> {
        self.map
            .iter()
            .find(|(k, _)| k.get_ref() == key)
            .map_or_else(|| self.span.clone(), |(_, v)| v.span())
    }

    /// The raw value of `key` without marking it known.
    pub fn peek(&self, key: &str) -> Option<&'a DeValue<'i>> {
        let map: &'a DeTable<'i> = self.map;
        map.iter()
            .find(|(k, _)| k.get_ref() == key)
            .map(|(_, v)| v.get_ref())
    }

    /// Dotted path of this table (`sled`, `channel[2]`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Span of the table's header (or inline table).
    pub fn span(&self) -> Range<usize> {
        self.span.clone()
    }

    /// The field path of `key` in this table.
    pub fn field(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// Whether `key` is present (and marks it known).
    pub fn has(&mut self, key: &'static str) -> bool {
        self.lookup(key).is_some()
    }

    /// The raw value of `key`, marking it known.
    pub fn lookup(&mut self, key: &'static str) -> Option<&'a Spanned<DeValue<'i>>> {
        if !self.known.contains(&key) {
            self.known.push(key);
        }
        let map: &'a DeTable<'i> = self.map;
        map.iter().find(|(k, _)| k.get_ref() == key).map(|(_, v)| v)
    }

    /// Span of `key`'s value, or of the table if absent.
    pub fn span_of(&mut self, key: &'static str) -> Range<usize> {
        self.lookup(key)
            .map_or_else(|| self.span.clone(), Spanned::span)
    }

    fn missing(&self, ctx: &mut Ctx<'_>, key: &str, what: &str) {
        let field = self.field(key);
        let place = if self.path.is_empty() {
            "the file".to_string()
        } else {
            format!("[{}]", self.path)
        };
        ctx.error(
            &self.span,
            &field,
            format!("missing field `{key}` in {place}: expected {what}"),
        );
    }

    fn required(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        what: &str,
    ) -> Option<&'a Spanned<DeValue<'i>>> {
        let v = self.lookup(key);
        if v.is_none() {
            self.missing(ctx, key, what);
        }
        v
    }

    /// A quantity written with its unit (`"5 m"`), converted to SI.
    pub fn quantity(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        exp: &Expected,
    ) -> Option<Located<f64>> {
        let v = self.required(ctx, key, exp.describe())?;
        value_quantity(ctx, &self.field(key), v, exp)
    }

    /// A quantity read in `unit` (exact when written in it), e.g. an
    /// acceleration in g.
    pub fn in_unit(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        unit: &str,
        exp: &Expected,
    ) -> Option<Located<f64>> {
        let v = self.required(ctx, key, exp.describe())?;
        value_in_unit(ctx, &self.field(key), v, unit, exp)
    }

    /// An optional quantity read in `unit`.
    pub fn opt_in_unit(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        unit: &str,
        exp: &Expected,
    ) -> Option<Located<f64>> {
        let v = self.lookup(key)?;
        value_in_unit(ctx, &self.field(key), v, unit, exp)
    }

    /// An optional quantity.
    pub fn opt_quantity(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        exp: &Expected,
    ) -> Option<Located<f64>> {
        let v = self.lookup(key)?;
        value_quantity(ctx, &self.field(key), v, exp)
    }

    /// A quantity with a default written as text (`"3"`, `"30 s"`); the
    /// default is used when the key is absent. `None` only when invalid.
    pub fn quantity_or(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        exp: &Expected,
        default: f64,
    ) -> Option<Located<f64>> {
        match self.lookup(key) {
            Some(v) => value_quantity(ctx, &self.field(key), v, exp),
            None => Some(Located {
                value: default,
                span: self.span.clone(),
            }),
        }
    }

    /// A quantity of any one of several dimensions.
    pub fn quantity_one_of(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        exp: &[Expected],
    ) -> Option<Located<Quantity>> {
        let what = exp
            .iter()
            .map(Expected::describe)
            .collect::<Vec<_>>()
            .join(" or ");
        let v = self.required(ctx, key, &what)?;
        let field = self.field(key);
        match v.get_ref() {
            DeValue::String(s) => match parse_one_of(s, exp) {
                Ok(q) => Some(Located {
                    value: q,
                    span: v.span(),
                }),
                Err(e) => {
                    ctx.error(&v.span(), &field, e.to_string());
                    None
                }
            },
            other => {
                ctx.error(
                    &v.span(),
                    &field,
                    format!("expected {what} written as a string with its unit (e.g. `{key} = \"5660 lbf\"`), got {}", type_name(other)),
                );
                None
            }
        }
    }

    /// A string.
    pub fn string(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Located<String>> {
        let v = self.required(ctx, key, "a string")?;
        value_string(ctx, &self.field(key), v)
    }

    /// An optional string.
    pub fn opt_string(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Located<String>> {
        let v = self.lookup(key)?;
        value_string(ctx, &self.field(key), v)
    }

    /// One of a fixed set of words.
    pub fn choice(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        options: &[&str],
    ) -> Option<Located<String>> {
        let what = format!("one of {}", quote_list(options));
        let v = self.required(ctx, key, &what)?;
        value_choice(ctx, &self.field(key), v, options)
    }

    /// An optional word of a fixed set.
    pub fn opt_choice(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        options: &[&str],
    ) -> Option<Located<String>> {
        let v = self.lookup(key)?;
        value_choice(ctx, &self.field(key), v, options)
    }

    /// A boolean.
    pub fn boolean(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Located<bool>> {
        let v = self.required(ctx, key, "true or false")?;
        value_bool(ctx, &self.field(key), v)
    }

    /// An optional boolean.
    pub fn opt_bool(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Located<bool>> {
        let v = self.lookup(key)?;
        value_bool(ctx, &self.field(key), v)
    }

    /// An integer in `min..=max`.
    pub fn integer(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        min: i64,
        max: i64,
    ) -> Option<Located<i64>> {
        let what = format!("an integer from {min} to {max}");
        let v = self.required(ctx, key, &what)?;
        value_integer(ctx, &self.field(key), v, min, max)
    }

    /// An optional integer in `min..=max`.
    pub fn opt_integer(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
        min: i64,
        max: i64,
    ) -> Option<Located<i64>> {
        let v = self.lookup(key)?;
        value_integer(ctx, &self.field(key), v, min, max)
    }

    /// A pure number: a TOML number, or a string such as `"0.2"` or `"20 %"`.
    pub fn number(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Located<f64>> {
        let v = self.required(ctx, key, "a number")?;
        value_number(ctx, &self.field(key), v)
    }

    /// An optional pure number.
    pub fn opt_number(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Located<f64>> {
        let v = self.lookup(key)?;
        value_number(ctx, &self.field(key), v)
    }

    /// A required sub-table.
    pub fn table(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Table<'a, 'i>> {
        let what = format!("a table `[{}]`", self.field(key));
        let v = self.required(ctx, key, &what)?;
        self.sub(ctx, key, v)
    }

    /// An optional sub-table.
    pub fn opt_table(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Option<Table<'a, 'i>> {
        let v = self.lookup(key)?;
        self.sub(ctx, key, v)
    }

    fn sub(
        &self,
        ctx: &mut Ctx<'_>,
        key: &str,
        v: &'a Spanned<DeValue<'i>>,
    ) -> Option<Table<'a, 'i>> {
        let field = self.field(key);
        let t = Table::child(field.clone(), v);
        if t.is_none() {
            ctx.error(
                &v.span(),
                &field,
                format!(
                    "expected a table (`[{field}]`), got {}",
                    type_name(v.get_ref())
                ),
            );
        }
        t
    }

    /// An array of tables (`[[channel]]`); absent is empty.
    pub fn array_of_tables(&mut self, ctx: &mut Ctx<'_>, key: &'static str) -> Vec<Table<'a, 'i>> {
        let Some(v) = self.lookup(key) else {
            return Vec::new();
        };
        let field = self.field(key);
        let DeValue::Array(items) = v.get_ref() else {
            ctx.error(
                &v.span(),
                &field,
                format!(
                    "expected an array of tables (`[[{field}]]`), got {}",
                    type_name(v.get_ref())
                ),
            );
            return Vec::new();
        };
        let mut out = Vec::new();
        for (i, item) in items.iter().enumerate() {
            let path = format!("{field}[{i}]");
            match Table::child(path.clone(), item) {
                Some(t) => out.push(t),
                None => ctx.error(
                    &item.span(),
                    &path,
                    format!("expected a table, got {}", type_name(item.get_ref())),
                ),
            }
        }
        out
    }

    /// An array of values; absent is `None`.
    pub fn opt_array(
        &mut self,
        ctx: &mut Ctx<'_>,
        key: &'static str,
    ) -> Option<Vec<&'a Spanned<DeValue<'i>>>> {
        let v = self.lookup(key)?;
        match v.get_ref() {
            DeValue::Array(items) => Some(items.iter().collect()),
            other => {
                ctx.error(
                    &v.span(),
                    &self.field(key),
                    format!("expected an array, got {}", type_name(other)),
                );
                None
            }
        }
    }

    /// Every entry, for tables whose keys are data (`[codes]`, `[nodes]`);
    /// no key of such a table is unknown.
    pub fn entries(&mut self) -> Vec<(Located<String>, &'a Spanned<DeValue<'i>>)> {
        self.any_key = true;
        let map: &'a DeTable<'i> = self.map;
        let mut v: Vec<_> = map
            .iter()
            .map(|(k, v)| {
                (
                    Located {
                        value: k.get_ref().to_string(),
                        span: k.span(),
                    },
                    v,
                )
            })
            .collect();
        v.sort_by_key(|(k, _)| k.span.start);
        v
    }

    /// Reports every key nobody asked for.
    pub fn finish(self, ctx: &mut Ctx<'_>) {
        if self.any_key {
            return;
        }
        let mut unknown: Vec<_> = self
            .map
            .iter()
            .filter(|(k, _)| !self.known.contains(&k.get_ref().as_ref()))
            .collect();
        unknown.sort_by_key(|(k, _)| k.span().start);
        for (k, _) in unknown {
            let key = k.get_ref().as_ref();
            let hint = match suggest(key, &self.known) {
                Some(s) => format!("did you mean `{s}`?"),
                None => {
                    let mut known = self.known.clone();
                    known.sort_unstable();
                    format!("expected one of {}", quote_list(&known))
                }
            };
            let place = if self.path.is_empty() {
                "at the top level".to_string()
            } else {
                format!("in [{}]", self.path)
            };
            ctx.error(
                &k.span(),
                &self.field(key),
                format!("unknown key `{key}` {place}; {hint}"),
            );
        }
    }
}

/// A value that is a table, as a [`Table`] at `path`.
pub fn child_table<'a, 'i>(path: String, v: &'a Spanned<DeValue<'i>>) -> Option<Table<'a, 'i>> {
    Table::child(path, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walks_and_reports_everything() {
        let src = Source::new("t.toml", "[sled]\nstroke = \"5 kN\"\nstrok = 1\nmass = 3\n");
        let mut ctx = Ctx::new(&src);
        let doc = parse_document(&src, &mut ctx).unwrap();
        let mut root = Table::root(&doc);
        let mut sled = root.table(&mut ctx, "sled").unwrap();
        let len = Expected::dim(sled_units::Dimension::LENGTH);
        assert!(sled.quantity(&mut ctx, "stroke", &len).is_none());
        assert!(
            sled.quantity(
                &mut ctx,
                "max_velocity",
                &Expected::dim(sled_units::Dimension::VELOCITY)
            )
            .is_none()
        );
        assert!(
            sled.quantity(
                &mut ctx,
                "mass",
                &Expected::dim(sled_units::Dimension::MASS)
            )
            .is_none()
        );
        sled.finish(&mut ctx);
        root.finish(&mut ctx);
        let d: Vec<String> = ctx
            .into_diagnostics()
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(
            d,
            vec![
                "t.toml:1:1: sled.max_velocity: missing field `max_velocity` in [sled]: expected a velocity (m/s, ft/s, in/s)",
                "t.toml:2:10: sled.stroke: expected a length (in, mm, m), got a force (`5 kN`)",
                "t.toml:3:1: sled.strok: unknown key `strok` in [sled]; did you mean `stroke`?",
                "t.toml:4:8: sled.mass: expected a mass (kg, lb) written as a string with its unit (e.g. `mass = \"3 kg\"`), got an integer",
            ]
        );
    }
}
