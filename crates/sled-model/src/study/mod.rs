//! The curve groups of Chapter 2 (Figures 18–123) as data: for each of the
//! report's thirteen groups its data sheet, the runs it needs, its figures,
//! and the report's written observations, each observation with one or more
//! checks that are computed from the runs and state their criterion.
//!
//! Pure, like the rest of the crate: no pulses, no files, no threads. A run
//! names its pulse by catalog id (`"fig17:3"`); the caller resolves the id,
//! runs every [`unique_runs`] entry (with [`crate::sweep`]), and hands the
//! outputs back as [`Results`] keyed by [`RunSpec::key`]. [`evaluate`] then
//! checks the observations and [`curves`] gives each figure's lines. Runs
//! shared by several groups (Figures 43–50 and 51–58 are the same 25 runs
//! plotted two ways) are run once.
//!
//! The criteria are this project's readings of the report's words ("about",
//! "virtually independent", "significantly", …); [`VOCABULARY`] lists them
//! with their numbers, and `docs/validation.md` repeats them. Nothing here
//! is fitted to the report: a check fails when our numbers say so.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};

use crate::error::ModelError;
use crate::output::{DesignVariables, Peaks};
use crate::params::{Harness, LoadLimiter, Scenario, SeatParams};
use crate::sweep::DesignSample;
pub use crate::table2::Column;

/// The report's asterisk on a data sheet, "seat damping coefficients are
/// zero in computer program": the leg dampers CAY2F and CAY2R (the values
/// column C prints). CAX2, the horizontal limiter's damping, is kept.
pub const ZERO_DAMPING_CODES: [&str; 2] = ["CAY2F", "CAY2R"];

/// The five load-limiter settings of Chapter 2: 15, 20, 25, 30 and 35 G of
/// the 226.4-lb passenger plus seat (lb).
pub const SETTINGS_LBF: [f64; 5] = [3396.0, 4528.0, 5660.0, 6792.0, 7924.0];

/// Indices of the design variables in [`crate::DesignVariables::NAMES`].
pub mod var {
    /// Seat displacement (in).
    pub const SEAT: usize = 0;
    /// Seat-belt load (lb).
    pub const BELT: usize = 1;
    /// Front-leg vertical reaction (lb).
    pub const FRONT: usize = 2;
    /// Rear-leg vertical reaction (lb).
    pub const REAR: usize = 3;
    /// Horizontal seat reaction (lb).
    pub const HORIZ: usize = 4;
    /// Pelvic displacement relative to the seat (in).
    pub const PELVIS_X: usize = 5;
    /// Longitudinal pelvic deceleration (G).
    pub const PELVIS_G: usize = 6;
    /// Head velocity (in/s).
    pub const HEAD: usize = 7;
    /// Shoulder-harness load (lb).
    pub const HARNESS: usize = 8;
    /// Belt stretch (in).
    pub const STRETCH: usize = 9;
    /// The eight of Chapter 2, in the report's order of presentation.
    pub const EIGHT: [usize; 8] = [SEAT, BELT, FRONT, REAR, HORIZ, PELVIS_X, PELVIS_G, HEAD];
}

// ------------------------------------------------------------- vocabulary

/// "About X", "approximately X", "only about X", "nearly double": within
/// ±15 % of X.
pub const ABOUT: f64 = 0.15;
/// "About P percent (as much, greater)": the ratio within ±10 percentage points of P.
pub const ABOUT_POINTS: f64 = 0.10;
/// "About the same (as)": within ±15 % of the reference.
pub const SAME: f64 = 0.15;
/// "Virtually / essentially the same, independent, unaffected": within
/// ±10 % of the reference, or a spread (max − min)/max ≤ 10 %.
pub const VIRTUALLY: f64 = 0.10;
/// "Little / not much / not greatly affected", "little effect": spread ≤ 20 %.
pub const LITTLE: f64 = 0.20;
/// "Strong function of": changes by ≥ 30 % over the range (lowest vs
/// highest setting); "not a very strong function": spread < 30 %.
pub const STRONG: f64 = 0.30;
/// "Significantly larger / less / lowered / reduced", "marked effect": by ≥ 20 %.
pub const SIGNIFICANT: f64 = 0.20;
/// "Slightly greater": greater, by less than 10 %.
pub const SLIGHTLY: f64 = 0.10;
/// "On the order of n times": within ±25 % of n.
pub const ORDER_OF: f64 = 0.25;
/// "Generally increases (with)": Spearman rank correlation ≥ 0.8.
pub const GENERALLY_RHO: f64 = 0.8;
/// "Relatively low": at most half the reference.
pub const RELATIVELY_LOW: f64 = 0.5;

/// One reading of the report's words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Term {
    /// The words.
    pub words: &'static str,
    /// What they are taken to mean numerically.
    pub criterion: &'static str,
}

/// Every reading the checks use, for the atlas and `docs/validation.md`.
pub const VOCABULARY: &[Term] = &[
    Term {
        words: "about X, approximately X, only about X, nearly X",
        criterion: "within ±15 % of X",
    },
    Term {
        words: "about P percent (as much as / greater than)",
        criterion: "the ratio within ±10 percentage points of P",
    },
    Term {
        words: "about the same",
        criterion: "within ±15 % of the reference run",
    },
    Term {
        words: "virtually / essentially the same, independent, unaffected",
        criterion: "within ±10 % of the reference, or a spread (max − min)/max ≤ 10 % over the runs compared",
    },
    Term {
        words: "little / not much / not greatly affected, little effect",
        criterion: "spread (max − min)/max ≤ 20 %",
    },
    Term {
        words: "strong function of; not a very strong function of",
        criterion: "changes by ≥ 30 % between the ends of the range; spread < 30 %",
    },
    Term {
        words: "significantly larger / less / lowered / reduced; marked effect",
        criterion: "by ≥ 20 % (ratio ≥ 1.2 or ≤ 0.8)",
    },
    Term {
        words: "slightly greater",
        criterion: "greater, by less than 10 %",
    },
    Term {
        words: "on the order of n times",
        criterion: "within ±25 % of n",
    },
    Term {
        words: "generally increases with",
        criterion: "Spearman rank correlation ≥ 0.8 (with three points: rises at each step)",
    },
    Term {
        words: "increases, greater, earlier, later, somewhat increased",
        criterion: "strictly, by any amount",
    },
    Term {
        words: "relatively low",
        criterion: "at most half of the reference",
    },
    Term {
        words: "maximum on a primary / secondary peak",
        criterion: "secondary: before the time of the maximum, the curve has an earlier hump of at least half the maximum followed by a fall of at least a quarter of the maximum; primary otherwise",
    },
];

// ------------------------------------------------------------- runs

/// One run a group needs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Catalog id of the pulse, e.g. `"fig17:3"`.
    pub pulse: &'static str,
    /// Table II column.
    pub column: Column,
    /// Load-limiter setting (lb).
    pub load_limiter_lbf: f64,
    /// Belt slack (in).
    pub belt_slack_in: f64,
    /// Ratio of vertical to horizontal acceleration.
    pub quo: f64,
    /// Shoulder harness worn (no harness slack).
    pub harness: bool,
    /// The data sheet's asterisk: [`ZERO_DAMPING_CODES`] set to zero.
    pub zero_damping: bool,
}

impl RunSpec {
    /// The run's identity: equal keys are the same run.
    pub fn key(&self) -> String {
        format!(
            "{} col={:?} RA={:.3}lbf SB={}in QUO={} harness={} zero_damping={}",
            self.pulse,
            self.column,
            self.load_limiter_lbf,
            self.belt_slack_in,
            self.quo,
            self.harness,
            self.zero_damping
        )
    }

    /// The scenario: the load limiter, slack, QUO and harness of the run,
    /// the report's seat routine.
    pub fn scenario(&self) -> Scenario {
        Scenario {
            load_limiter: LoadLimiter::Lbf(self.load_limiter_lbf),
            belt_slack_in: self.belt_slack_in,
            harness: self.harness.then_some(Harness { slack_in: 0.0 }),
            quo: self.quo,
            ..Scenario::default()
        }
    }

    /// Applies the asterisk (zero seat damping) to the column's parameters.
    pub fn apply(&self, params: &mut SeatParams) -> Result<(), ModelError> {
        if self.zero_damping {
            for c in ZERO_DAMPING_CODES {
                params.set_code(c, 0.0)?;
            }
        }
        Ok(())
    }
}

/// A run of a group, with its label in the group's legend.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupRun {
    /// Legend text, e.g. `"Pulse 18*"`.
    pub label: String,
    /// The run.
    pub spec: RunSpec,
    /// Whether the group needs its time histories.
    pub series: bool,
    /// Whether it appears in the figures (false: run for a check only).
    pub plotted: bool,
}

/// What a run produced, as the caller hands it back.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// Maxima of the design variables.
    pub peaks: Peaks,
    /// Set when the front legs collapsed.
    pub seat_failed_s: Option<f64>,
    /// Design variables over time (empty unless asked for).
    pub series: Vec<DesignSample>,
    /// The pulse's rise time (s): the x axis of Figures 51–58.
    pub pulse_rise_s: f64,
    /// The pulse's peak (G).
    pub pulse_peak_g: f64,
}

/// Outputs by [`RunSpec::key`].
pub type Results = BTreeMap<String, RunOutput>;

// ------------------------------------------------------------- figures

/// What a figure's x axis is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum XQuantity {
    /// Time (s).
    Time,
    /// Load-limiter setting (lb).
    LoadLimiter,
    /// Rise time of the pulse (s).
    RiseTime,
}

/// How a figure is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Plot {
    /// The variable against time, one line per run.
    Time {
        /// Indices into the group's runs.
        runs: Vec<usize>,
    },
    /// Maxima of the variable against a quantity, one line per family.
    Maxima {
        /// The x axis.
        x: XQuantity,
        /// (legend, runs in x order).
        families: Vec<(String, Vec<usize>)>,
    },
}

/// One of the report's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Figure number.
    pub number: u32,
    /// The report's caption (with our note of what a figure shows where the
    /// OCR does not say, e.g. the setting of each of Figures 18–20).
    pub caption: String,
    /// Index into [`crate::DesignVariables::NAMES`].
    pub variable: usize,
    /// How it is drawn.
    pub plot: Plot,
}

impl Figure {
    /// The x axis.
    pub fn x(&self) -> XQuantity {
        match &self.plot {
            Plot::Time { .. } => XQuantity::Time,
            Plot::Maxima { x, .. } => *x,
        }
    }
}

/// One line of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend.
    pub label: String,
    /// (x, y).
    pub points: Vec<(f64, f64)>,
}

// ------------------------------------------------------------- observations

/// A check's verdict and our numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Whether our numbers bear the observation out.
    pub pass: bool,
    /// Our numbers, e.g. `"29.2 → 22.1 G"`.
    pub ours: String,
}

type Eval = Box<dyn Fn(&View<'_>) -> Option<Outcome> + Send + Sync>;

/// One computed check of an observation.
pub struct Check {
    /// What is computed and the threshold, in words.
    pub criterion: String,
    eval: Eval,
}

impl std::fmt::Debug for Check {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Check")
            .field("criterion", &self.criterion)
            .finish_non_exhaustive()
    }
}

impl Check {
    fn new(
        criterion: impl Into<String>,
        eval: impl Fn(&View<'_>) -> Option<Outcome> + Send + Sync + 'static,
    ) -> Check {
        Check {
            criterion: criterion.into(),
            eval: Box::new(eval),
        }
    }
}

/// One of the report's numbered observations on a group.
#[derive(Debug)]
pub struct Observation {
    /// Its number in the report's list.
    pub number: u8,
    /// The report's words.
    pub text: &'static str,
    /// What is checked.
    pub checks: Vec<Check>,
}

/// A data-sheet line: (field, value as the report prints it).
pub type SheetRow = (&'static str, String);

/// One of the thirteen curve groups.
#[derive(Debug)]
pub struct Group {
    /// Id, e.g. `"fig115-123"`.
    pub id: &'static str,
    /// First and last figure.
    pub figures_range: (u32, u32),
    /// The report's title of the group.
    pub title: &'static str,
    /// The common data sheet preceding the curves, as printed.
    pub data_sheet: Vec<SheetRow>,
    /// How this project reads the sheet where it is silent or damaged.
    pub notes: Vec<String>,
    /// The runs.
    pub runs: Vec<GroupRun>,
    /// The figures.
    pub figures: Vec<Figure>,
    /// The report's observations with their checks.
    pub observations: Vec<Observation>,
}

/// What a check sees: the group's runs and their outputs. Every access is
/// recorded, so a test can show that each check reads the runs.
pub struct View<'a> {
    group: &'a Group,
    results: &'a Results,
    used: RefCell<BTreeSet<usize>>,
}

impl std::fmt::Debug for View<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("View")
            .field("group", &self.group.id)
            .finish_non_exhaustive()
    }
}

impl<'a> View<'a> {
    /// A view of `group` over `results`.
    pub fn new(group: &'a Group, results: &'a Results) -> View<'a> {
        View {
            group,
            results,
            used: RefCell::new(BTreeSet::new()),
        }
    }

    /// The output of run `i`, if it ran.
    pub fn output(&self, i: usize) -> Option<&'a RunOutput> {
        self.used.borrow_mut().insert(i);
        let run = self.group.runs.get(i)?;
        self.results.get(&run.spec.key())
    }

    /// The signed maximum of variable `v` in run `i`.
    pub fn peak(&self, i: usize, v: usize) -> Option<f64> {
        self.output(i).map(|o| o.peaks.design[v].value)
    }

    /// Its magnitude.
    pub fn mag(&self, i: usize, v: usize) -> Option<f64> {
        self.peak(i, v).map(f64::abs)
    }

    /// When it occurred (s).
    pub fn t(&self, i: usize, v: usize) -> Option<f64> {
        self.output(i).map(|o| o.peaks.design[v].t_s)
    }

    /// Run `i`'s time histories (None if not recorded).
    pub fn series(&self, i: usize) -> Option<&'a [DesignSample]> {
        self.output(i)
            .map(|o| o.series.as_slice())
            .filter(|s| !s.is_empty())
    }

    /// The pulse's rise time in run `i` (s).
    pub fn rise(&self, i: usize) -> Option<f64> {
        self.output(i).map(|o| o.pulse_rise_s)
    }

    /// The pulse's peak in run `i` (G).
    pub fn pulse_peak(&self, i: usize) -> Option<f64> {
        self.output(i).map(|o| o.pulse_peak_g)
    }

    /// Run `i`'s legend label.
    pub fn label(&self, i: usize) -> &'a str {
        self.group.runs.get(i).map_or("?", |r| r.label.as_str())
    }

    /// Runs read so far.
    pub fn used(&self) -> BTreeSet<usize> {
        self.used.borrow().clone()
    }
}

/// One check's result.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckResult {
    /// The criterion.
    pub criterion: String,
    /// `None` when a run it needs did not produce a result.
    pub outcome: Option<Outcome>,
    /// The group's runs the check read.
    pub runs_read: BTreeSet<usize>,
}

/// One observation's results.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationResult {
    /// Its number.
    pub number: u8,
    /// The report's words.
    pub text: &'static str,
    /// Each check.
    pub checks: Vec<CheckResult>,
}

impl ObservationResult {
    /// `Some(true)` when every check passes, `Some(false)` when one fails,
    /// `None` when one could not be evaluated and none failed.
    pub fn verdict(&self) -> Option<bool> {
        if self
            .checks
            .iter()
            .any(|c| c.outcome.as_ref().is_some_and(|o| !o.pass))
        {
            Some(false)
        } else if self.checks.iter().all(|c| c.outcome.is_some()) {
            Some(true)
        } else {
            None
        }
    }
}

/// Checks every observation of `group` against `results`.
pub fn evaluate(group: &Group, results: &Results) -> Vec<ObservationResult> {
    group
        .observations
        .iter()
        .map(|o| ObservationResult {
            number: o.number,
            text: o.text,
            checks: o
                .checks
                .iter()
                .map(|c| {
                    let view = View::new(group, results);
                    let outcome = (c.eval)(&view);
                    CheckResult {
                        criterion: c.criterion.clone(),
                        outcome,
                        runs_read: view.used(),
                    }
                })
                .collect(),
        })
        .collect()
}

/// The lines of a figure from the results (runs without output are left out).
pub fn curves(group: &Group, fig: &Figure, results: &Results) -> Vec<Curve> {
    let view = View::new(group, results);
    match &fig.plot {
        Plot::Time { runs } => runs
            .iter()
            .filter_map(|&i| {
                let s = view.series(i)?;
                Some(Curve {
                    label: view.label(i).to_string(),
                    points: s.iter().map(|d| (d.t_s, d.values[fig.variable])).collect(),
                })
            })
            .collect(),
        Plot::Maxima { x, families } => families
            .iter()
            .map(|(label, runs)| Curve {
                label: label.clone(),
                points: runs
                    .iter()
                    .filter_map(|&i| {
                        let xv = match x {
                            XQuantity::LoadLimiter => group.runs[i].spec.load_limiter_lbf,
                            XQuantity::RiseTime => view.rise(i)?,
                            XQuantity::Time => return None,
                        };
                        Some((xv, view.peak(i, fig.variable)?))
                    })
                    .collect(),
            })
            .filter(|c| !c.points.is_empty())
            .collect(),
    }
}

/// Every distinct run of `groups`, with whether any group needs its series.
pub fn unique_runs<'a>(groups: impl IntoIterator<Item = &'a Group>) -> Vec<(RunSpec, bool)> {
    let mut out: Vec<(RunSpec, bool)> = Vec::new();
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for g in groups {
        for r in &g.runs {
            let k = r.spec.key();
            match index.get(&k) {
                Some(&i) => out[i].1 |= r.series,
                None => {
                    index.insert(k, out.len());
                    out.push((r.spec.clone(), r.series));
                }
            }
        }
    }
    out
}

// ------------------------------------------------------------- the groups

mod build;
mod maxima;
mod restraint;
mod time;
mod variations;

use maxima::*;
use restraint::*;
use time::*;
use variations::*;

/// Every curve group of Chapter 2, Figures 18–123, in the report's order.
pub fn chapter2() -> Vec<Group> {
    vec![
        triangular_time(),
        trapezoid_time(),
        sinusoid_time(),
        load_limiter_maxima(),
        rise_time_maxima(),
        peak_values(),
        spikes(),
        repeated_peaks(),
        quo(),
        passenger_weight(),
        slack_maxima(),
        slack_time(),
        harness(),
    ]
}

#[cfg(test)]
mod tests;
