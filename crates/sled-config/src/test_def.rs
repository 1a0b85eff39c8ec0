//! Test definitions: which pulse, which seat (with overrides by Table II
//! code), the load-limiter setting, QUO, belt slack, shoulder harness, the
//! acceptance rule and optional load limits.
//!
//! ```toml
//! [test]
//! id = "standard"
//! pulse = "fig17:3"          # a catalog id, or a path to a .csv/.toml pulse
//! seat = "B"                 # A, B, C, or a path to a seat preset file
//! load_limiter = "5660 lbf"  # a force, or G's of passenger-plus-seat weight ("25 g")
//! quo = 0.2                  # Eq. 17: a_y = -QUO * a_x
//! belt_slack = "0 in"
//! harness = false
//! # harness_slack = "0 in"   # only with harness = true
//! # acceptance = "far25.562:test2"   # default: the pulse's own rule, if any
//!
//! [seat_overrides]           # Table II codes, with units
//! CAY2F = "0 lb*s/in"
//!
//! [limits]                   # optional injury-style checks on simulator outputs
//! belt_load = "6000 lbf"
//! ```

use std::collections::BTreeMap;

use sled_model::table2::Column;
use sled_pulse::Catalog;
use sled_units::{Dimension, Expected, constants::POUND_FORCE_N};

use crate::channel::SimOutput;
use crate::seat::{SeatPreset, parse_code};
use crate::walk::{Ctx, Table, check_range, quote_list, value_quantity};

/// A load-limiter setting as written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoadLimiter {
    /// A force, N.
    Force {
        /// Newtons.
        newtons: f64,
    },
    /// G's of passenger-plus-seat weight (Table I: RAG).
    Gs(f64),
}

impl LoadLimiter {
    /// The setting in lbf for a seat preset (G's × (W1 + … + W8 + WS)).
    pub fn force_lbf(&self, preset: &SeatPreset) -> f64 {
        match self {
            LoadLimiter::Force { newtons } => newtons / POUND_FORCE_N,
            LoadLimiter::Gs(n) => n * preset.occupied_weight_lb(),
        }
    }

    /// The setting in N for a seat preset.
    pub fn force_n(&self, preset: &SeatPreset) -> f64 {
        self.force_lbf(preset) * POUND_FORCE_N
    }

    /// A setting from a quantity: a force, or an acceleration read as G's
    /// of passenger-plus-seat weight (`25 g`). The one reading of a typed
    /// load-limiter setting, for test files and the command line alike.
    pub fn from_quantity(q: &sled_units::Quantity) -> LoadLimiter {
        if q.dimension() == Dimension::FORCE {
            LoadLimiter::Force {
                newtons: q.value_si(),
            }
        } else {
            LoadLimiter::Gs(q.value_si() / sled_units::constants::STANDARD_GRAVITY_MPS2)
        }
    }

    /// The setting in the simulator's terms (lbf, or G's as written). The
    /// one conversion: the host's scenario, the mock rig and `sledctl sim`
    /// all call it.
    pub fn model(&self) -> sled_model::LoadLimiter {
        match *self {
            LoadLimiter::Force { newtons } => sled_model::LoadLimiter::Lbf(newtons / POUND_FORCE_N),
            LoadLimiter::Gs(g) => sled_model::LoadLimiter::G(g),
        }
    }
}

/// Which seat preset a test uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SeatRef {
    /// A Table II column shipped with sledctl.
    Builtin(Column),
    /// A preset file, relative to the test file.
    File(String),
}

/// Which pulse a test uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PulseRef {
    /// A catalog id (`fig17:3`, `fig3:LL1(...)`, `far25.562:test2`).
    Catalog(String),
    /// A pulse file (.csv or .toml), relative to the test file.
    File(String),
}

impl PulseRef {
    /// Classifies a pulse reference as written: paths contain `/` or end in
    /// `.csv` / `.toml`.
    pub fn from_text(s: &str) -> PulseRef {
        let t = s.trim();
        if t.contains('/') || t.contains('\\') || t.ends_with(".csv") || t.ends_with(".toml") {
            PulseRef::File(t.to_string())
        } else {
            PulseRef::Catalog(t.to_string())
        }
    }

    /// The reference as written.
    pub fn as_str(&self) -> &str {
        match self {
            PulseRef::Catalog(s) | PulseRef::File(s) => s,
        }
    }
}

/// A test definition.
#[derive(Debug, Clone, PartialEq)]
pub struct TestConfig {
    /// Id (names the record, `logs/<id>.mcap`).
    pub id: String,
    /// What it is.
    pub description: String,
    /// The pulse.
    pub pulse: PulseRef,
    /// The seat preset.
    pub seat: SeatRef,
    /// Codes replaced in the preset, in report units.
    pub seat_overrides: BTreeMap<&'static str, f64>,
    /// Load-limiter setting.
    pub load_limiter: LoadLimiter,
    /// Ratio of vertical to horizontal acceleration (Eq. 17).
    pub quo: f64,
    /// Initial seat-belt slack, m.
    pub belt_slack_m: f64,
    /// Shoulder harness worn.
    pub harness: bool,
    /// Initial harness slack, m.
    pub harness_slack_m: f64,
    /// Acceptance rule id (a catalog pulse with a rule).
    pub acceptance: Option<String>,
    /// Optional limits on simulator outputs, SI.
    pub limits: BTreeMap<SimOutput, f64>,
    /// The test's `[uncertainty]`: distributions that replace or extend the
    /// shipped ones and the seat preset's (`crate::uncertainty::resolve`).
    pub uncertainty: Option<crate::UncertaintySpec>,
}

impl TestConfig {
    /// Belt slack in inches (the simulator's unit, Table I: SB).
    pub fn belt_slack_in(&self) -> f64 {
        self.belt_slack_m / sled_units::constants::INCH_M
    }

    /// Harness slack in inches (Table I: SH).
    pub fn harness_slack_in(&self) -> f64 {
        self.harness_slack_m / sled_units::constants::INCH_M
    }

    /// The `[uncertainty]` sections that apply to this test on `preset`,
    /// least specific first: what `crate::uncertainty::resolve` lays over
    /// the shipped distributions.
    pub fn uncertainty_layers<'a>(
        &'a self,
        preset: &'a SeatPreset,
    ) -> [Option<&'a crate::UncertaintySpec>; 2] {
        [preset.uncertainty.as_ref(), self.uncertainty.as_ref()]
    }

    /// The preset with this test's overrides applied.
    pub fn seat_with_overrides(&self, base: &SeatPreset) -> SeatPreset {
        base.with_overrides(&self.seat_overrides)
    }

    /// The simulator's inputs for this test on `preset` (the preset
    /// *before* the test's overrides; they are applied here). The one
    /// place a test definition (SI, Table II codes) meets the model (the
    /// report's units, lb and in): the host's plan and record, the mock
    /// rig's seat and a replay of a record without set-up metadata call it.
    pub fn model_inputs(
        &self,
        preset: &SeatPreset,
    ) -> Result<(sled_model::SeatParams, sled_model::Scenario), sled_model::ModelError> {
        let seat = self.seat_with_overrides(preset);
        let params = sled_model::SeatParams::from_codes(seat.values.iter().map(|(k, v)| (*k, *v)))?;
        Ok((params, self.scenario()))
    }

    /// The simulator's scenario for this test: load limiter, belt and
    /// harness slack in inches, QUO; the report's seat routine.
    pub fn scenario(&self) -> sled_model::Scenario {
        sled_model::Scenario {
            load_limiter: self.load_limiter.model(),
            belt_slack_in: self.belt_slack_in(),
            harness: self.harness.then(|| sled_model::Harness {
                slack_in: self.harness_slack_in(),
            }),
            quo: self.quo,
            ..sled_model::Scenario::default()
        }
    }
}

/// Reads a test from its root table; pulse and acceptance ids are checked
/// against `catalog`.
pub(crate) fn parse(
    mut root: Table<'_, '_>,
    ctx: &mut Ctx<'_>,
    catalog: &Catalog,
) -> Option<TestConfig> {
    let mut t = root.table(ctx, "test")?;
    let id = t.string(ctx, "id");
    let description = t.opt_string(ctx, "description");
    let pulse = t.string(ctx, "pulse");
    let seat = t.string(ctx, "seat");
    let ll = t.quantity_one_of(
        ctx,
        "load_limiter",
        &[
            Expected::dim(Dimension::FORCE),
            Expected::described(
                Dimension::ACCELERATION,
                "G's of passenger-plus-seat weight (e.g. `25 g`)",
                "g",
            ),
        ],
    );
    let quo = t.number(ctx, "quo");
    let len = Expected::dim(Dimension::LENGTH);
    let belt_slack = t.quantity_or(ctx, "belt_slack", &len, 0.0);
    let harness = t.opt_bool(ctx, "harness");
    let harness_slack = t.opt_quantity(ctx, "harness_slack", &len);
    let acceptance = t.opt_string(ctx, "acceptance");

    if let Some(i) = &id
        && (i.value.is_empty()
            || !i
                .value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c)))
    {
        ctx.error(
            &i.span,
            &t.field("id"),
            format!(
                "`{}` cannot name a record file: use letters, digits, `_`, `-` and `.`",
                i.value
            ),
        );
    }

    let pulse_ref = pulse.as_ref().map(|p| PulseRef::from_text(&p.value));
    let mut pulse_rule = None;
    if let (Some(PulseRef::Catalog(pid)), Some(p)) = (&pulse_ref, &pulse) {
        match catalog.resolve(pid) {
            Ok(found) => pulse_rule = found.acceptance.map(|r| r.id),
            Err(e) => ctx.error(&p.span, &t.field("pulse"), e.to_string()),
        }
    }
    let seat_ref = seat.as_ref().map(|s| match Column::from_letter(&s.value) {
        Some(c) if s.value.trim().len() == 1 => SeatRef::Builtin(c),
        _ => SeatRef::File(s.value.clone()),
    });

    let load_limiter = ll.as_ref().map(|q| LoadLimiter::from_quantity(&q.value));
    match (&load_limiter, &ll) {
        (Some(LoadLimiter::Force { .. }), Some(q)) => {
            let v = crate::walk::Located {
                value: q.value.value_si(),
                span: q.span.clone(),
            };
            check_range(ctx, &t.field("load_limiter"), &v, 1.0, 200e3, "lbf", "");
        }
        (Some(LoadLimiter::Gs(_)), Some(q)) => {
            let v = crate::walk::Located {
                value: q.value.value_si(),
                span: q.span.clone(),
            };
            check_range(
                ctx,
                &t.field("load_limiter"),
                &v,
                0.1 * sled_units::STANDARD_GRAVITY_MPS2,
                100.0 * sled_units::STANDARD_GRAVITY_MPS2,
                "g",
                "",
            );
        }
        _ => {}
    }
    if let Some(q) = &quo {
        check_range(
            ctx,
            &t.field("quo"),
            q,
            0.0,
            2.0,
            "",
            "QUO is tan of the impact angle to the floor; the report uses 0, 0.2 and 0.4",
        );
    }
    if let Some(b) = &belt_slack {
        check_range(ctx, &t.field("belt_slack"), b, 0.0, 0.3048, "in", "");
    }
    let harness_on = harness.as_ref().is_some_and(|h| h.value);
    if let Some(hs) = &harness_slack {
        if harness_on {
            check_range(ctx, &t.field("harness_slack"), hs, 0.0, 0.3048, "in", "");
        } else {
            ctx.error(&hs.span, &t.field("harness_slack"), "contradicts harness = false: slack is only meaningful with a shoulder harness (set harness = true or remove harness_slack)");
        }
    }
    let acceptance_id = match &acceptance {
        Some(a) => match catalog.resolve(&a.value) {
            Ok(p) if p.acceptance.is_some() => Some(a.value.clone()),
            Ok(_) => {
                let with_rules: Vec<&str> = catalog
                    .pulses()
                    .iter()
                    .filter(|p| p.acceptance.is_some())
                    .map(|p| p.id.as_str())
                    .collect();
                ctx.error(
                    &a.span,
                    &t.field("acceptance"),
                    format!(
                        "`{}` has no acceptance rule: expected one of {}",
                        a.value,
                        quote_list(&with_rules)
                    ),
                );
                None
            }
            Err(e) => {
                ctx.error(&a.span, &t.field("acceptance"), e.to_string());
                None
            }
        },
        None => pulse_rule,
    };
    t.finish(ctx);

    let mut overrides = BTreeMap::new();
    let mut overrides_ok = true;
    if let Some(mut o) = root.opt_table(ctx, "seat_overrides") {
        for (key, v) in o.entries() {
            match parse_code(ctx, "seat_overrides", &key, v) {
                Some((spec, value)) => {
                    overrides.insert(spec.code, value);
                }
                None => overrides_ok = false,
            }
        }
        o.finish(ctx);
    }

    let mut limits = BTreeMap::new();
    let mut limits_ok = true;
    if let Some(mut l) = root.opt_table(ctx, "limits") {
        for (key, v) in l.entries() {
            let field = format!("limits.{}", key.value);
            let Some(out) = SimOutput::from_name(&key.value) else {
                let names = SimOutput::names();
                let hint = match crate::walk::suggest(&key.value, &names) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("expected one of {}", quote_list(&names)),
                };
                ctx.error(
                    &key.span,
                    &field,
                    format!("unknown simulator output `{}`; {hint}", key.value),
                );
                limits_ok = false;
                continue;
            };
            match value_quantity(ctx, &field, v, &Expected::dim(out.dimension())) {
                Some(q) if q.value > 0.0 => {
                    limits.insert(out, q.value);
                }
                Some(q) => {
                    ctx.error(&q.span, &field, "a limit must be > 0");
                    limits_ok = false;
                }
                None => limits_ok = false,
            }
        }
        l.finish(ctx);
    }
    let uncertainty = crate::uncertainty::parse_section(&mut root, ctx);
    root.finish(ctx);
    if !overrides_ok || !limits_ok {
        return None;
    }
    let uncertainty = uncertainty?;
    Some(TestConfig {
        id: id?.value,
        description: description.map(|d| d.value).unwrap_or_default(),
        pulse: pulse_ref?,
        seat: seat_ref?,
        seat_overrides: overrides,
        load_limiter: load_limiter?,
        quo: quo?.value,
        belt_slack_m: belt_slack?.value,
        harness: harness_on,
        harness_slack_m: harness_slack.map_or(0.0, |h| h.value),
        acceptance: acceptance_id,
        limits,
        uncertainty,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_standard_test_is_the_reports_standard_case() {
        use sled_model::{LoadLimiter, SeatParams};
        let test = crate::builtin::standard_test().unwrap();
        let preset = crate::builtin::seat_preset("B").unwrap();
        let (params, scenario) = test.model_inputs(&preset).unwrap();
        assert_eq!(params, SeatParams::report_column(Column::B));
        match scenario.load_limiter {
            LoadLimiter::Lbf(f) => assert!((f - 5660.0).abs() < 1e-6, "{f}"),
            other => panic!("{other:?}"),
        }
        // 5660 lbf is 25 G of column B's occupied weight (226.4 lb).
        assert!((LoadLimiter::G(25.0).lbf(&params) - 5660.0).abs() < 0.5);
        assert_eq!(scenario.quo, 0.2);
        assert_eq!(scenario.belt_slack_in, 0.0);
        assert!(scenario.harness.is_none());
    }

    #[test]
    fn overrides_and_g_limiters_reach_the_model() {
        let mut test = crate::builtin::far25_test2().unwrap();
        test.seat_overrides.insert("CAY2F", 1.5);
        test.harness = true;
        test.harness_slack_m = 0.0254;
        let preset = crate::builtin::seat_preset("B").unwrap();
        let (params, scenario) = test.model_inputs(&preset).unwrap();
        assert_eq!(params.cay2f, 1.5);
        assert_eq!(scenario.load_limiter, sled_model::LoadLimiter::G(25.0));
        assert_eq!(scenario.quo, 0.0);
        assert!((scenario.harness.unwrap().slack_in - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_setting_reads_and_converts_one_way() {
        let q = |t: &str| {
            sled_units::parse_one_of(
                t,
                &[
                    Expected::dim(Dimension::FORCE),
                    Expected::dim(Dimension::ACCELERATION),
                ],
            )
            .unwrap()
        };
        let f = LoadLimiter::from_quantity(&q("25 kN"));
        assert_eq!(f, LoadLimiter::Force { newtons: 25e3 });
        match f.model() {
            sled_model::LoadLimiter::Lbf(v) => assert!((v - 25e3 / POUND_FORCE_N).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        let g = LoadLimiter::from_quantity(&q("25 g"));
        match g {
            LoadLimiter::Gs(v) => assert!((v - 25.0).abs() < 1e-12, "{v}"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(g.model(), sled_model::LoadLimiter::G(v) if (v - 25.0).abs() < 1e-12));
        // 5660 lbf is the same setting written either way.
        let lbf = LoadLimiter::from_quantity(&q("5660 lbf")).model();
        assert!(matches!(lbf, sled_model::LoadLimiter::Lbf(v) if (v - 5660.0).abs() < 1e-9));
    }
}
