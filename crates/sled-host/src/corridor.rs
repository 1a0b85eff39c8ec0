//! The shot's prediction corridor (issue 15): the simulator's Monte Carlo
//! over its uncertain readings (`sled_study::uncertainty`, the same as
//! `sledctl sim --uncertainty`) on the shot's command pulse, the pulse the
//! prediction runs on. Each predicted peak gets its 90 % band (p05–p95),
//! the band's upper end is checked against the channels' ranges and the
//! test's limits, and after the shot each measured peak with a simulated
//! counterpart is judged inside or outside its band.
//!
//! It runs beside the shot, never in its way: [`CorridorTask`] computes it
//! on a worker of its own with one thread at a lowered priority (nice 10),
//! started before the operator confirms, so it is ready while the pre-shot
//! checks run and arming never waits for it. The supervisor does not know
//! it exists; the runner records it when it is ready (metadata
//! [`shot::META_CORRIDOR`] and the time bands on
//! `/sim/prediction/corridor`) and judges the peaks at the end.

use std::fmt::Write as _;

use sled_record::shot::CorridorMeta;
use sled_study::uncertainty::{self, Band, Options, Uncertainty};
use sled_units::convert_value;
use sled_worker::Worker;

use crate::error::{HostError, Result};
use crate::lockstep::design_signals;
use crate::plan::{CommandPulse, Plan};

/// The nice value of the corridor's thread.
const CORRIDOR_NICE: i32 = 10;

/// What a shot's corridor is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CorridorOptions {
    /// Monte Carlo samples (≥ 2).
    pub samples: usize,
    /// Seed of the design.
    pub seed: u64,
}

impl Default for CorridorOptions {
    fn default() -> Self {
        CorridorOptions {
            samples: 200,
            seed: uncertainty::DEFAULT_SEED,
        }
    }
}

/// A computed corridor, on the fire time base.
#[derive(Debug, Clone)]
pub struct Corridor {
    /// The Monte Carlo's result (peaks in the simulator's units, time bands
    /// from the start of the command pulse).
    pub result: Uncertainty,
    /// Start of the command pulse, s after fire.
    pub start_s: f64,
}

/// One channel's band, in the channel's unit.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ChannelBand {
    pub p05: f64,
    pub p50: f64,
    pub p95: f64,
}

impl ChannelBand {
    /// Whether `x` lies in [p05, p95].
    pub fn contains(&self, x: f64) -> bool {
        self.p05 <= x && x <= self.p95
    }
}

impl Corridor {
    /// The corridor of `plan`'s prediction: the test's seat and scenario,
    /// the shipped distributions of every uncertain reading that applies,
    /// the command pulse with the prediction's run options. Runs on the
    /// current rayon pool.
    pub fn compute(plan: &Plan, opts: CorridorOptions) -> Result<Corridor> {
        Job::of(plan, opts)?.run()
    }

    /// The band of a design variable's peak (`belt_load`), in its unit.
    /// The first ten keys of the corridor are the design variables, in the
    /// order of [`design_signals`].
    pub fn design_band(&self, design: &str) -> Option<Band> {
        let k = design_signals().iter().position(|(n, _)| n == design)?;
        self.result.peaks.get(k).map(|p| p.band)
    }

    /// The band of `channel`'s peak in the channel's unit, for a channel
    /// compared with a simulator output.
    pub fn channel_band(&self, plan: &Plan, channel: &str) -> Option<ChannelBand> {
        let c = plan
            .channels
            .channels
            .iter()
            .find(|c| c.config.name == channel)?;
        let sim = c.config.sim?;
        let band = self.design_band(sim.name())?;
        let unit = sled_model::DesignVariables::signal_unit(sim.name())?;
        let conv = |v: f64| convert_value(v, unit, &c.config.unit).ok();
        let (a, m, b) = (conv(band.p05)?, conv(band.p50)?, conv(band.p95)?);
        Some(ChannelBand {
            p05: a.min(b),
            p50: m,
            p95: a.max(b),
        })
    }

    /// What the operator must see before arming: a band that reaches a
    /// channel's full scale (the channel would saturate in a shot at the
    /// band's end) or the test's limit on a simulator output.
    pub fn warnings(&self, plan: &Plan) -> Vec<String> {
        let mut w = Vec::new();
        for c in &plan.channels.channels {
            let Some(b) = self.channel_band(plan, &c.config.name) else {
                continue;
            };
            let fs = c.config.full_scale;
            let reach = b.p05.abs().max(b.p95.abs());
            if reach >= 0.999 * fs {
                w.push(format!(
                    "the 90 % band of `{}` reaches its full scale: up to {:.0} {u} (p05 {:.0}, p95 {:.0}), its range is ±{:.0} {u}",
                    c.config.name,
                    reach,
                    b.p05,
                    b.p95,
                    fs,
                    u = c.config.unit
                ));
            }
        }
        for (out, limit_si) in &plan.req.test.limits {
            let Some(b) = self.design_band(out.name()) else {
                continue;
            };
            let Some(unit) = sled_model::DesignVariables::signal_unit(out.name()) else {
                continue;
            };
            let Ok(u) = sled_units::Unit::parse(unit) else {
                continue;
            };
            let reach = b.p05.abs().max(b.p95.abs());
            if u.to_si(reach) > *limit_si {
                w.push(format!(
                    "the 90 % band of `{}` exceeds the test's limit: up to {:.0} {unit}, limit {:.0} {unit}",
                    out.name(),
                    reach,
                    u.from_si(*limit_si)
                ));
            }
        }
        w
    }

    /// The bands for the plan text: each predicted peak with its band and
    /// its main driver, then the warnings.
    pub fn describe(&self, plan: &Plan) -> String {
        let r = &self.result;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "prediction corridor: 90 % bands from {} samples (seed {}) of {} uncertain readings{}:",
            r.samples,
            r.seed,
            r.inputs.len(),
            sled_study::text::failed_text(r)
        );
        let _ = writeln!(
            o,
            "  {:20} {:>10} {:>10} {:>10} {:>10}  unit   most driven by",
            "peak", "predicted", "p05", "p50", "p95"
        );
        for (pk, c) in plan.prediction.peaks.iter().zip(&r.peaks) {
            let driver = sled_study::text::main_driver(c);
            let _ = writeln!(
                o,
                "  {:20} {:>10.1} {:>10.1} {:>10.1} {:>10.1}  {:6} {driver}",
                pk.name, pk.value, c.band.p05, c.band.p50, c.band.p95, pk.unit
            );
        }
        for w in self.warnings(plan) {
            let _ = writeln!(o, "WARNING: {w}");
        }
        o
    }

    /// What the record keeps ([`shot::META_CORRIDOR`]).
    pub fn meta(&self) -> CorridorMeta {
        self.result.meta("command", self.start_s)
    }

    /// The record's time-band signals: each design variable with `suffix`
    /// ([`shot::CORRIDOR_LOW`] or [`shot::CORRIDOR_HIGH`]), in its unit.
    pub fn band_signals(suffix: &str) -> Vec<sled_record::Signal> {
        design_signals()
            .into_iter()
            .map(|(n, u)| sled_record::Signal::new(format!("{n}{suffix}"), u))
            .collect()
    }

    /// The time bands as rows: (s after fire, the p05 of each design
    /// variable, the p95 of each), as far as every design variable has a
    /// band.
    pub fn band_rows(&self) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
        self.result.band_rows(self.start_s)
    }
}

/// Everything a corridor is computed from, taken from the plan.
#[derive(Debug)]
struct Job {
    params: sled_model::SeatParams,
    scenario: sled_model::Scenario,
    pulse: CommandPulse,
    spec: sled_config::UncertaintySpec,
    mc: Options,
    start_s: f64,
}

impl Job {
    fn of(plan: &Plan, opts: CorridorOptions) -> Result<Job> {
        let (params, scenario) = plan.req.test.model_inputs(&plan.req.seat)?;
        let pulse = plan.command_pulse();
        let spec = plan.uncertainty.clone();
        let mc = Options {
            samples: opts.samples,
            seed: opts.seed,
            run: pulse.run_options(),
        };
        Ok(Job {
            params,
            scenario,
            pulse,
            spec,
            mc,
            start_s: plan.pulse_start_s(),
        })
    }

    fn run(&self) -> Result<Corridor> {
        let result = uncertainty::run_on(
            &self.params,
            &self.scenario,
            &self.pulse,
            &self.spec,
            &self.mc,
            &|_, _| {},
        )
        .map_err(HostError::Corridor)?;
        Ok(Corridor {
            result,
            start_s: self.start_s,
        })
    }
}

/// The corridor being computed beside the shot.
#[derive(Debug)]
pub struct CorridorTask {
    worker: Worker<Result<Corridor>>,
}

impl CorridorTask {
    /// Starts computing `plan`'s corridor on a worker of its own. Beside a
    /// running real-time shot (`beside_shot`): one rayon thread at nice
    /// [`CORRIDOR_NICE`], so the shot's receive thread and supervisor keep
    /// their cores. Otherwise (it is waited for before anything runs: the
    /// operator's confirmation, a co-simulated shot) on every core at the
    /// default priority, so nobody waits longer than needed (at nice 10 on
    /// a busy machine a co-simulated demo waited 7–10 s for it).
    pub fn spawn(plan: &Plan, opts: CorridorOptions, beside_shot: bool) -> Result<CorridorTask> {
        // Refused here, before anything runs, when the plan's seat or the
        // sample count cannot give a corridor.
        let job = Job::of(plan, opts)?;
        let worker = Worker::spawn("corridor", move |_stop| -> Result<Corridor> {
            if !beside_shot {
                return job.run();
            }
            // Best effort: at the default priority the corridor is only
            // less polite.
            let _ = crate::rt::lower_this_thread_priority(CORRIDOR_NICE);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .thread_name(|_| "corridor-mc".into())
                .start_handler(|_| {
                    let _ = crate::rt::lower_this_thread_priority(CORRIDOR_NICE);
                })
                .build()
                .map_err(|e| HostError::Rig(format!("the corridor's thread: {e}")))?;
            pool.install(|| job.run())
        })
        .map_err(HostError::Worker)?;
        Ok(CorridorTask { worker })
    }

    /// Whether it has finished (its result is ready without waiting).
    pub fn is_finished(&self) -> bool {
        self.worker.is_finished()
    }

    /// Waits for the result.
    pub fn wait(self) -> Result<Corridor> {
        self.worker.join().map_err(HostError::Worker)?
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::plan::tests::standard_request;

    fn opts(samples: usize, seed: u64) -> CorridorOptions {
        CorridorOptions { samples, seed }
    }

    #[test]
    fn the_corridor_runs_on_the_prediction_s_pulse_and_contains_it() {
        let plan = Plan::build(standard_request()).unwrap();
        let c = Corridor::compute(&plan, opts(24, 5)).unwrap();
        assert_eq!(c.result.failed, 0);
        // The nominal run of the corridor is the prediction, to the bit:
        // the same input, options and seat.
        for (pk, cp) in plan.prediction.peaks.iter().zip(&c.result.peaks) {
            assert_eq!(pk.value.to_bits(), cp.nominal.to_bits(), "{}", pk.name);
        }
        let belt = c.design_band("belt_load").unwrap();
        let predicted = plan.prediction.peaks[1].value;
        assert!(belt.p05 < belt.p95, "{belt:?}");
        assert!(belt.contains(predicted), "{predicted} not in {belt:?}");
        // In the channel's unit: the mock rig's belt channel is in lbf too.
        let ch = c.channel_band(&plan, "belt_load").unwrap();
        assert!((ch.p05 - belt.p05).abs() < 1e-9 && (ch.p95 - belt.p95).abs() < 1e-9);
        assert!(c.channel_band(&plan, "head_accel_x").is_none());
        // The time bands start at the pulse and hold p05 ≤ p95.
        let rows = c.band_rows();
        assert!(rows.len() > 100, "{} rows", rows.len());
        assert!((rows[0].0 - plan.pulse_start_s()).abs() < 1e-12);
        assert!(
            rows.iter()
                .all(|(_, lo, hi)| lo.iter().zip(hi).all(|(a, b)| a <= b))
        );
        let text = c.describe(&plan);
        assert!(
            text.contains("90 % bands from 24 samples (seed 5)"),
            "{text}"
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_corridor_and_another_seed_another() {
        let plan = Plan::build(standard_request()).unwrap();
        let a = Corridor::compute(&plan, opts(12, 9)).unwrap().meta();
        let b = Corridor::compute(&plan, opts(12, 9)).unwrap().meta();
        let c = Corridor::compute(&plan, opts(12, 10)).unwrap().meta();
        assert_eq!(a, b);
        assert_ne!(a.peaks, c.peaks);
        let belt = a.design_peak("belt_load").unwrap();
        assert_eq!(belt.key, "belt_load_lbf");
        assert_eq!(belt.drivers.len(), a.inputs.len());
    }

    #[test]
    fn a_band_reaching_a_channel_s_full_scale_or_the_test_s_limit_warns() {
        let mut req = standard_request();
        let belt = req
            .rig
            .channels
            .iter_mut()
            .find(|c| c.name == "belt_load")
            .unwrap();
        // Between the predicted peak and the band's upper end.
        belt.full_scale = 5200.0;
        let plan = Plan::build(req).unwrap();
        let c = Corridor::compute(&plan, opts(24, 5)).unwrap();
        let band = c.channel_band(&plan, "belt_load").unwrap();
        assert!(band.p95 > 5200.0, "{band:?}");
        let w = c.warnings(&plan);
        assert!(
            w.iter()
                .any(|w| w.contains("`belt_load` reaches its full scale")),
            "{w:?}"
        );
        let quiet = Corridor::compute(&Plan::build(standard_request()).unwrap(), opts(24, 5))
            .unwrap()
            .warnings(&Plan::build(standard_request()).unwrap());
        assert!(quiet.is_empty(), "{quiet:?}");
    }

    #[test]
    fn the_test_s_uncertainty_section_is_what_the_corridor_varies_and_the_record_says_so() {
        let mut req = standard_request();
        req.test.uncertainty = sled_config::parse_uncertainty(
            "tests/lab.toml",
            "[uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"4 in\"\nhigh = \"9 in\"\n\
             [uncertainty.U]\ndistribution = \"uniform\"\nlow = 0.6\nhigh = 0.8\nreason = \"cover material\"\n",
        )
        .unwrap();
        let plan = Plan::build(req).unwrap();
        let meta = Corridor::compute(&plan, opts(12, 9)).unwrap().meta();
        let input = |code: &str| meta.inputs.iter().find(|i| i.code == code).unwrap();
        assert_eq!(input("ELB").distribution, "uniform 4 to 9 in");
        assert_eq!(input("ELB").reason, "set in tests/lab.toml");
        assert_eq!(input("U").reason, "cover material");
        // The shipped inputs the file does not name stay.
        assert!(
            meta.inputs.iter().any(|i| i.code == "XSE"),
            "{:?}",
            meta.inputs
        );
        let shipped = Corridor::compute(&Plan::build(standard_request()).unwrap(), opts(12, 9))
            .unwrap()
            .meta();
        assert_eq!(meta.inputs.len(), shipped.inputs.len() + 1);
        assert_ne!(meta.peaks, shipped.peaks);
    }

    #[test]
    fn a_section_that_cannot_hold_the_prediction_refuses_the_plan() {
        let mut req = standard_request();
        req.test.uncertainty = sled_config::parse_uncertainty(
            "tests/lab.toml",
            "[uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"6 in\"\nhigh = \"9 in\"\n",
        )
        .unwrap();
        let e = Plan::build(req).unwrap_err().to_string();
        assert!(
            e.starts_with("the prediction corridor's inputs: tests/lab.toml:1:1: uncertainty.ELB: the prediction uses ELB = 5 in"),
            "{e}"
        );
    }

    #[test]
    fn the_task_computes_the_same_corridor_on_its_own_thread() {
        let plan = Plan::build(standard_request()).unwrap();
        let task = CorridorTask::spawn(&plan, opts(8, 3), true).unwrap();
        let here = Corridor::compute(&plan, opts(8, 3)).unwrap();
        assert_eq!(task.wait().unwrap().meta(), here.meta());
        // Too few samples is refused when it runs, as a corridor error.
        let e = CorridorTask::spawn(&plan, opts(1, 3), false)
            .unwrap()
            .wait()
            .unwrap_err();
        assert!(e.to_string().contains("at least 2 samples"), "{e}");
    }
}
