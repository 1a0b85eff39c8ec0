//! One run of the simulator (`sledctl sim`): the set-up from a typed
//! request (a test definition, or the report's standard case, with what the
//! caller overrides), and the run's JSON document.
//!
//! A collapsed seat ("seat failed": the front legs reached YPPSC) is a
//! result, not an error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use serde::ser::SerializeMap;
use sled_config::{SeatPreset, TestConfig, UncertaintySpec, builtin, load};
use sled_model::sweep::DesignSample;
use sled_model::table2;
use sled_model::{
    DesignVariables, Harness, LoadLimiter, Model, Peak, Peaks, RunOptions, Sample, Scenario,
    SeatLaw, SeatParams, Trace,
};
use sled_pulse::{Catalog, Pulse};

use crate::error::{Context, Result, StudyError};
use crate::input::{self, CodeValue, ShapePulse, ZERO_DAMPING};

/// What one run is asked for. Every field left `None` (or `false`) comes
/// from the test definition, or from the report's standard case
/// (`rig-config/tests/standard.toml`) without one.
#[derive(Debug, Clone, Default)]
pub struct SimRequest {
    /// A test definition file: pulse, seat (with its overrides), load
    /// limiter, QUO, belt slack and harness.
    pub test: Option<PathBuf>,
    /// Seat preset: `A`, `B`, `C` or a preset file.
    pub seat: Option<String>,
    /// Pulse: catalog id or pulse file.
    pub pulse: Option<String>,
    /// Load-limiter setting.
    pub load_limiter: Option<sled_config::LoadLimiter>,
    /// Ratio of vertical to horizontal floor acceleration (Eq. 17).
    pub quo: Option<f64>,
    /// Initial belt slack, in.
    pub slack_in: Option<f64>,
    /// Wear the shoulder harness.
    pub harness: bool,
    /// Initial harness slack, in (implies the harness).
    pub harness_slack_in: Option<f64>,
    /// Table II overrides, applied after the test's and the asterisk's.
    pub set: Vec<CodeValue>,
    /// The report's asterisk: CAY2F = CAY2R = 0.
    pub zero_damping: bool,
    /// Seat routine.
    pub seat_law: SeatLaw,
}

/// Everything one run needs, resolved.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The pulse.
    pub pulse: Pulse,
    /// The seat preset, before the overrides.
    pub preset: SeatPreset,
    /// Overrides applied (test file, zero damping, the request's), in order.
    pub overrides: Vec<CodeValue>,
    /// The seat after the overrides.
    pub params: SeatParams,
    /// Load limiter, slack, harness, QUO and seat routine.
    pub scenario: Scenario,
    /// Whether the asterisk was asked for.
    pub zero_damping: bool,
    /// What `--uncertainty` varies: the shipped distributions with the seat
    /// preset's and the test's `[uncertainty]` laid over them
    /// (`sled_config::uncertainty::resolve`).
    pub uncertainty: UncertaintySpec,
}

/// Resolves `req` against `catalog`: reads the test and seat files it
/// names, applies the overrides and checks the result.
pub fn setup(req: &SimRequest, catalog: &Catalog) -> Result<Setup> {
    let (test, base_dir): (TestConfig, PathBuf) = match &req.test {
        Some(path) => (
            load::load_test(path, catalog)
                .with_context(|| format!("--test `{}`", path.display()))?,
            path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        ),
        None => (
            builtin::standard_test().context("the shipped standard test")?,
            PathBuf::from("."),
        ),
    };
    let preset = match &req.seat {
        Some(s) => input::seat_preset(s)?,
        None => load::resolve_seat(&test.seat, &base_dir).context("the test's seat preset")?,
    };
    let pulse = match &req.pulse {
        Some(id) => input::pulse(id, catalog).with_context(|| format!("--pulse `{id}`"))?,
        None => load::resolve_pulse(test.pulse.as_str(), catalog, &base_dir)
            .with_context(|| format!("the test's pulse `{}`", test.pulse.as_str()))?,
    };
    let mut overrides: Vec<CodeValue> = test
        .seat_overrides
        .iter()
        .map(|(code, value)| CodeValue {
            code,
            value: *value,
        })
        .collect();
    if req.zero_damping {
        overrides.extend(
            ZERO_DAMPING
                .iter()
                .map(|code| CodeValue { code, value: 0.0 }),
        );
    }
    overrides.extend(req.set.iter().cloned());
    let mut params = input::seat_params(&preset)?;
    input::apply_overrides(&mut params, &overrides)?;
    params
        .validate()
        .context("the seat parameters after the overrides")?;
    let harness = if req.harness || req.harness_slack_in.is_some() {
        Some(Harness {
            slack_in: req.harness_slack_in.unwrap_or(0.0),
        })
    } else if test.harness {
        Some(Harness {
            slack_in: test.harness_slack_in(),
        })
    } else {
        None
    };
    let scenario = Scenario {
        load_limiter: req.load_limiter.unwrap_or(test.load_limiter).model(),
        belt_slack_in: req.slack_in.unwrap_or_else(|| test.belt_slack_in()),
        harness,
        quo: req.quo.unwrap_or(test.quo),
        seat_law: req.seat_law,
    };
    if let Some(q) = req.quo
        && !q.is_finite()
    {
        return Err(StudyError::Invalid(format!(
            "--quo must be a finite number, got {q}"
        )));
    }
    scenario.validate(&params).context("the scenario")?;
    let uncertainty =
        sled_config::uncertainty::resolve(&params, &scenario, &test.uncertainty_layers(&preset))?;
    Ok(Setup {
        pulse,
        preset,
        overrides,
        params,
        scenario,
        zero_damping: req.zero_damping,
        uncertainty,
    })
}

impl Setup {
    /// The load-limiter setting in lbf and in G's of passenger plus seat.
    pub fn load_limiter(&self) -> (f64, f64) {
        load_limiter_lbf_g(&self.scenario.load_limiter, &self.params)
    }
}

/// A setting in lbf and in G's of the seat's passenger plus seat weight.
pub fn load_limiter_lbf_g(ll: &LoadLimiter, params: &SeatParams) -> (f64, f64) {
    let occupied = params.passenger_weight_lb() + params.ws;
    let lbf = ll.lbf(params);
    (lbf, lbf / occupied)
}

// ---------------------------------------------------------------- documents

/// A peak with its time, for JSON.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PeakOut {
    /// The value, signed, in the variable's unit.
    pub value: f64,
    /// When, s.
    pub t_s: f64,
}

impl From<Peak> for PeakOut {
    fn from(p: Peak) -> PeakOut {
        PeakOut {
            value: p.value,
            t_s: p.t_s,
        }
    }
}

/// The peaks as a JSON object in the report's order: the ten design
/// variables, then cushion load, cushion moment and head acceleration.
#[derive(Debug, Clone, Copy)]
pub struct PeaksOut(pub Peaks);

impl Serialize for PeaksOut {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let named = named_peaks(&self.0);
        let mut m = s.serialize_map(Some(named.len()))?;
        for (name, peak) in named {
            m.serialize_entry(name, &PeakOut::from(peak))?;
        }
        m.end()
    }
}

/// Number of keys of `"peaks"`: the ten design variables and three more.
pub const N_PEAK_KEYS: usize = 13;

/// The keys of `"peaks"` in order (the ten design variables, then
/// cushion load, cushion moment and head acceleration), each with its peak:
/// the one list of those keys.
pub fn named_peaks(p: &Peaks) -> [(&'static str, Peak); N_PEAK_KEYS] {
    let mut out = [("", Peak::default()); N_PEAK_KEYS];
    for (slot, named) in out.iter_mut().zip(p.named()) {
        *slot = named;
    }
    out[10] = ("cushion_load_lbf", p.cushion_lbf);
    out[11] = ("cushion_moment_lbin", p.cushion_moment_lbin);
    out[12] = ("head_accel_g", p.tac6_g);
    out
}

/// The quantities of [`named_peaks`] at one output sample, same order.
pub fn peak_quantities(s: &Sample) -> [f64; N_PEAK_KEYS] {
    let mut out = [0.0; N_PEAK_KEYS];
    out[..10].copy_from_slice(&s.design().values());
    out[10] = s.pc_lbf;
    out[11] = s.xmoc_lbin;
    out[12] = s.tac6_g;
    out
}

/// The unit of each key of [`named_peaks`], same order.
pub fn peak_units() -> [&'static str; N_PEAK_KEYS] {
    let mut out = [""; N_PEAK_KEYS];
    for (slot, v) in out.iter_mut().zip(DesignVariables::TABLE) {
        *slot = v.unit;
    }
    out[10] = "lb";
    out[11] = "lb*in";
    out[12] = "G";
    out
}

/// The extra peaks after the design variables: (words, unit, peak).
pub fn extra_peaks(p: &Peaks) -> [(&'static str, &'static str, Peak); 3] {
    [
        ("cushion load", "lb", p.cushion_lbf),
        ("cushion moment", "lb*in", p.cushion_moment_lbin),
        ("head acceleration", "G", p.tac6_g),
    ]
}

/// The pulse, summarised.
#[derive(Debug, Serialize)]
pub struct PulseOut<'a> {
    pub id: &'a str,
    pub title: &'a str,
    pub family: &'a str,
    pub peak_g: f64,
    pub duration_s: f64,
    pub rise_time_s: f64,
    pub delta_v_fps: f64,
}

/// One override and its Table II unit.
#[derive(Debug, Serialize)]
pub struct OverrideOut {
    pub value: f64,
    pub unit: &'static str,
}

/// The run's set-up, as run.
#[derive(Debug, Serialize)]
pub struct ScenarioOut<'a> {
    pub pulse: PulseOut<'a>,
    pub seat: &'a str,
    pub seat_description: &'a str,
    pub passenger_weight_lb: f64,
    pub seat_weight_lb: f64,
    pub load_limiter_lbf: f64,
    pub load_limiter_g: f64,
    pub quo: f64,
    pub belt_slack_in: f64,
    pub harness: bool,
    pub harness_slack_in: Option<f64>,
    pub zero_damping: bool,
    pub overrides: BTreeMap<&'static str, OverrideOut>,
    pub seat_law: &'static str,
    pub method: &'static str,
    pub t_end_s: f64,
}

/// `sledctl sim --json`.
#[derive(Debug, Serialize)]
pub struct SimOut<'a> {
    pub scenario: ScenarioOut<'a>,
    pub peaks: PeaksOut,
    pub seat_failed: bool,
    pub seat_failed_s: Option<f64>,
    pub t_reached_s: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub evaluations: u64,
    pub wall_time_s: f64,
}

/// How a run was integrated, for its document.
#[derive(Debug, Clone, Copy)]
pub struct RunNames {
    /// The seat routine's name (`ratchet`).
    pub seat_law: &'static str,
    /// The integrator's name (`predictor-corrector`).
    pub method: &'static str,
    /// Simulated time, s.
    pub t_end_s: f64,
}

/// The unit of a Table II code (empty when unknown).
pub fn code_unit(code: &str) -> &'static str {
    table2::spec(code).map(|c| c.unit).unwrap_or("")
}

impl SimOut<'_> {
    /// The document of `trace`, run on `s`.
    pub fn new<'a>(s: &'a Setup, run: RunNames, trace: &Trace, wall_time_s: f64) -> SimOut<'a> {
        let sum = s.pulse.summary();
        let (ll, ll_g) = s.load_limiter();
        SimOut {
            scenario: ScenarioOut {
                pulse: PulseOut {
                    id: &s.pulse.id,
                    title: &s.pulse.title,
                    family: s.pulse.shape.family(),
                    peak_g: sum.peak_g,
                    duration_s: sum.duration_s,
                    rise_time_s: sum.rise_time_s,
                    delta_v_fps: sum.delta_v_fps,
                },
                seat: &s.preset.name,
                seat_description: &s.preset.description,
                passenger_weight_lb: s.params.passenger_weight_lb(),
                seat_weight_lb: s.params.ws,
                load_limiter_lbf: ll,
                load_limiter_g: ll_g,
                quo: s.scenario.quo,
                belt_slack_in: s.scenario.belt_slack_in,
                harness: s.scenario.harness.is_some(),
                harness_slack_in: s.scenario.harness.map(|h| h.slack_in),
                zero_damping: s.zero_damping,
                overrides: s
                    .overrides
                    .iter()
                    .map(|o| {
                        (
                            o.code,
                            OverrideOut {
                                value: o.value,
                                unit: code_unit(o.code),
                            },
                        )
                    })
                    .collect(),
                seat_law: run.seat_law,
                method: run.method,
                t_end_s: run.t_end_s,
            },
            peaks: PeaksOut(trace.peaks),
            seat_failed: trace.seat_failed_s.is_some(),
            seat_failed_s: trace.seat_failed_s,
            t_reached_s: trace.t_end_s,
            steps: trace.stats.steps,
            rejected_steps: trace.stats.rejected,
            evaluations: trace.stats.evals,
            wall_time_s,
        }
    }
}

/// The sentence for a collapsed seat.
pub fn seat_failed_sentence(t_s: f64, params: &SeatParams) -> String {
    format!(
        "SEAT FAILED: the front legs collapsed (shortening reached YPPSC = {:.2} in) at t = {t_s:.4} s; \
         the run stopped there and the peaks are those up to that time",
        params.yppsc
    )
}

/// Design-variable samples as CSV, units in the header.
pub fn series_csv(series: &[DesignSample]) -> String {
    let mut s = String::from("t_s,floor_decel_g");
    for n in DesignVariables::NAMES {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    for d in series {
        s.push_str(&format!("{},{}", d.t_s, d.pulse_g));
        for v in d.values {
            s.push_str(&format!(",{v}"));
        }
        s.push('\n');
    }
    s
}

/// Runs `s` with `opts`: the trace and the wall time it took, s.
pub fn run(s: &Setup, opts: &RunOptions) -> Result<(Trace, f64)> {
    let model = Model::new(s.params.clone(), s.scenario).context("building the model")?;
    let pulse = ShapePulse::new(&s.pulse.shape);
    let start = Instant::now();
    let trace = sled_model::run(&model, &pulse, opts)
        .with_context(|| format!("simulating {} on seat {}", s.pulse.id, s.preset.name))?;
    Ok((trace, start.elapsed().as_secs_f64()))
}
