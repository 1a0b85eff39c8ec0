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

use sled_model::table2;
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
}

/// The uncertain inputs of a seat or test, in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UncertaintySpec {
    /// One per input; an input appears once.
    pub inputs: Vec<UncertainInput>,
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
    Some(UncertainInput {
        reading,
        distribution: d,
        reason: reason.unwrap_or_default(),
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
