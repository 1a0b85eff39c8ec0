//! Chapter 2 parameter studies as lists of independent runs: build the
//! cases (pulses × load-limiter settings × slack × any Table II code …),
//! run them, and tabulate the maxima of the design variables.
//!
//! [`run_case`] runs one case; [`run_parallel`] runs a list of them as one
//! [`crate::batch::Batch`] on the rayon pool it is called in, calling a progress callback after each one,
//! and returns the results in case order. The caller owns the threads: it
//! picks the pool and its size (`pool.install(|| run_parallel(..))`); called
//! outside any pool, rayon's global pool is used. The cases are independent
//! and the engine is deterministic, so a result does not depend on the
//! number of threads (tested). No clock is read here: a caller that wants
//! wall times measures them around the call.

use crate::batch::Batch;
use crate::error::ModelError;
use crate::integrate::Stats;
use crate::model::Model;
use crate::output::{DesignVariables, Peaks, Sample};
use crate::params::{LoadLimiter, Scenario, SeatParams};
use crate::sim::{PulseInput, RunOptions, Trace, run};

/// What a run keeps besides its maxima.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Record {
    /// Maxima and their times only (the cheapest).
    #[default]
    PeaksOnly,
    /// Also the design variables every `interval_s` seconds (time histories).
    Series {
        /// Sample interval (s).
        interval_s: f64,
    },
}

/// One run of a study.
#[derive(Debug, Clone)]
pub struct Case<P> {
    /// What varies, e.g. `"pulse=fig17:3 RA=5660lbf"`.
    pub label: String,
    /// Seat and passenger.
    pub params: SeatParams,
    /// Load limiter, slack, harness, QUO, seat routine.
    pub scenario: Scenario,
    /// The floor pulse.
    pub pulse: P,
    /// What to keep.
    pub record: Record,
}

impl<P> Case<P> {
    /// A case that keeps maxima only.
    pub fn new(label: impl Into<String>, params: SeatParams, scenario: Scenario, pulse: P) -> Self {
        Case {
            label: label.into(),
            params,
            scenario,
            pulse,
            record: Record::PeaksOnly,
        }
    }

    /// The same case, also keeping the design variables every `interval_s`.
    pub fn with_series(mut self, interval_s: f64) -> Self {
        self.record = Record::Series { interval_s };
        self
    }
}

/// The design variables at one instant of a recorded run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignSample {
    /// Time (s).
    pub t_s: f64,
    /// The floor pulse at that time (G of deceleration).
    pub pulse_g: f64,
    /// Values in the order of [`DesignVariables::NAMES`].
    pub values: [f64; 10],
}

impl DesignSample {
    /// The design variables of one full output sample.
    pub fn from_sample(s: &Sample) -> DesignSample {
        DesignSample {
            t_s: s.t_s,
            pulse_g: -s.ax_g,
            values: s.design().values(),
        }
    }

    /// A design variable by name, with or without its unit suffix.
    pub fn get(&self, name: &str) -> Option<f64> {
        DesignVariables::index_of(name).map(|i| self.values[i])
    }
}

/// The maxima of one run.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// The case's label.
    pub label: String,
    /// The load-limiter setting used (lb).
    pub load_limiter_lbf: f64,
    /// Maxima with their times.
    pub peaks: Peaks,
    /// Set when the front legs collapsed.
    pub seat_failed_s: Option<f64>,
    /// Work counters.
    pub stats: Stats,
    /// Time reached (s): the end time, or the collapse time.
    pub t_end_s: f64,
    /// The design variables over time when the case asked for them
    /// ([`Record::Series`]), else empty.
    pub series: Vec<DesignSample>,
}

/// Reported to the progress callback of [`run_parallel`] after each case.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// Cases finished so far, this one included.
    pub done: usize,
    /// Cases in the study.
    pub total: usize,
    /// The label of the case just finished.
    pub label: &'a str,
    /// Whether it ran to a result (a collapsed seat is a result; an
    /// integration failure is not).
    pub ok: bool,
}

/// One axis of a study.
#[derive(Debug, Clone, PartialEq)]
pub enum Axis {
    /// Load-limiter settings (Figures 43–50).
    LoadLimiter(Vec<LoadLimiter>),
    /// Belt slack S_B in inches (Figures 99–106).
    BeltSlack(Vec<f64>),
    /// Ratio of vertical to horizontal acceleration.
    Quo(Vec<f64>),
    /// Any Table II code over values in its report unit.
    Code {
        /// The code, e.g. `"RB"`.
        code: String,
        /// Its values.
        values: Vec<f64>,
    },
}

impl Axis {
    fn len(&self) -> usize {
        match self {
            Axis::LoadLimiter(v) => v.len(),
            Axis::BeltSlack(v) | Axis::Quo(v) => v.len(),
            Axis::Code { values, .. } => values.len(),
        }
    }
}

/// Every case of `cases` once per value of `axis` (apply repeatedly for a
/// Cartesian product). A bad code or value is rejected before anything runs.
pub fn expand<P: Clone>(cases: &[Case<P>], axis: &Axis) -> Result<Vec<Case<P>>, ModelError> {
    let mut out = Vec::with_capacity(cases.len() * axis.len());
    for c in cases {
        match axis {
            Axis::LoadLimiter(settings) => {
                for &ll in settings {
                    let mut n = c.clone();
                    n.scenario.load_limiter = ll;
                    n.label = join(&c.label, &format!("RA={:.0}lbf", ll.lbf(&c.params)));
                    out.push(n);
                }
            }
            Axis::BeltSlack(values) => {
                for &v in values {
                    let mut n = c.clone();
                    n.scenario.belt_slack_in = v;
                    n.label = join(&c.label, &format!("SB={v}in"));
                    out.push(n);
                }
            }
            Axis::Quo(values) => {
                for &v in values {
                    let mut n = c.clone();
                    n.scenario.quo = v;
                    n.label = join(&c.label, &format!("QUO={v}"));
                    out.push(n);
                }
            }
            Axis::Code { code, values } => {
                for &v in values {
                    let mut n = c.clone();
                    n.params.set_code(code, v)?;
                    n.label = join(&c.label, &format!("{code}={v}"));
                    out.push(n);
                }
            }
        }
    }
    for c in &out {
        c.params.validate()?;
        c.scenario.validate(&c.params)?;
    }
    Ok(out)
}

fn join(a: &str, b: &str) -> String {
    if a.is_empty() {
        b.to_string()
    } else {
        format!("{a} {b}")
    }
}

/// The run options of one case: `opts` with the output interval its
/// [`Record`] asks for.
fn case_options<P>(case: &Case<P>, opts: &RunOptions) -> Result<RunOptions, ModelError> {
    let output_interval_s = match case.record {
        Record::PeaksOnly => 0.0,
        Record::Series { interval_s } if interval_s.is_finite() && interval_s > 0.0 => interval_s,
        Record::Series { interval_s } => {
            return Err(ModelError::InvalidScenario(format!(
                "series interval must be a positive number of seconds, got {interval_s}"
            )));
        }
    };
    Ok(RunOptions {
        output_interval_s,
        ..*opts
    })
}

fn case_result<P>(case: &Case<P>, tr: Trace) -> CaseResult {
    CaseResult {
        label: case.label.clone(),
        load_limiter_lbf: case.scenario.load_limiter.lbf(&case.params),
        peaks: tr.peaks,
        seat_failed_s: tr.seat_failed_s,
        stats: tr.stats,
        t_end_s: tr.t_end_s,
        series: tr.samples.iter().map(DesignSample::from_sample).collect(),
    }
}

/// Runs one case; `opts.output_interval_s` is replaced by what the case's
/// [`Record`] asks for.
pub fn run_case<P: PulseInput>(
    case: &Case<P>,
    opts: &RunOptions,
) -> Result<CaseResult, ModelError> {
    let model = Model::new(case.params.clone(), case.scenario)?;
    let tr = run(&model, &case.pulse, &case_options(case, opts)?)?;
    Ok(case_result(case, tr))
}

/// Runs every case as one [`Batch`] on the current rayon pool (each
/// distinct seat and scenario built once) and returns the results in the
/// order of `cases`, the same as [`run_case`] gives each. `progress` is
/// called once per case as it finishes (from the worker that ran it, so in
/// completion order); a failed case does not stop the others.
pub fn run_parallel<P: PulseInput + Sync>(
    cases: &[Case<P>],
    opts: &RunOptions,
    progress: &(dyn Fn(&Progress<'_>) + Sync),
) -> Vec<Result<CaseResult, ModelError>> {
    let batch = Batch::new(cases.iter().map(|c| (&c.params, &c.scenario)));
    let total = cases.len();
    batch.run(
        |i| &cases[i].pulse,
        |i| case_options(&cases[i], opts),
        |i, tr| case_result(&cases[i], tr),
        |i, done, ok| {
            progress(&Progress {
                done,
                total,
                label: &cases[i].label,
                ok,
            })
        },
    )
}

/// The results as CSV: label, load limiter, then every design variable's
/// maximum and its time, then the collapse time (empty if none).
pub fn to_csv(results: &[CaseResult]) -> String {
    let mut s = String::from("label,load_limiter_lbf");
    for n in DesignVariables::NAMES {
        s.push_str(&format!(",{n},{n}_t_s"));
    }
    s.push_str(",seat_failed_s\n");
    for r in results {
        s.push_str(&format!(
            "\"{}\",{}",
            r.label.replace('"', "'"),
            r.load_limiter_lbf
        ));
        for p in r.peaks.design {
            s.push_str(&format!(",{},{}", p.value, p.t_s));
        }
        match r.seat_failed_s {
            Some(t) => s.push_str(&format!(",{t}\n")),
            None => s.push_str(",\n"),
        }
    }
    s
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::sim::Triangle;
    use crate::table2::Column;

    #[test]
    fn load_limiter_study_over_two_pulses() {
        let mut p = SeatParams::report_column(Column::B);
        for c in ["CAY2F", "CAY2R", "CAX2"] {
            p.set_code(c, 0.0).unwrap();
        }
        let base: Vec<Case<Triangle>> = [(0.05, "pulse=1"), (0.15, "pulse=2")]
            .iter()
            .map(|&(rise, l)| {
                Case::new(
                    l,
                    p.clone(),
                    Scenario::default(),
                    Triangle::new(20.0, rise, 0.2),
                )
            })
            .collect();
        let axis = Axis::LoadLimiter(vec![LoadLimiter::G(15.0), LoadLimiter::G(35.0)]);
        let cases = expand(&base, &axis).unwrap();
        assert_eq!(cases.len(), 4);
        assert_eq!(cases[1].label, "pulse=1 RA=7924lbf");
        let res: Vec<CaseResult> = cases
            .iter()
            .map(|c| run_case(c, &RunOptions::default()).unwrap())
            .collect();
        for pair in res.chunks(2) {
            let (lo, hi) = (&pair[0].peaks, &pair[1].peaks);
            assert!(lo.get("belt_load").unwrap().value < hi.get("belt_load").unwrap().value);
            assert!(
                lo.get("seat_displacement").unwrap().value
                    > hi.get("seat_displacement").unwrap().value
            );
        }
        let csv = to_csv(&res);
        assert_eq!(csv.lines().count(), 5);
        assert_eq!(
            csv.lines().next().unwrap().split(',').count(),
            2 + 2 * 10 + 1
        );
    }

    #[test]
    fn a_bad_code_is_rejected_before_anything_runs() {
        let base = vec![Case::new(
            "",
            SeatParams::report_column(Column::A),
            Scenario::default(),
            Triangle::new(20.0, 0.1, 0.2),
        )];
        let axis = Axis::Code {
            code: "W1".into(),
            values: vec![40.0, -1.0],
        };
        assert!(matches!(
            expand(&base, &axis),
            Err(ModelError::InvalidValue { code, .. }) if code == "W1"
        ));
        let axis = Axis::Code {
            code: "NOPE".into(),
            values: vec![1.0],
        };
        assert!(matches!(
            expand(&base, &axis),
            Err(ModelError::UnknownCode(_))
        ));
    }

    fn zero_damped_b() -> SeatParams {
        let mut p = SeatParams::report_column(Column::B);
        for c in ["CAY2F", "CAY2R"] {
            p.set_code(c, 0.0).unwrap();
        }
        p
    }

    #[test]
    fn parallel_results_equal_sequential_ones_in_case_order() {
        let p = zero_damped_b();
        let mut cases: Vec<Case<Triangle>> = [0.02, 0.1, 0.18]
            .iter()
            .map(|&rise| {
                Case::new(
                    format!("rise={rise}"),
                    p.clone(),
                    Scenario::default(),
                    Triangle::new(20.0, rise, 0.2),
                )
            })
            .collect();
        cases[1] = cases[1].clone().with_series(0.01);
        // A case that cannot run must not stop the others.
        let mut bad = cases[0].clone().with_series(-1.0);
        bad.label = "bad".into();
        cases.push(bad);
        let opts = RunOptions {
            t_end_s: 0.12,
            ..RunOptions::default()
        };
        let seen = std::sync::Mutex::new(Vec::new());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let par = pool.install(|| {
            run_parallel(&cases, &opts, &|pr: &Progress<'_>| {
                seen.lock()
                    .unwrap()
                    .push((pr.done, pr.total, pr.label.to_string(), pr.ok));
            })
        });
        assert_eq!(par.len(), 4);
        for (c, r) in cases.iter().zip(&par).take(3) {
            let seq = run_case(c, &opts).unwrap();
            let r = r.as_ref().unwrap();
            assert_eq!(r.label, c.label);
            assert_eq!(r.peaks, seq.peaks);
            assert_eq!(r.stats, seq.stats);
        }
        assert!(matches!(par[3], Err(ModelError::InvalidScenario(_))));
        // Series only where asked for: 0.12 s at 0.01 s is 13 samples.
        assert!(par[0].as_ref().unwrap().series.is_empty());
        let series = &par[1].as_ref().unwrap().series;
        assert_eq!(series.len(), 13);
        assert!((series[12].t_s - 0.12).abs() < 1e-12);
        assert!((series[5].pulse_g - 10.0).abs() < 1e-9);
        let belt_max = series
            .iter()
            .map(|s| s.get("belt_load").unwrap())
            .fold(0.0, f64::max);
        let peak = par[1]
            .as_ref()
            .unwrap()
            .peaks
            .get("belt_load")
            .unwrap()
            .value;
        assert!(belt_max <= peak + 1e-9 && belt_max > 0.5 * peak);
        let mut seen = seen.into_inner().unwrap();
        seen.sort();
        let done: Vec<usize> = seen.iter().map(|s| s.0).collect();
        assert_eq!(done, vec![1, 2, 3, 4]);
        assert!(seen.iter().all(|s| s.1 == 4));
        assert_eq!(seen.iter().filter(|s| !s.3).count(), 1);
        assert!(seen.iter().any(|s| s.2 == "bad" && !s.3));
    }
}
