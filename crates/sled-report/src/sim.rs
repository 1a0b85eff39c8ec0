//! The simulator's set-up of a recorded shot, changed by the user if asked,
//! and the lockstep simulation re-run on the recorded sled acceleration.
//!
//! The set-up comes from the record's `sledctl.scenario` metadata in the
//! layout's form ([`ScenarioMeta`]) or, failing that, from the test and seat
//! files attached at the shot. The re-run feeds the recorded samples of the
//! lockstep input (the measured sled acceleration, g) to
//! `sled_model::Stream` exactly as the layout says the host did: the same
//! times and values, from rest at the first sample at or after the start
//! time, one output row per input sample.

use std::collections::BTreeMap;

use serde::Serialize;
use sled_config::SeatPreset;
use sled_model::{
    FloorInput, Harness, LoadLimiter, Method, Model, Scenario, SeatLaw, SeatParams, Stream,
};
use sled_record::SignalKind;
use sled_record::shot::ScenarioMeta;

use crate::error::{ReportError, Result};
use crate::shot::{Channel, Shot, design_signals};

/// Everything the simulator needs to re-run a shot.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSetup {
    /// The seat preset's name.
    pub seat: String,
    pub params: SeatParams,
    pub scenario: Scenario,
    pub method: Method,
    /// The signal fed to the simulator, `<topic>.<name>`.
    pub lockstep_input: String,
    /// The re-run starts at the first input sample at or after this, s.
    pub lockstep_start_s: f64,
    /// Where the set-up came from, for people.
    pub source: String,
    /// What the user changed: (code, recorded value, new value), in report units.
    pub changes: Vec<Change>,
    /// The seat preset's and the test's `[uncertainty]`, least specific
    /// first: what a corridor on the measured pulse lays over the shipped
    /// distributions (`sled_config::uncertainty::resolve`).
    pub uncertainty: [Option<sled_config::UncertaintySpec>; 2],
}

/// One changed value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Change {
    /// The Table II or Table I code (`CAB1`, `RA`, `QUO`).
    pub code: String,
    /// Its unit (the report's).
    pub unit: String,
    pub recorded: f64,
    pub new: f64,
}

/// The Table I codes of a run that are not seat properties, and their units.
const SCENARIO_CODES: [(&str, &str, &str); 5] = [
    ("RA", "lbf", "load-limiter setting"),
    (
        "RAG",
        "g",
        "load-limiter setting in G's of passenger-plus-seat weight",
    ),
    ("SB", "in", "initial belt slack"),
    ("SH", "in", "initial harness slack (puts the harness on)"),
    (
        "QUO",
        "1",
        "vertical-to-horizontal floor acceleration ratio",
    ),
];

fn parse_method(name: &str) -> Option<Method> {
    match name {
        "predictor-corrector" => Some(Method::predictor_corrector()),
        "dormand-prince" => Some(Method::dormand_prince()),
        _ => None,
    }
}

fn method_name(m: &Method) -> &'static str {
    match m {
        Method::PredictorCorrector { .. } => "predictor-corrector",
        Method::DormandPrince { .. } => "dormand-prince",
    }
}

fn params_from_codes<'a>(
    codes: impl IntoIterator<Item = (&'a str, f64)>,
    what: &str,
) -> Result<SeatParams> {
    SeatParams::from_codes(codes).map_err(|e| ReportError::model(what.to_string(), e))
}

impl SimSetup {
    /// The set-up of a recorded shot.
    pub fn from_shot(shot: &Shot) -> Result<SimSetup> {
        let uncertainty = [
            shot.seat.as_ref().and_then(|s| s.uncertainty.clone()),
            shot.test.as_ref().and_then(|t| t.uncertainty.clone()),
        ];
        if let Some(meta) = &shot.scenario {
            let mut setup = SimSetup::from_meta(meta, "the record's sledctl.scenario metadata")?;
            setup.uncertainty = uncertainty;
            return Ok(setup);
        }
        let (Some(test), Some(seat)) = (&shot.test, &shot.seat) else {
            return Err(ReportError::Missing {
                path: shot.path.clone(),
                what: "neither sledctl.scenario metadata nor the test and seat files are in the record: \
                       the simulator set-up is not known"
                    .into(),
            });
        };
        let (params, scenario) = test.model_inputs(seat).map_err(|e| {
            ReportError::model(
                "the attached seat preset with the test's overrides".to_string(),
                e,
            )
        })?;
        Ok(SimSetup {
            seat: test.seat_with_overrides(seat).name.clone(),
            params,
            scenario,
            method: Method::default(),
            lockstep_input: ScenarioMeta::default_input(),
            lockstep_start_s: 0.0,
            source:
                "the test.toml and seat.toml attached to the record (no sledctl.scenario metadata)"
                    .into(),
            changes: Vec::new(),
            uncertainty,
        })
    }

    /// The set-up a [`ScenarioMeta`] describes.
    pub fn from_meta(meta: &ScenarioMeta, source: &str) -> Result<SimSetup> {
        let params = params_from_codes(
            meta.codes.iter().map(|(k, v)| (k.as_str(), *v)),
            "sledctl.scenario codes",
        )?;
        let seat_law = match meta.seat_law.as_str() {
            "ratchet" => SeatLaw::Ratchet,
            "elastic-plastic" => SeatLaw::ElasticPlastic,
            other => {
                return Err(ReportError::Invalid(format!(
                    "sledctl.scenario: seat_law `{other}` is not `ratchet` or `elastic-plastic`"
                )));
            }
        };
        let method = parse_method(&meta.method).ok_or_else(|| {
            ReportError::Invalid(format!(
                "sledctl.scenario: method `{}` is not `predictor-corrector` or `dormand-prince`",
                meta.method
            ))
        })?;
        let scenario = Scenario {
            load_limiter: LoadLimiter::Lbf(meta.load_limiter_lbf),
            belt_slack_in: meta.belt_slack_in,
            harness: meta.harness_slack_in.map(|slack_in| Harness { slack_in }),
            quo: meta.quo,
            seat_law,
        };
        scenario
            .validate(&params)
            .map_err(|e| ReportError::model("sledctl.scenario", e))?;
        Ok(SimSetup {
            seat: meta.seat.clone(),
            params,
            scenario,
            method,
            lockstep_input: meta.lockstep_input.clone(),
            lockstep_start_s: meta.lockstep_start_s,
            source: source.to_string(),
            changes: Vec::new(),
            uncertainty: [None, None],
        })
    }

    /// The layout's form of this set-up (what the host writes as `sledctl.scenario`).
    pub fn to_meta(&self) -> ScenarioMeta {
        ScenarioMeta {
            seat: self.seat.clone(),
            codes: self
                .params
                .to_codes()
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
            load_limiter_lbf: self.scenario.load_limiter.lbf(&self.params),
            belt_slack_in: self.scenario.belt_slack_in,
            harness_slack_in: self.scenario.harness.map(|h| h.slack_in),
            quo: self.scenario.quo,
            seat_law: match self.scenario.seat_law {
                SeatLaw::Ratchet => "ratchet".into(),
                SeatLaw::ElasticPlastic => "elastic-plastic".into(),
            },
            method: method_name(&self.method).into(),
            lockstep_input: self.lockstep_input.clone(),
            lockstep_start_s: self.lockstep_start_s,
        }
    }

    /// Replaces every Table II code with those of another preset (the test's
    /// load-limiter setting, slack, harness and QUO stay).
    pub fn with_seat(mut self, preset: &SeatPreset) -> Result<SimSetup> {
        let params = params_from_codes(
            preset.values.iter().map(|(k, v)| (*k, *v)),
            &format!("seat preset {}", preset.name),
        )?;
        for (code, new) in params.to_codes() {
            let recorded = self.params.code(code).unwrap_or(f64::NAN);
            if recorded != new {
                self.changes.push(Change {
                    code: code.to_string(),
                    unit: SeatPreset::unit(code).unwrap_or("1").to_string(),
                    recorded,
                    new,
                });
            }
        }
        self.params = params;
        self.seat = preset.name.clone();
        self.uncertainty[0] = preset.uncertainty.clone();
        Ok(self)
    }

    /// Sets one value: a Table II code (`CAB1=1.08e4`, `W6=12 lb`) or a
    /// run code (`RA=6000 lbf`, `RAG=24 g`, `SB=0.5 in`, `SH=1 in`,
    /// `QUO=0.3`). A bare number is in the code's report unit.
    pub fn with_override(mut self, assignment: &str) -> Result<SimSetup> {
        let Some((code, text)) = assignment.split_once('=') else {
            return Err(ReportError::Invalid(format!(
                "--set {assignment}: expected CODE=VALUE (a Table II code such as CAB1, or RA, RAG, SB, SH, QUO)"
            )));
        };
        let code = code.trim().to_ascii_uppercase();
        let text = text.trim();
        let unit = if let Some((_, unit, _)) = SCENARIO_CODES.iter().find(|(c, _, _)| *c == code) {
            *unit
        } else if let Some(unit) = SeatPreset::unit(&code) {
            unit
        } else {
            return Err(ReportError::Invalid(format!(
                "--set {assignment}: `{code}` is neither a Table II code nor one of RA, RAG, SB, SH, QUO"
            )));
        };
        let value = parse_value(text, unit)
            .map_err(|why| ReportError::Invalid(format!("--set {assignment}: {why}")))?;
        let recorded;
        match code.as_str() {
            "RA" => {
                recorded = self.scenario.load_limiter.lbf(&self.params);
                self.scenario.load_limiter = LoadLimiter::Lbf(value);
            }
            "RAG" => {
                recorded = match self.scenario.load_limiter {
                    LoadLimiter::G(g) => g,
                    LoadLimiter::Lbf(f) => f / (self.params.passenger_weight_lb() + self.params.ws),
                };
                self.scenario.load_limiter = LoadLimiter::G(value);
            }
            "SB" => {
                recorded = self.scenario.belt_slack_in;
                self.scenario.belt_slack_in = value;
            }
            "SH" => {
                recorded = self.scenario.harness.map_or(f64::NAN, |h| h.slack_in);
                self.scenario.harness = Some(Harness { slack_in: value });
            }
            "QUO" => {
                recorded = self.scenario.quo;
                self.scenario.quo = value;
            }
            _ => {
                recorded = self.params.code(&code).unwrap_or(f64::NAN);
                self.params
                    .set_code(&code, value)
                    .map_err(|e| ReportError::Invalid(format!("--set {assignment}: {e}")))?;
            }
        }
        self.scenario
            .validate(&self.params)
            .map_err(|e| ReportError::Invalid(format!("--set {assignment}: {e}")))?;
        self.params
            .validate()
            .map_err(|e| ReportError::Invalid(format!("--set {assignment}: {e}")))?;
        self.changes.push(Change {
            code,
            unit: unit.to_string(),
            recorded,
            new: value,
        });
        Ok(self)
    }

    /// The `[uncertainty]` sections over the shipped distributions, least
    /// specific first (for `sled_config::uncertainty::resolve`).
    pub fn uncertainty_layers(&self) -> [Option<&sled_config::UncertaintySpec>; 2] {
        [self.uncertainty[0].as_ref(), self.uncertainty[1].as_ref()]
    }

    /// A short description for people: seat, load limiter, slack, harness, QUO.
    pub fn summary(&self) -> SetupSummary {
        SetupSummary {
            seat: self.seat.clone(),
            load_limiter_lbf: self.scenario.load_limiter.lbf(&self.params),
            belt_slack_in: self.scenario.belt_slack_in,
            harness_slack_in: self.scenario.harness.map(|h| h.slack_in),
            quo: self.scenario.quo,
            method: method_name(&self.method).to_string(),
            lockstep_input: self.lockstep_input.clone(),
            lockstep_start_s: self.lockstep_start_s,
            source: self.source.clone(),
            changes: self.changes.clone(),
        }
    }
}

/// What `--json` says of a set-up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetupSummary {
    pub seat: String,
    pub load_limiter_lbf: f64,
    pub belt_slack_in: f64,
    pub harness_slack_in: Option<f64>,
    pub quo: f64,
    pub method: String,
    pub lockstep_input: String,
    pub lockstep_start_s: f64,
    pub source: String,
    pub changes: Vec<Change>,
}

fn parse_value(text: &str, unit: &str) -> std::result::Result<f64, String> {
    if let Ok(v) = text.parse::<f64>() {
        return if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{text}` is not a finite number"))
        };
    }
    sled_units::parse_in(text, unit).map_err(|e| format!("{e} (the code's unit is {unit})"))
}

/// The lockstep simulation re-run on the recorded input.
#[derive(Debug, Clone, PartialEq)]
pub struct Resim {
    /// One channel per design variable (base names and the layout's units),
    /// kind `SimLockstep`, topic `/replay/design`.
    pub channels: Vec<Channel>,
    /// The input signal, its samples used and their span, s.
    pub input: String,
    pub samples: usize,
    pub start_s: f64,
    pub end_s: f64,
    /// When the front legs collapsed (the run stops there).
    pub seat_failed_s: Option<f64>,
    /// Why the run stopped before the end of the input, if it did.
    pub stopped: Option<String>,
}

/// The input a re-simulation of `shot` runs on: the channel `setup` names
/// (`<topic>.<name>`, or a measured channel's name) and its finite samples
/// (s on the record's clock, g of pulse) from `setup.lockstep_start_s` on.
/// Never empty. The one reading of it for [`resimulate`] and a corridor on
/// the measured pulse.
pub fn lockstep_input<'s>(
    shot: &'s Shot,
    setup: &SimSetup,
) -> Result<(&'s Channel, Vec<(f64, f64)>)> {
    let input = shot
        .channels
        .iter()
        .find(|c| {
            c.path() == setup.lockstep_input
                || (c.kind == SignalKind::Measured && c.name == setup.lockstep_input)
        })
        .ok_or_else(|| ReportError::Missing {
            path: shot.path.clone(),
            what: format!(
                "the lockstep input {} is not in the record",
                setup.lockstep_input
            ),
        })?;
    let samples: Vec<(f64, f64)> = input
        .time_s
        .iter()
        .zip(&input.values)
        .filter(|(t, v)| v.is_finite() && **t >= setup.lockstep_start_s)
        .map(|(t, v)| (*t, *v))
        .collect();
    if samples.is_empty() {
        return Err(ReportError::Missing {
            path: shot.path.clone(),
            what: format!(
                "{} has no sample at or after {} s to start the simulation from",
                setup.lockstep_input, setup.lockstep_start_s
            ),
        });
    }
    Ok((input, samples))
}

/// Re-runs the lockstep simulation of `shot` with `setup`.
pub fn resimulate(shot: &Shot, setup: &SimSetup) -> Result<Resim> {
    let (input, samples) = lockstep_input(shot, setup)?;
    let (t0, p0) = samples[0];
    let model = Model::new(setup.params.clone(), setup.scenario)
        .map_err(|e| ReportError::model("building the model", e))?;
    let stream = Stream::new(model, setup.method);
    let mut state = stream
        .start(t0, p0)
        .map_err(|e| ReportError::model("starting the simulation", e))?;
    let names = design_signals();
    let mut time_s = Vec::with_capacity(samples.len());
    let mut rows: Vec<[f64; 10]> = Vec::with_capacity(samples.len());
    let mut stopped = None;
    for &(t, p) in &samples {
        match stream.step(&mut state, FloorInput { t_s: t, pulse_g: p }) {
            Ok(sample) => {
                time_s.push(t);
                rows.push(sample.design().values());
            }
            Err(e) => {
                stopped = Some(format!("at {t:.4} s: {e}"));
                break;
            }
        }
    }
    let channels = names
        .iter()
        .enumerate()
        .map(|(k, (name, unit))| Channel {
            name: name.to_string(),
            unit: unit.to_string(),
            kind: SignalKind::SimLockstep,
            topic: "/replay/design".into(),
            metadata: BTreeMap::new(),
            time_s: time_s.clone(),
            values: rows.iter().map(|r| r[k]).collect(),
        })
        .collect();
    Ok(Resim {
        channels,
        input: input.path(),
        samples: time_s.len(),
        start_s: t0,
        end_s: time_s.last().copied().unwrap_or(t0),
        seat_failed_s: state.seat_failed_s(),
        stopped,
    })
}

/// The layout's default lockstep input, for set-ups rebuilt from files.
trait DefaultInput {
    fn default_input() -> String;
}

impl DefaultInput for ScenarioMeta {
    fn default_input() -> String {
        format!(
            "/measured/{}.{}",
            sled_record::shot::GROUP_SLED,
            sled_record::shot::SLED_ACCEL
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> SimSetup {
        let params = SeatParams::report_column(sled_model::table2::Column::B);
        SimSetup {
            seat: "B".into(),
            params,
            scenario: Scenario::default(),
            method: Method::default(),
            lockstep_input: ScenarioMeta::default_input(),
            lockstep_start_s: 0.0,
            source: "test".into(),
            changes: Vec::new(),
            uncertainty: [None, None],
        }
    }

    #[test]
    fn overrides_take_codes_and_units() {
        let s = setup().with_override("ra=6000 lbf").unwrap();
        assert_eq!(s.scenario.load_limiter, LoadLimiter::Lbf(6000.0));
        assert_eq!(s.changes[0].code, "RA");
        assert!(
            (s.changes[0].recorded - 5660.0).abs() < 0.5,
            "{:?}",
            s.changes
        );
        let s = s.with_override("RA=25 kN").unwrap();
        assert!(matches!(s.scenario.load_limiter, LoadLimiter::Lbf(f) if (f - 5620.2).abs() < 0.1));
        let s = s
            .with_override("QUO=0.3")
            .unwrap()
            .with_override("SH=1 in")
            .unwrap();
        assert_eq!(s.scenario.quo, 0.3);
        assert_eq!(s.scenario.harness.unwrap().slack_in, 1.0);
        let w6 = s.params.w[6];
        let s = s.with_override("W6=14").unwrap();
        assert_eq!(s.params.w[6], 14.0);
        assert_eq!(s.changes.last().unwrap().recorded, w6);
        for bad in ["RA", "NOPE=1", "RA=fast", "SB=2 lbf", "SB=-1", "QUO=nan"] {
            assert!(setup().with_override(bad).is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn the_layout_form_round_trips() {
        let s = setup().with_override("SB=0.5").unwrap();
        let back = SimSetup::from_meta(&s.to_meta(), "x").unwrap();
        assert_eq!(back.params, s.params);
        assert_eq!(back.scenario.belt_slack_in, 0.5);
        assert!(
            matches!(back.scenario.load_limiter, LoadLimiter::Lbf(f) if (f - 5660.0).abs() < 0.5)
        );
        let mut meta = s.to_meta();
        meta.method = "euler".into();
        assert!(SimSetup::from_meta(&meta, "x").is_err());
    }
}
