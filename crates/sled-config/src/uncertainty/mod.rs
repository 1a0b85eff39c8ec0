//! Uncertainty as data: for a Table II code or one of the model's free
//! readings, a distribution (uniform, normal, triangular, or a discrete set
//! of readings) with bounds, in the code's report unit. The prediction
//! corridors of `sled-study` sample these.
//!
//! In a seat preset or a test file, one sub-table per input:
//!
//! ```toml
//! [uncertainty.ELB]
//! distribution = "uniform"      # uniform | normal | triangular | discrete
//! low = "3 in"                  # any unit of the code's dimension
//! high = "8 in"
//! reason = "digits garbled in all three columns"
//!
//! [uncertainty.TH6I]
//! distribution = "normal"       # truncated to [low, high]
//! mean = "0.17453 rad"
//! sd = "2 deg"
//! low = "0.12217 rad"
//! high = "0.2269 rad"
//!
//! [uncertainty.RE]
//! distribution = "discrete"     # equally likely readings
//! values = ["2000 lbf", "7000 lbf"]
//!
//! [uncertainty.friction_slip]   # Eq. 22's velocity: a choice of readings
//! distribution = "discrete"
//! values = ["pelvis-velocity", "contact-point"]
//! ```
//!
//! [`Distribution::check`] is the one rule of what a distribution may be;
//! the file reader calls it (and names file, line, field and problem), and
//! so does anything that builds a distribution in code.

mod dist;
mod shipped;

pub use dist::{normal_cdf, normal_quantile, quantile};
pub use shipped::{apply, default_spec};

use sled_model::{Scenario, SeatParams, table2};
use sled_units::Expected;

use crate::walk::{Ctx, Located, Table, child_table, quote_list, suggest, value_in_unit};

/// A distribution of one input, in the input's unit ([`Reading::unit`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Every value in `[low, high]` equally likely.
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// A normal distribution truncated to `[low, high]`.
    Normal {
        /// Mean (before truncation).
        mean: f64,
        /// Standard deviation (before truncation); 0 is the mean alone.
        sd: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// A triangle from `low` through its peak at `mode` to `high`.
    Triangular {
        /// Lower bound.
        low: f64,
        /// Most likely value.
        mode: f64,
        /// Upper bound.
        high: f64,
    },
    /// A set of equally likely readings. For a choice ([`Reading::choices`])
    /// the values are indices into the choices.
    Discrete {
        /// The readings.
        values: Vec<f64>,
    },
}

impl Distribution {
    /// The distribution for people, its numbers in `unit` (`uniform 3 to 8
    /// in`, `discrete {0.8, 8} in`); no unit for a choice's indices.
    pub fn describe(&self, unit: &str) -> String {
        let u = if unit.is_empty() || unit == "1" {
            String::new()
        } else {
            format!(" {unit}")
        };
        match self {
            Distribution::Uniform { low, high } => format!("uniform {low} to {high}{u}"),
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            } => format!("normal {mean}{u} sd {sd}{u}, within {low} to {high}{u}"),
            Distribution::Triangular { low, mode, high } => {
                format!("triangular {low} to {high}{u}, most likely {mode}{u}")
            }
            Distribution::Discrete { values } => {
                let v: Vec<String> = values.iter().map(|x| x.to_string()).collect();
                format!("one of {{{}}}{u}", v.join(", "))
            }
        }
    }

    /// The distribution's name as files write it.
    pub fn kind(&self) -> &'static str {
        match self {
            Distribution::Uniform { .. } => "uniform",
            Distribution::Normal { .. } => "normal",
            Distribution::Triangular { .. } => "triangular",
            Distribution::Discrete { .. } => "discrete",
        }
    }

    /// The smallest and largest value it can give.
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            Distribution::Uniform { low, high }
            | Distribution::Normal { low, high, .. }
            | Distribution::Triangular { low, high, .. } => (*low, *high),
            Distribution::Discrete { values } => values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                }),
        }
    }

    /// Whether it gives one value only.
    pub fn is_fixed(&self) -> bool {
        match self {
            Distribution::Normal { sd, .. } if *sd == 0.0 => true,
            _ => {
                let (lo, hi) = self.bounds();
                lo == hi
            }
        }
    }

    /// Checks the parameters: finite numbers, `low ≤ high`, the mode or
    /// mean inside the bounds, a standard deviation ≥ 0, at least one
    /// reading. Says what is wrong in words, for the caller to place.
    pub fn check(&self) -> Result<(), String> {
        let finite = |name: &str, x: f64| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(format!("`{name}` must be a finite number, got {x}"))
            }
        };
        let ordered = |low: f64, high: f64| {
            if low <= high {
                Ok(())
            } else {
                Err(format!("`low` ({low}) is above `high` ({high})"))
            }
        };
        match *self {
            Distribution::Uniform { low, high } => {
                finite("low", low)?;
                finite("high", high)?;
                ordered(low, high)
            }
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            } => {
                finite("mean", mean)?;
                finite("sd", sd)?;
                finite("low", low)?;
                finite("high", high)?;
                ordered(low, high)?;
                if sd < 0.0 {
                    return Err(format!("`sd` must not be negative, got {sd}"));
                }
                if !(low <= mean && mean <= high) {
                    return Err(format!(
                        "`mean` ({mean}) must lie within `low` ({low}) and `high` ({high})"
                    ));
                }
                Ok(())
            }
            Distribution::Triangular { low, mode, high } => {
                finite("low", low)?;
                finite("mode", mode)?;
                finite("high", high)?;
                ordered(low, high)?;
                if !(low <= mode && mode <= high) {
                    return Err(format!(
                        "`mode` ({mode}) must lie within `low` ({low}) and `high` ({high})"
                    ));
                }
                Ok(())
            }
            Distribution::Discrete { ref values } => {
                if values.is_empty() {
                    return Err("`values` must list at least one reading".into());
                }
                for v in values {
                    finite("values", *v)?;
                }
                Ok(())
            }
        }
    }
}

/// The velocity of Eq. 22's friction coefficient, as files name it
/// (`sled_model::FrictionSlip` in order).
pub const FRICTION_SLIP_CHOICES: [&str; 2] = ["pelvis-velocity", "contact-point"];
/// The angle of Eq. 21's cushion moment, as files name it
/// (`sled_model::CushionAngle` in order).
pub const CUSHION_ANGLE_CHOICES: [&str; 2] = ["thigh", "thigh-to-pan"];

/// What an uncertain input is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reading {
    /// A Table II code (or one of the free constants kept with them:
    /// XSE, DEE, KBACK, FOOTK, FOOTC), value in its report unit.
    Code(&'static str),
    /// The velocity that sets the seat friction coefficient (Eq. 22).
    FrictionSlip,
    /// The thigh angle of the cushion moment (Eq. 21).
    CushionAngle,
}

impl Reading {
    /// The name files and results use: the code, or `friction_slip`,
    /// `cushion_angle`.
    pub fn name(&self) -> &'static str {
        match self {
            Reading::Code(c) => c,
            Reading::FrictionSlip => "friction_slip",
            Reading::CushionAngle => "cushion_angle",
        }
    }

    /// The unit of its values (`"1"` for a choice: an index).
    pub fn unit(&self) -> &'static str {
        match self {
            Reading::Code(c) => table2::spec(c).map_or("1", |s| s.unit),
            Reading::FrictionSlip | Reading::CushionAngle => "1",
        }
    }

    /// The named readings of a choice, `None` for a code.
    pub fn choices(&self) -> Option<&'static [&'static str]> {
        match self {
            Reading::Code(_) => None,
            Reading::FrictionSlip => Some(&FRICTION_SLIP_CHOICES),
            Reading::CushionAngle => Some(&CUSHION_ANGLE_CHOICES),
        }
    }

    /// The input of a name: a Table II code or a choice.
    pub fn from_name(name: &str) -> Option<Reading> {
        match name {
            "friction_slip" => Some(Reading::FrictionSlip),
            "cushion_angle" => Some(Reading::CushionAngle),
            _ => table2::spec(name).map(|s| Reading::Code(s.code)),
        }
    }

    /// Checks a distribution for this input: [`Distribution::check`], and
    /// for a choice a discrete set of valid indices.
    pub fn check(&self, d: &Distribution) -> Result<(), String> {
        d.check()?;
        if let Some(choices) = self.choices() {
            let Distribution::Discrete { values } = d else {
                return Err(format!(
                    "`{}` is a choice of readings: its distribution must be `discrete`, with values from {}",
                    self.name(),
                    quote_list(choices)
                ));
            };
            for v in values {
                if !(v.fract() == 0.0 && *v >= 0.0 && (*v as usize) < choices.len()) {
                    return Err(format!(
                        "`{}`: reading {v} is not one of {}",
                        self.name(),
                        quote_list(choices)
                    ));
                }
            }
        }
        Ok(())
    }
}

/// One uncertain input: what, how it is distributed, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertainInput {
    /// The code or choice.
    pub reading: Reading,
    /// Its distribution, in [`Reading::unit`].
    pub distribution: Distribution,
    /// Why this distribution (where the value comes from, what is damaged).
    pub reason: String,
    /// Where a file wrote it (`None`: shipped or built in code), so a
    /// problem found only once the seat and the test meet ([`resolve`])
    /// still names file, line and field.
    pub written: Option<Written>,
}

impl UncertainInput {
    /// The distribution for people, in the input's unit; a choice's
    /// readings by name (`one of {pelvis-velocity, contact-point}`).
    pub fn describe(&self) -> String {
        match (&self.distribution, self.reading.choices()) {
            (Distribution::Discrete { values }, Some(choices)) => {
                let names: Vec<&str> = values
                    .iter()
                    .map(|v| choices.get(*v as usize).copied().unwrap_or("?"))
                    .collect();
                format!("one of {{{}}}", names.join(", "))
            }
            (d, _) => d.describe(self.reading.unit()),
        }
    }
}

/// Where a file wrote an uncertain input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// The file as the user named it.
    pub file: String,
    /// 1-based line of its table.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

/// The uncertain inputs of a seat or test, in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UncertaintySpec {
    /// One per input; an input appears once.
    pub inputs: Vec<UncertainInput>,
}

impl UncertaintySpec {
    /// The input of `reading`, if this spec varies it.
    pub fn input(&self, reading: Reading) -> Option<&UncertainInput> {
        self.inputs.iter().find(|i| i.reading == reading)
    }

    /// This spec with `over`'s inputs in place of the same readings (where
    /// they were) and `over`'s other inputs after: the more specific file
    /// wins, input by input.
    pub fn overlay(&self, over: &UncertaintySpec) -> UncertaintySpec {
        let mut inputs: Vec<UncertainInput> = self
            .inputs
            .iter()
            .map(|i| over.input(i.reading).unwrap_or(i).clone())
            .collect();
        inputs.extend(
            over.inputs
                .iter()
                .filter(|o| self.input(o.reading).is_none())
                .cloned(),
        );
        UncertaintySpec { inputs }
    }
}

/// The value the nominal run (the prediction) gives `reading`: the seat's
/// code value, or the model's default reading of a choice as its index.
pub fn nominal(reading: Reading, params: &SeatParams) -> Option<f64> {
    let defaults = sled_model::Readings::default();
    match reading {
        Reading::Code(c) => params.code(c),
        Reading::FrictionSlip => Some(match defaults.friction_slip {
            sled_model::FrictionSlip::PelvisVelocity => 0.0,
            sled_model::FrictionSlip::ContactPoint => 1.0,
        }),
        Reading::CushionAngle => Some(match defaults.cushion_angle {
            sled_model::CushionAngle::Thigh => 0.0,
            sled_model::CushionAngle::ThighToPan => 1.0,
        }),
    }
}

/// The inputs a corridor samples for a test on a seat: the shipped
/// distributions that apply ([`default_spec`]), then the seat preset's
/// `[uncertainty]`, then the test's, each replacing the one before input by
/// input (`layers` in that order). A written distribution must reach the
/// value the prediction uses ([`nominal`]): one that cannot is refused,
/// naming its file, line and field, since the prediction would then lie
/// outside its own band. (Pinning an input is a one-value `discrete`.)
pub fn resolve(
    params: &SeatParams,
    scenario: &Scenario,
    layers: &[Option<&UncertaintySpec>],
) -> Result<UncertaintySpec, crate::ConfigError> {
    let mut spec = default_spec(params, scenario);
    for layer in layers.iter().flatten() {
        spec = spec.overlay(layer);
    }
    let mut diags = Vec::new();
    for i in &spec.inputs {
        let (Some(w), Some(x)) = (&i.written, nominal(i.reading, params)) else {
            continue;
        };
        let (lo, hi) = i.distribution.bounds();
        let tol = 1e-9 * x.abs().max(1.0);
        if x < lo - tol || x > hi + tol {
            let unit = i.reading.unit();
            let value = match i.reading.choices() {
                Some(c) => format!("`{}`", c.get(x as usize).copied().unwrap_or("?")),
                None if unit == "1" => format!("{x}"),
                None => format!("{x} {unit}"),
            };
            diags.push(crate::Diagnostic {
                file: w.file.clone(),
                line: w.line,
                column: w.column,
                field: format!("uncertainty.{}", i.reading.name()),
                message: format!(
                    "the prediction uses {} = {value}, outside this distribution ({}); widen it to include {value}, or pin the input with a one-value `discrete`",
                    i.reading.name(),
                    i.describe()
                ),
            });
        }
    }
    if diags.is_empty() {
        Ok(spec)
    } else {
        Err(crate::ConfigError::Invalid(diags))
    }
}

const KINDS: [&str; 4] = ["uniform", "normal", "triangular", "discrete"];

/// Reads the `[uncertainty]` table of a seat preset or test file, if any,
/// reporting every problem in `ctx`. `None` on any problem.
pub(crate) fn parse_section(
    root: &mut Table<'_, '_>,
    ctx: &mut Ctx<'_>,
) -> Option<Option<UncertaintySpec>> {
    let Some(mut t) = root.opt_table(ctx, "uncertainty") else {
        // Absent, or not a table (already reported).
        return if root.peek("uncertainty").is_some() {
            None
        } else {
            Some(None)
        };
    };
    let mut inputs = Vec::new();
    let mut ok = true;
    for (key, v) in t.entries() {
        let field = format!("uncertainty.{}", key.value);
        let Some(reading) = Reading::from_name(&key.value) else {
            let mut names: Vec<&str> = table2::CODES.iter().map(|s| s.code).collect();
            names.extend(["friction_slip", "cushion_angle"]);
            let hint = match suggest(&key.value, &names) {
                Some(s) => format!("did you mean `{s}`?"),
                None => {
                    "expected a Table II code (ELB, XSE, …), `friction_slip` or `cushion_angle`"
                        .into()
                }
            };
            ctx.error(
                &key.span,
                &field,
                format!("unknown input `{}`; {hint}", key.value),
            );
            ok = false;
            continue;
        };
        let Some(mut sub) = child_table(field.clone(), v) else {
            ctx.error(
                &v.span(),
                &field,
                format!("expected a table (`[{field}]`) with `distribution` and its parameters"),
            );
            ok = false;
            continue;
        };
        match parse_input(&mut sub, ctx, reading) {
            Some(i) => inputs.push(i),
            None => ok = false,
        }
        sub.finish(ctx);
    }
    t.finish(ctx);
    ok.then_some(Some(UncertaintySpec { inputs }))
}

fn parse_input(
    t: &mut Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    reading: Reading,
) -> Option<UncertainInput> {
    let kind = t.choice(ctx, "distribution", &KINDS)?;
    let reason = t.opt_string(ctx, "reason").map(|r| r.value);
    let unit = reading.unit();
    let exp = match Expected::unit_like(unit) {
        Ok(e) => e,
        Err(e) => {
            ctx.error(&t.span(), t.path(), format!("internal: unit `{unit}`: {e}"));
            return None;
        }
    };
    let value = |t: &mut Table<'_, '_>, ctx: &mut Ctx<'_>, key: &'static str| {
        let field = t.field(key);
        match t.lookup(key) {
            Some(v) => value_in_unit(ctx, &field, v, unit, &exp).map(|l| l.value),
            None => {
                ctx.error(
                    &t.span(),
                    &field,
                    format!(
                        "missing field `{key}` in [{}]: a {} distribution needs it ({})",
                        t.path(),
                        kind.value,
                        exp.describe()
                    ),
                );
                None
            }
        }
    };
    let d = match kind.value.as_str() {
        "uniform" => {
            let low = value(t, ctx, "low");
            let high = value(t, ctx, "high");
            Distribution::Uniform {
                low: low?,
                high: high?,
            }
        }
        "normal" => {
            let mean = value(t, ctx, "mean");
            let sd = value(t, ctx, "sd");
            let low = value(t, ctx, "low");
            let high = value(t, ctx, "high");
            Distribution::Normal {
                mean: mean?,
                sd: sd?,
                low: low?,
                high: high?,
            }
        }
        "triangular" => {
            let low = value(t, ctx, "low");
            let mode = value(t, ctx, "mode");
            let high = value(t, ctx, "high");
            Distribution::Triangular {
                low: low?,
                mode: mode?,
                high: high?,
            }
        }
        _ => Distribution::Discrete {
            values: discrete_values(t, ctx, reading, unit, &exp)?,
        },
    };
    if let Err(why) = reading.check(&d) {
        ctx.error(&t.span(), t.path(), why);
        return None;
    }
    let src = ctx.source();
    let (line, column) = src.line_col(t.span().start);
    let file = src.name().to_string();
    Some(UncertainInput {
        reading,
        distribution: d,
        // An input without a reason says where it was set, so a record's
        // corridor always tells where each distribution comes from.
        reason: reason.unwrap_or_else(|| format!("set in {file}")),
        written: Some(Written { file, line, column }),
    })
}

fn discrete_values(
    t: &mut Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    reading: Reading,
    unit: &str,
    exp: &Expected,
) -> Option<Vec<f64>> {
    let field = t.field("values");
    let Some(items) = t.opt_array(ctx, "values") else {
        if t.peek("values").is_none() {
            ctx.error(
                &t.span(),
                &field,
                format!(
                    "missing field `values` in [{}]: a discrete distribution lists its readings",
                    t.path()
                ),
            );
        }
        return None;
    };
    let mut out = Vec::with_capacity(items.len());
    let mut ok = true;
    for (i, v) in items.iter().enumerate() {
        let f = format!("{field}[{i}]");
        let x = match reading.choices() {
            Some(choices) => choice_index(ctx, &f, v, choices),
            None => value_in_unit(ctx, &f, v, unit, exp),
        };
        match x {
            Some(x) => out.push(x.value),
            None => ok = false,
        }
    }
    ok.then_some(out)
}

fn choice_index(
    ctx: &mut Ctx<'_>,
    field: &str,
    v: &toml::Spanned<toml::de::DeValue<'_>>,
    choices: &[&str],
) -> Option<Located<f64>> {
    let s = crate::walk::value_string(ctx, field, v)?;
    match choices.iter().position(|c| *c == s.value) {
        Some(i) => Some(Located {
            value: i as f64,
            span: s.span,
        }),
        None => {
            let hint = suggest(&s.value, choices)
                .map(|x| format!(" (did you mean `{x}`?)"))
                .unwrap_or_default();
            ctx.error(
                &s.span,
                field,
                format!(
                    "expected one of {}, got `{}`{hint}",
                    quote_list(choices),
                    s.value
                ),
            );
            None
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn parse(text: &str) -> Result<Option<UncertaintySpec>, Vec<String>> {
        crate::parse_uncertainty("u.toml", text)
            .map_err(|e| e.diagnostics().iter().map(ToString::to_string).collect())
    }

    #[test]
    fn every_kind_reads_in_the_codes_unit() {
        let spec = parse(
            "[uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"76.2 mm\"\nhigh = \"8 in\"\nreason = \"garbled\"\n\
             [uncertainty.TH6I]\ndistribution = \"normal\"\nmean = \"0.17453 rad\"\nsd = \"0.02 rad\"\nlow = \"0.1 rad\"\nhigh = \"0.25 rad\"\n\
             [uncertainty.EL6]\ndistribution = \"triangular\"\nlow = \"7 in\"\nmode = \"8 in\"\nhigh = \"9 in\"\n\
             [uncertainty.RE]\ndistribution = \"discrete\"\nvalues = [\"2000 lbf\", \"7000 lbf\"]\n\
             [uncertainty.friction_slip]\ndistribution = \"discrete\"\nvalues = [\"pelvis-velocity\", \"contact-point\"]\n",
        )
        .unwrap()
        .unwrap();
        let i = &spec.inputs;
        assert_eq!(i.len(), 5);
        assert_eq!(i[0].reading, Reading::Code("ELB"));
        match i[0].distribution {
            Distribution::Uniform { low, high } => {
                assert!((low - 3.0).abs() < 1e-12, "{low}");
                assert_eq!(high, 8.0);
            }
            ref d => panic!("{d:?}"),
        }
        assert_eq!(i[0].reason, "garbled");
        assert_eq!(i[2].distribution.kind(), "triangular");
        assert_eq!(
            i[3].distribution,
            Distribution::Discrete {
                values: vec![2000.0, 7000.0]
            }
        );
        assert_eq!(i[4].reading, Reading::FrictionSlip);
        assert_eq!(
            i[4].distribution,
            Distribution::Discrete {
                values: vec![0.0, 1.0]
            }
        );
        assert_eq!(parse("[other]\n").unwrap(), None);
    }

    #[test]
    fn bad_specs_are_refused_with_file_line_field_and_problem() {
        let e = parse(
            "[uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"8 in\"\nhigh = \"3 in\"\n\
             [uncertainty.XSE]\ndistribution = \"uniform\"\nlow = \"3 lbf\"\nhigh = \"3 in\"\n\
             [uncertainty.ELBB]\ndistribution = \"uniform\"\n\
             [uncertainty.TH6I]\ndistribution = \"normal\"\nmean = \"1 rad\"\nsd = \"-1 rad\"\nlow = \"0 rad\"\nhigh = \"2 rad\"\n\
             [uncertainty.EL6]\ndistribution = \"gaussian\"\n\
             [uncertainty.EL7]\ndistribution = \"triangular\"\nlow = \"9 in\"\nhigh = \"11 in\"\n\
             [uncertainty.cushion_angle]\ndistribution = \"uniform\"\nlow = 0\nhigh = 1\n\
             [uncertainty.friction_slip]\ndistribution = \"discrete\"\nvalues = [\"pelvis\"]\n\
             [uncertainty.RE]\ndistribution = \"discrete\"\nvalues = []\nsd = \"1 lbf\"\n",
        )
        .unwrap_err();
        let want = [
            "u.toml:1:1: uncertainty.ELB: `low` (8) is above `high` (3)",
            "u.toml:7:7: uncertainty.XSE.low: expected a length in in or an equivalent unit, got a force (`3 lbf`)",
            "u.toml:9:14: uncertainty.ELBB: unknown input `ELBB`; did you mean `ELB`?",
            "uncertainty.TH6I: `sd` must not be negative, got -1",
            "uncertainty.EL6.distribution: expected one of `uniform`, `normal`, `triangular` or `discrete`, got `gaussian`",
            "uncertainty.EL7.mode: missing field `mode` in [uncertainty.EL7]",
            "uncertainty.cushion_angle: `cushion_angle` is a choice of readings: its distribution must be `discrete`",
            "uncertainty.friction_slip.values[0]: expected one of `pelvis-velocity` or `contact-point`, got `pelvis`",
            "uncertainty.RE: `values` must list at least one reading",
            "uncertainty.RE.sd: unknown key `sd` in [uncertainty.RE]",
        ];
        for w in want {
            assert!(e.iter().any(|d| d.contains(w)), "missing {w:?} in {e:#?}");
        }
    }

    #[test]
    fn seat_presets_and_tests_carry_the_section_and_check_it() {
        let seat = "[seat]\nname = \"lab\"\nbase = \"B\"\n[codes]\nU = 0.7\n\
                    [uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"3 in\"\nhigh = \"8 in\"\n";
        assert!(crate::parse_seat("s.toml", seat).is_ok());
        assert_eq!(parse(seat).unwrap().unwrap().inputs.len(), 1);
        let bad = seat.replace("\"3 in\"", "\"9 in\"");
        let e = crate::parse_seat("s.toml", &bad).unwrap_err().to_string();
        assert_eq!(
            e,
            "s.toml:6:1: uncertainty.ELB: `low` (9) is above `high` (8)"
        );
        let catalog = crate::builtin::catalog().unwrap();
        let test = "[test]\nid = \"t\"\npulse = \"fig17:3\"\nseat = \"B\"\nload_limiter = \"5660 lbf\"\nquo = 0.2\n\
                    [uncertainty.friction_slip]\ndistribution = \"discrete\"\nvalues = [\"contact\"]\n";
        let e = crate::parse_test("t.toml", test, &catalog)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("t.toml:9:11: uncertainty.friction_slip.values[0]: expected one of"),
            "{e}"
        );
    }

    #[test]
    fn the_test_wins_over_the_seat_which_wins_over_the_shipped_input_by_input() {
        let seat = crate::parse_seat(
            "seats/lab.toml",
            "[seat]\nname = \"lab\"\nbase = \"B\"\n[codes]\nU = 0.7\n\
             [uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"4 in\"\nhigh = \"6 in\"\n\
             [uncertainty.XSE]\ndistribution = \"uniform\"\nlow = \"0.2 in\"\nhigh = \"0.3 in\"\nreason = \"measured on our seat\"\n",
        )
        .unwrap();
        let catalog = crate::builtin::catalog().unwrap();
        let test = crate::parse_test(
            "tests/t.toml",
            "[test]\nid = \"t\"\npulse = \"fig17:3\"\nseat = \"B\"\nload_limiter = \"5660 lbf\"\nquo = 0.2\n\
             [uncertainty.ELB]\ndistribution = \"discrete\"\nvalues = [\"5 in\"]\n\
             [uncertainty.FOOTC]\ndistribution = \"uniform\"\nlow = \"500 lb*s/in\"\nhigh = \"2000 lb*s/in\"\n",
            &catalog,
        )
        .unwrap();
        let (params, scenario) = test.model_inputs(&seat).unwrap();
        let shipped = default_spec(&params, &scenario);
        let spec = resolve(&params, &scenario, &test.uncertainty_layers(&seat)).unwrap();
        // The shipped inputs keep their places; replaced ones take the file's
        // distribution and say where it was set; new ones come last.
        let names = |s: &UncertaintySpec| {
            s.inputs
                .iter()
                .map(|i| i.reading.name())
                .collect::<Vec<_>>()
        };
        let mut want = names(&shipped);
        if !want.contains(&"FOOTC") {
            want.push("FOOTC");
        }
        assert_eq!(names(&spec), want);
        let elb = spec.input(Reading::Code("ELB")).unwrap();
        assert_eq!(
            elb.distribution,
            Distribution::Discrete { values: vec![5.0] }
        );
        assert_eq!(elb.reason, "set in tests/t.toml");
        assert_eq!(elb.written.as_ref().unwrap().file, "tests/t.toml");
        let xse = spec.input(Reading::Code("XSE")).unwrap();
        assert_eq!(xse.reason, "measured on our seat");
        assert!(
            matches!(xse.distribution, Distribution::Uniform { low, .. } if (low - 0.2).abs() < 1e-12)
        );
        // Without the test's section the seat's ELB stands.
        let seat_only = resolve(&params, &scenario, &[seat.uncertainty.as_ref(), None]).unwrap();
        assert_eq!(
            seat_only.input(Reading::Code("ELB")).unwrap().distribution,
            Distribution::Uniform {
                low: 4.0,
                high: 6.0
            }
        );
        // No sections: the shipped distributions exactly.
        assert_eq!(resolve(&params, &scenario, &[None, None]).unwrap(), shipped);
    }

    #[test]
    fn a_written_distribution_that_cannot_reach_the_prediction_is_refused_where_it_was_written() {
        let catalog = crate::builtin::catalog().unwrap();
        let test = crate::parse_test(
            "tests/t.toml",
            "[test]\nid = \"t\"\npulse = \"fig17:3\"\nseat = \"B\"\nload_limiter = \"5660 lbf\"\nquo = 0.2\n\
             [uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"6 in\"\nhigh = \"8 in\"\n\
             [uncertainty.friction_slip]\ndistribution = \"discrete\"\nvalues = [\"contact-point\"]\n",
            &catalog,
        )
        .unwrap();
        let seat = crate::SeatPreset::from_column(sled_model::table2::Column::B);
        let (params, scenario) = test.model_inputs(&seat).unwrap();
        let e = resolve(&params, &scenario, &test.uncertainty_layers(&seat))
            .unwrap_err()
            .to_string();
        let lines: Vec<&str> = e.lines().collect();
        assert_eq!(lines.len(), 2, "{e}");
        assert_eq!(
            lines[0],
            "tests/t.toml:7:1: uncertainty.ELB: the prediction uses ELB = 5 in, outside this distribution (uniform 6 to 8 in); widen it to include 5 in, or pin the input with a one-value `discrete`"
        );
        assert!(
            lines[1].starts_with("tests/t.toml:11:1: uncertainty.friction_slip: the prediction uses friction_slip = `pelvis-velocity`"),
            "{e}"
        );
    }

    #[test]
    fn a_choice_takes_valid_indices_only() {
        let r = Reading::FrictionSlip;
        assert!(
            r.check(&Distribution::Discrete {
                values: vec![0.0, 1.0]
            })
            .is_ok()
        );
        assert!(
            r.check(&Distribution::Discrete { values: vec![2.0] })
                .is_err()
        );
        assert!(
            r.check(&Distribution::Discrete { values: vec![0.5] })
                .is_err()
        );
        assert!(
            Reading::Code("ELB")
                .check(&Distribution::Uniform {
                    low: 5.0,
                    high: 5.0
                })
                .is_ok()
        );
        assert!(
            Distribution::Normal {
                mean: 0.0,
                sd: 0.0,
                low: -1.0,
                high: 1.0
            }
            .is_fixed()
        );
    }
}
