//! Chapter 2 parameter studies (`sledctl sweep`): the maxima of the design
//! variables over a grid of pulses, seats, load-limiter settings, belt
//! slack, QUO and any Table II code.
//!
//! A [`SweepRequest`] (typed: the Python bindings build one directly;
//! [`SweepRequest::from_text`] reads the command line's comma lists and the
//! report's figure groups) becomes a [`Plan`] — the case list, load limiter
//! innermost — with [`plan`]; [`crate::run::run_cases`] runs it; [`SweepDoc`]
//! holds one typed row per case, written as CSV with [`SweepDoc::csv`] and
//! drawn with [`plot_curves`].

use serde::Serialize;
use sled_model::sweep::{Case, CaseResult};
use sled_model::{DesignVariables, Harness, ModelError, Scenario, SeatLaw, SeatParams};
use sled_pulse::{Catalog, Pulse};
use sled_report::plot::{LineChart, Series};

use crate::error::{Context, Result, StudyError};
use crate::input::{self, CodeValue, ShapePulse, ZERO_DAMPING};
use crate::run::{BASELINE_WHAT, Ran};
use crate::sim::PeaksOut;

/// What the plots put on their x axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum XAxis {
    /// The load-limiter setting, lb.
    LoadLimiter,
    /// The pulse's rise time, s.
    RiseTime,
    /// Belt slack, in.
    Slack,
    /// QUO.
    Quo,
    /// The varied Table II code.
    Vary,
}

impl XAxis {
    /// The names, as `sledctl sweep --x` spells them.
    pub const NAMES: [(&'static str, XAxis); 5] = [
        ("load-limiter", XAxis::LoadLimiter),
        ("rise-time", XAxis::RiseTime),
        ("slack", XAxis::Slack),
        ("quo", XAxis::Quo),
        ("vary", XAxis::Vary),
    ];
}

/// One of the report's figure groups that a sweep knows.
#[derive(Debug)]
pub struct Study {
    /// Its id (`fig43-50`).
    pub id: &'static str,
    /// Its title.
    pub title: &'static str,
    /// First and last figure.
    pub figures: (u32, u32),
    /// Pulses, as on the command line.
    pub pulses: &'static str,
    /// Seats, as on the command line.
    pub seat: &'static str,
    /// Load-limiter settings, as on the command line.
    pub load_limiter: &'static str,
    /// Belt slack values, as on the command line.
    pub slack: &'static str,
    /// The report's x axis.
    pub x: XAxis,
}

/// The five settings of Chapter 2: 15, 20, 25, 30, 35 G of passenger plus
/// seat (226.4 lb): 3396, 4528, 5660, 6792, 7924 lb.
const FIVE_SETTINGS: &str = "15g,20g,25g,30g,35g";

/// The maxima groups of Chapter 2.
pub const STUDIES: [Study; 3] = [
    Study {
        id: "fig43-50",
        title: "Effects of changing the load-limiter setting (Figures 43-50)",
        figures: (43, 50),
        pulses: "fig17:1..5",
        seat: "A",
        load_limiter: FIVE_SETTINGS,
        slack: "0in",
        x: XAxis::LoadLimiter,
    },
    Study {
        id: "fig51-58",
        title: "Effects of rise time in triangular crash pulses (Figures 51-58)",
        figures: (51, 58),
        pulses: "fig17:1..5",
        seat: "A",
        load_limiter: FIVE_SETTINGS,
        slack: "0in",
        x: XAxis::RiseTime,
    },
    Study {
        id: "fig99-106",
        title: "Effects of slack in the seat belt (Figures 99-106)",
        figures: (99, 106),
        pulses: "fig17:1",
        seat: "A",
        load_limiter: FIVE_SETTINGS,
        slack: "0in,2in,5in",
        x: XAxis::LoadLimiter,
    },
];

/// A figure group by id or any of its figure numbers (`fig43`, `51`).
pub fn find_study(name: &str) -> Result<&'static Study> {
    let t = name.trim().to_ascii_lowercase();
    let t = t.strip_prefix("fig").unwrap_or(&t);
    let first: Option<u32> = t.split('-').next().and_then(|n| n.parse().ok());
    if let Some(n) = first
        && let Some(s) = STUDIES
            .iter()
            .find(|s| (s.figures.0..=s.figures.1).contains(&n))
    {
        return Ok(s);
    }
    let known: Vec<String> = STUDIES
        .iter()
        .map(|s| format!("fig{} ({})", s.figures.0, s.title))
        .collect();
    Err(StudyError::Invalid(format!(
        "--study `{name}`: not a maxima study of the report; known: {} (the time-history groups are in `sledctl study chapter2`)",
        known.join("; ")
    )))
}

/// Comma-separated items; `prefix:N..M` expands to `prefix:N`, …, `prefix:M`.
pub fn pulse_list(text: &str) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        if let Some((prefix, range)) = item.rsplit_once(':')
            && let Some((a, b)) = range.split_once("..")
        {
            let (a, b): (u32, u32) = match (a.parse(), b.parse()) {
                (Ok(a), Ok(b)) if a <= b => (a, b),
                _ => {
                    return Err(StudyError::Invalid(format!(
                        "--pulses `{item}`: a range is `fig17:1..5` (first ≤ last)"
                    )));
                }
            };
            out.extend((a..=b).map(|n| format!("{prefix}:{n}")));
        } else {
            out.push(item.to_string());
        }
    }
    if out.is_empty() {
        return Err(StudyError::Invalid("--pulses is empty".into()));
    }
    Ok(out)
}

/// A comma list, each item read by `parse`; `arg` names it in errors.
pub fn list<T>(
    arg: &str,
    text: &str,
    parse: impl Fn(&str) -> std::result::Result<T, String>,
) -> Result<Vec<T>> {
    let items: Vec<&str> = text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if items.is_empty() {
        return Err(StudyError::Invalid(format!("{arg} is empty")));
    }
    items
        .iter()
        .map(|i| parse(i).map_err(|e| input::item_error(arg, i, e)))
        .collect()
}

/// A Table II code over a range of values.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The code.
    pub code: &'static str,
    /// Its values, in its Table II unit.
    pub values: Vec<f64>,
}

/// `CODE=START:STOP:STEPS` → the code and its values (both ends included).
pub fn vary_arg(text: &str) -> Result<Vary> {
    let fail = |why: String| StudyError::Invalid(format!("--vary `{text}`: {why}"));
    let (code, range) = text
        .split_once('=')
        .ok_or_else(|| fail("expected CODE=START:STOP:STEPS, e.g. RB=6000lbf:10000lbf:5".into()))?;
    let spec = input::code_spec(code.trim()).map_err(fail)?;
    let parts: Vec<&str> = range.split(':').collect();
    let [a, b, n] = parts.as_slice() else {
        return Err(fail("expected START:STOP:STEPS".into()));
    };
    let a = input::code_value(spec, a).map_err(fail)?;
    let b = input::code_value(spec, b).map_err(fail)?;
    let n: usize = n
        .trim()
        .parse()
        .ok()
        .filter(|n| *n >= 2)
        .ok_or_else(|| fail(format!("STEPS must be a whole number ≥ 2, got `{n}`")))?;
    let values = (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect();
    Ok(Vary {
        code: spec.code,
        values,
    })
}

// ---------------------------------------------------------------- the request

/// A sweep as typed: every axis with its values.
#[derive(Debug, Clone)]
pub struct SweepRequest {
    /// The figure group it reproduces, if any (names the plots).
    pub study: Option<&'static Study>,
    /// Pulses: catalog ids or files.
    pub pulses: Vec<String>,
    /// Seat presets: `A`, `B`, `C` or preset files.
    pub seats: Vec<String>,
    /// Load-limiter settings.
    pub load_limiters: Vec<sled_config::LoadLimiter>,
    /// Belt slack values, in.
    pub slacks_in: Vec<f64>,
    /// Ratios of vertical to horizontal acceleration.
    pub quos: Vec<f64>,
    /// A Table II code over a range.
    pub vary: Option<Vary>,
    /// Overrides in every case.
    pub set: Vec<CodeValue>,
    /// The report's asterisk: CAY2F = CAY2R = 0.
    pub zero_damping: bool,
    /// The shoulder harness, if worn.
    pub harness: Option<Harness>,
    /// Seat routine.
    pub seat_law: SeatLaw,
    /// The plots' x axis (default: from the study, or the first axis with
    /// more than one value).
    pub x: Option<XAxis>,
}

/// A sweep as written on the command line: comma lists with units, each
/// `None` taken from the figure group or the default.
#[derive(Debug, Clone, Default)]
pub struct SweepText {
    /// A figure group (`fig43`).
    pub study: Option<String>,
    /// Pulses (`fig17:1..5,my.csv`); default `fig17:3`.
    pub pulses: Option<String>,
    /// Seats (`A,B`); default `B`.
    pub seat: Option<String>,
    /// Settings (`15g,25g`, `3396lbf`); default `25g`.
    pub load_limiter: Option<String>,
    /// Belt slack (`0in,2in`); default `0in`.
    pub slack: Option<String>,
    /// QUO values; default `0.2`.
    pub quo: Option<String>,
    /// `CODE=START:STOP:STEPS`.
    pub vary: Option<String>,
    /// Overrides in every case.
    pub set: Vec<CodeValue>,
    /// The report's asterisk.
    pub zero_damping: bool,
    /// Wear the harness.
    pub harness: bool,
    /// Harness slack, in (implies the harness).
    pub harness_slack_in: Option<f64>,
    /// Seat routine.
    pub seat_law: SeatLaw,
    /// The plots' x axis.
    pub x: Option<XAxis>,
}

impl SweepRequest {
    /// Reads the command line's lists, the figure group's grid filling in
    /// what is not given.
    pub fn from_text(t: &SweepText) -> Result<SweepRequest> {
        let study = t.study.as_deref().map(find_study).transpose()?;
        let pick = |given: &Option<String>, of: fn(&Study) -> &'static str, default: &str| {
            given
                .clone()
                .or_else(|| study.map(|s| of(s).to_string()))
                .unwrap_or_else(|| default.into())
        };
        let pulses = pulse_list(&pick(&t.pulses, |s| s.pulses, "fig17:3"))?;
        let seats = pick(&t.seat, |s| s.seat, "B")
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect();
        let vary = t.vary.as_deref().map(vary_arg).transpose()?;
        let ll_text = pick(&t.load_limiter, |s| s.load_limiter, "25g");
        let slack_text = pick(&t.slack, |s| s.slack, "0in");
        let quo_text = t.quo.clone().unwrap_or_else(|| "0.2".into());
        Ok(SweepRequest {
            study,
            pulses,
            seats,
            load_limiters: list("--load-limiter", &ll_text, input::load_limiter_arg)?,
            slacks_in: list("--slack", &slack_text, input::length_in_arg)?,
            quos: list("--quo", &quo_text, |t| {
                t.parse::<f64>()
                    .ok()
                    .filter(|q| q.is_finite())
                    .ok_or_else(|| "not a number".to_string())
            })?,
            vary,
            set: t.set.clone(),
            zero_damping: t.zero_damping,
            harness: (t.harness || t.harness_slack_in.is_some()).then(|| Harness {
                slack_in: t.harness_slack_in.unwrap_or(0.0),
            }),
            seat_law: t.seat_law,
            x: t.x.or(study.map(|s| s.x)),
        })
    }
}

// ---------------------------------------------------------------- the plan

/// The grid, each axis with its values resolved.
#[derive(Debug)]
pub struct Grid {
    /// Seat names and parameters (after the asterisk and overrides).
    pub seats: Vec<(String, SeatParams)>,
    /// The pulses.
    pub pulses: Vec<Pulse>,
    /// Load-limiter settings.
    pub load_limiters: Vec<sled_model::LoadLimiter>,
    /// Belt slack, in.
    pub slacks: Vec<f64>,
    /// QUO.
    pub quos: Vec<f64>,
    /// The varied code, its unit and values.
    pub vary: Option<(&'static str, &'static str, Vec<f64>)>,
}

/// Where a case sits in the grid.
#[derive(Debug, Clone, Copy)]
pub struct At {
    /// Index into [`Grid::seats`].
    pub seat: usize,
    /// Index into [`Grid::pulses`].
    pub pulse: usize,
    /// Index into the varied values (0 without one).
    pub vary: usize,
}

/// A sweep ready to run.
#[derive(Debug)]
pub struct Plan {
    /// The figure group, if any.
    pub study: Option<&'static Study>,
    /// The grid.
    pub grid: Grid,
    /// The cases, load limiter innermost (the report's x axis).
    pub cases: Vec<Case<ShapePulse>>,
    /// Where each case sits.
    pub at: Vec<At>,
    /// The plots' x axis.
    pub x: XAxis,
}

/// The case list of `req`: resolves pulses and seats, applies the
/// overrides and checks every case's scenario.
pub fn plan(req: &SweepRequest, catalog: &Catalog) -> Result<Plan> {
    let pulses = req
        .pulses
        .iter()
        .map(|id| input::pulse(id, catalog).with_context(|| format!("--pulses `{id}`")))
        .collect::<Result<Vec<Pulse>>>()?;
    let mut seats = Vec::new();
    for name in &req.seats {
        let preset = input::seat_preset(name)?;
        let mut params = input::seat_params(&preset)?;
        if req.zero_damping {
            input::zero_codes(&mut params, &ZERO_DAMPING)?;
        }
        input::apply_overrides(&mut params, &req.set)?;
        seats.push((preset.name.clone(), params));
    }
    if seats.is_empty() {
        return Err(StudyError::Invalid("--seat is empty".into()));
    }
    let grid = Grid {
        seats,
        pulses,
        load_limiters: req.load_limiters.iter().map(|l| l.model()).collect(),
        slacks: req.slacks_in.clone(),
        quos: req.quos.clone(),
        vary: req.vary.as_ref().map(|v| {
            let unit = sled_model::table2::spec(v.code).map_or("", |s| s.unit);
            (v.code, unit, v.values.clone())
        }),
    };

    let n_vary = grid.vary.as_ref().map_or(1, |v| v.2.len());
    let mut cases = Vec::new();
    let mut at = Vec::new();
    for (si, (sname, params)) in grid.seats.iter().enumerate() {
        for (pi, pulse) in grid.pulses.iter().enumerate() {
            let shape = ShapePulse::new(&pulse.shape);
            for vi in 0..n_vary {
                let mut params = params.clone();
                let mut vlabel = String::new();
                if let Some((code, unit, values)) = &grid.vary {
                    params
                        .set_code(code, values[vi])
                        .with_context(|| format!("--vary {code}={}", values[vi]))?;
                    vlabel = format!(" {code}={} {unit}", values[vi]);
                }
                params.validate().with_context(|| format!("seat {sname}"))?;
                for &slack in &grid.slacks {
                    for &quo in &grid.quos {
                        for &ll in &grid.load_limiters {
                            let scenario = Scenario {
                                load_limiter: ll,
                                belt_slack_in: slack,
                                harness: req.harness,
                                quo,
                                seat_law: req.seat_law,
                            };
                            scenario
                                .validate(&params)
                                .with_context(|| format!("seat {sname}"))?;
                            let label = format!(
                                "{} seat {sname} {:.0} lbf slack {slack} in QUO {quo}{vlabel}",
                                pulse.id,
                                ll.lbf(&params)
                            );
                            cases.push(Case::new(label, params.clone(), scenario, shape.clone()));
                            at.push(At {
                                seat: si,
                                pulse: pi,
                                vary: vi,
                            });
                        }
                    }
                }
            }
        }
    }
    let x = req.x.unwrap_or(if grid.vary.is_some() {
        XAxis::Vary
    } else if grid.load_limiters.len() > 1 {
        XAxis::LoadLimiter
    } else if grid.slacks.len() > 1 {
        XAxis::Slack
    } else if grid.quos.len() > 1 {
        XAxis::Quo
    } else if grid.pulses.len() > 1 {
        XAxis::RiseTime
    } else {
        XAxis::LoadLimiter
    });
    if x == XAxis::Vary && grid.vary.is_none() {
        return Err(StudyError::Invalid(
            "--x vary needs --vary CODE=START:STOP:STEPS".into(),
        ));
    }
    Ok(Plan {
        study: req.study,
        grid,
        cases,
        at,
        x,
    })
}

// ---------------------------------------------------------------- rows

/// The varied code of a row.
#[derive(Debug, Clone, Serialize)]
pub struct VaryOut {
    pub code: &'static str,
    pub value: f64,
    pub unit: &'static str,
}

/// One case and its maxima (or why it failed).
#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    pub label: String,
    pub seat: String,
    pub pulse: String,
    pub rise_time_s: f64,
    pub load_limiter_lbf: f64,
    pub load_limiter_g: f64,
    pub belt_slack_in: f64,
    pub quo: f64,
    pub harness: bool,
    pub vary: Option<VaryOut>,
    pub peaks: Option<PeaksOut>,
    pub seat_failed_s: Option<f64>,
    pub steps: Option<u64>,
    pub error: Option<String>,
}

/// The baseline beside a sweep.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BaselineOut {
    pub what: &'static str,
    pub runs: usize,
    pub median_s: f64,
    /// Sweep wall time / baseline median.
    pub sweep_ratio: f64,
}

/// `sledctl sweep --json` (and `sweep.json`).
#[derive(Debug, Serialize)]
pub struct SweepDoc {
    pub study: Option<&'static str>,
    pub x: XAxis,
    pub threads: usize,
    pub cases_run: usize,
    pub cases_failed: usize,
    pub wall_time_s: f64,
    pub per_case_mean_s: f64,
    pub baseline: Option<BaselineOut>,
    pub cases: Vec<SweepRow>,
}

/// One row per case of `plan`, from its results (in case order).
pub fn rows(plan: &Plan, results: &[Result<CaseResult, ModelError>]) -> Vec<SweepRow> {
    results
        .iter()
        .enumerate()
        .map(|(i, r)| row(plan, i, r))
        .collect()
}

/// The row of case `i` of `plan` from its result: what [`rows`] makes of
/// each case, for a caller that ran only some of the cases (the Python
/// package's batches on a cluster).
///
/// # Panics
/// If `i` is not a case of `plan`.
pub fn row(plan: &Plan, i: usize, r: &Result<CaseResult, ModelError>) -> SweepRow {
    let grid = &plan.grid;
    let (c, a) = (&plan.cases[i], &plan.at[i]);
    let (sname, params) = &grid.seats[a.seat];
    let (ll, ll_g) = crate::sim::load_limiter_lbf_g(&c.scenario.load_limiter, params);
    let pulse = &grid.pulses[a.pulse];
    SweepRow {
        label: c.label.clone(),
        seat: sname.clone(),
        pulse: pulse.id.clone(),
        rise_time_s: pulse.shape.rise_time_s(),
        load_limiter_lbf: ll,
        load_limiter_g: ll_g,
        belt_slack_in: c.scenario.belt_slack_in,
        quo: c.scenario.quo,
        harness: c.scenario.harness.is_some(),
        vary: grid.vary.as_ref().map(|(code, unit, values)| VaryOut {
            code,
            value: values[a.vary],
            unit,
        }),
        peaks: r.as_ref().ok().map(|r| PeaksOut(r.peaks)),
        seat_failed_s: r.as_ref().ok().and_then(|r| r.seat_failed_s),
        steps: r.as_ref().ok().map(|r| r.stats.steps),
        error: r.as_ref().err().map(|e| e.to_string()),
    }
}

impl SweepDoc {
    /// The document of `plan` run as `ran`, with the baseline `(runs,
    /// median s)` if one was timed.
    pub fn new(plan: &Plan, ran: &Ran, baseline: Option<(usize, f64)>) -> SweepDoc {
        let wall_s = ran.wall.as_secs_f64();
        let cases = rows(plan, &ran.results);
        let failed = cases.iter().filter(|o| o.error.is_some()).count();
        SweepDoc {
            study: plan.study.map(|s| s.id),
            x: plan.x,
            threads: ran.threads,
            cases_run: plan.cases.len(),
            cases_failed: failed,
            wall_time_s: wall_s,
            per_case_mean_s: wall_s * ran.threads as f64 / plan.cases.len().max(1) as f64,
            baseline: baseline.map(|(runs, median_s)| BaselineOut {
                what: BASELINE_WHAT,
                runs,
                median_s,
                sweep_ratio: wall_s / median_s,
            }),
            cases,
        }
    }

    /// `sweep.csv`: one line per case, every design variable's maximum and
    /// its time.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "label,seat,pulse,rise_time_s,load_limiter_lbf,belt_slack_in,quo,harness,vary_code,vary_value,vary_unit",
        );
        for n in DesignVariables::NAMES {
            s.push_str(&format!(",{n},{n}_t_s"));
        }
        s.push_str(",seat_failed_s,steps,error\n");
        for c in &self.cases {
            s.push_str(&format!(
                "\"{}\",{},{},{},{},{},{},{},",
                c.label.replace('"', "'"),
                c.seat,
                c.pulse,
                c.rise_time_s,
                c.load_limiter_lbf,
                c.belt_slack_in,
                c.quo,
                c.harness
            ));
            match &c.vary {
                Some(v) => s.push_str(&format!("{},{},{}", v.code, v.value, v.unit)),
                None => s.push_str(",,"),
            }
            match &c.peaks {
                Some(p) => {
                    for pk in p.0.design {
                        s.push_str(&format!(",{},{}", pk.value, pk.t_s));
                    }
                }
                None => s.push_str(&",".repeat(2 * DesignVariables::NAMES.len())),
            }
            s.push_str(&format!(
                ",{},{},\"{}\"\n",
                c.seat_failed_s.map(|t| t.to_string()).unwrap_or_default(),
                c.steps.map(|n| n.to_string()).unwrap_or_default(),
                c.error.as_deref().unwrap_or("").replace('"', "'")
            ));
        }
        s
    }
}

// ---------------------------------------------------------------- plots

/// One design variable's plot: a curve per combination of the other axes.
#[derive(Debug, Clone)]
pub struct VariablePlot {
    /// The variable's field name (the file's stem).
    pub name: &'static str,
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// (label, points sorted by x).
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
}

impl VariablePlot {
    /// The plot as a chart, one solid line per curve.
    pub fn chart(&self) -> LineChart {
        let mut chart = LineChart::new(&self.title, &self.x_label, &self.y_label);
        for (label, pts) in &self.curves {
            chart = chart.with_series(Series::solid(label.clone(), pts.clone()));
        }
        chart
    }
}

/// The plots of `doc`, one per design variable that has a curve.
pub fn plot_curves(doc: &SweepDoc, plan: &Plan) -> Vec<VariablePlot> {
    let (x, grid) = (plan.x, &plan.grid);
    let x_of = |c: &SweepRow| -> f64 {
        match x {
            XAxis::LoadLimiter => c.load_limiter_lbf,
            XAxis::RiseTime => c.rise_time_s,
            XAxis::Slack => c.belt_slack_in,
            XAxis::Quo => c.quo,
            XAxis::Vary => c.vary.as_ref().map_or(0.0, |v| v.value),
        }
    };
    let x_label = match x {
        XAxis::LoadLimiter => "load-limiter setting (lb)".to_string(),
        XAxis::RiseTime => "rise time of the pulse (s)".to_string(),
        XAxis::Slack => "belt slack (in)".to_string(),
        XAxis::Quo => "ratio of vertical to horizontal acceleration".to_string(),
        XAxis::Vary => grid
            .vary
            .as_ref()
            .map_or_else(String::new, |(c, u, _)| format!("{c} ({u})")),
    };
    // A curve per combination of the other axes that vary.
    let key = |c: &SweepRow| -> String {
        let mut parts = Vec::new();
        if grid.seats.len() > 1 {
            parts.push(format!("seat {}", c.seat));
        }
        if grid.pulses.len() > 1 && x != XAxis::RiseTime {
            parts.push(c.pulse.to_string());
        }
        if grid.load_limiters.len() > 1 && x != XAxis::LoadLimiter {
            parts.push(format!("{:.0} lb", c.load_limiter_lbf));
        }
        if grid.slacks.len() > 1 && x != XAxis::Slack {
            parts.push(format!("slack {} in", c.belt_slack_in));
        }
        if grid.quos.len() > 1 && x != XAxis::Quo {
            parts.push(format!("QUO {}", c.quo));
        }
        if let (Some(v), true) = (&c.vary, x != XAxis::Vary) {
            parts.push(format!("{}={} {}", v.code, v.value, v.unit));
        }
        if parts.is_empty() {
            "sweep".into()
        } else {
            parts.join(", ")
        }
    };
    let mut curves: Vec<(String, Vec<&SweepRow>)> = Vec::new();
    for c in doc.cases.iter().filter(|c| c.peaks.is_some()) {
        let k = key(c);
        match curves.iter_mut().find(|(n, _)| *n == k) {
            Some((_, v)) => v.push(c),
            None => curves.push((k, vec![c])),
        }
    }
    let title_tail = plan
        .study
        .map_or(String::new(), |s| format!(" — {}", s.title));
    let mut out = Vec::new();
    for (i, var) in DesignVariables::TABLE.iter().enumerate() {
        let mut plot = VariablePlot {
            name: var.name,
            title: format!("Maximum {}{title_tail}", var.words),
            x_label: x_label.clone(),
            y_label: var.axis_label(),
            curves: Vec::new(),
        };
        for (label, cs) in &curves {
            let mut pts: Vec<(f64, f64)> = cs
                .iter()
                .filter_map(|c| c.peaks.map(|p| (x_of(c), p.0.design[i].value)))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            plot.curves.push((label.clone(), pts));
        }
        if !plot.curves.is_empty() {
            out.push(plot);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_variable_plot_is_a_chart_of_its_curves() {
        let p = VariablePlot {
            name: "belt",
            title: "belt load".into(),
            x_label: "x (lb)".into(),
            y_label: "y (lb)".into(),
            curves: vec![
                ("pulse 1".into(), vec![(1.0, 2.0), (2.0, 3.0)]),
                ("pulse 2".into(), vec![(1.0, 4.0)]),
            ],
        };
        let c = p.chart();
        assert_eq!(
            (c.title.as_str(), c.x_label.as_str()),
            ("belt load", "x (lb)")
        );
        assert_eq!(c.y_label, "y (lb)");
        let names: Vec<&str> = c.series.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["pulse 1", "pulse 2"]);
        assert_eq!(c.series[0].points, [(1.0, 2.0), (2.0, 3.0)]);
        assert_eq!(XAxis::NAMES[1], ("rise-time", XAxis::RiseTime));
    }

    fn text(f: impl FnOnce(&mut SweepText)) -> SweepText {
        let mut t = SweepText::default();
        f(&mut t);
        t
    }

    #[test]
    fn a_figure_group_sets_the_grid_and_flags_override_it() {
        let req = SweepRequest::from_text(&text(|t| t.study = Some("fig99".into()))).unwrap();
        assert_eq!(req.study.unwrap().id, "fig99-106");
        assert_eq!(req.pulses, ["fig17:1"]);
        assert_eq!(req.slacks_in.len(), 3);
        assert_eq!(req.load_limiters.len(), 5);
        let req = SweepRequest::from_text(&text(|t| {
            t.study = Some("fig43".into());
            t.pulses = Some("fig17:2..3".into());
        }))
        .unwrap();
        assert_eq!(req.pulses, ["fig17:2", "fig17:3"]);
        assert_eq!(req.x, Some(XAxis::LoadLimiter));
    }

    #[test]
    fn the_case_list_has_the_load_limiter_innermost() {
        let req = SweepRequest::from_text(&text(|t| {
            t.pulses = Some("fig17:1..2".into());
            t.seat = Some("A,B".into());
            t.load_limiter = Some("15g,3396lbf".into());
        }))
        .unwrap();
        let catalog = sled_config::builtin::catalog().unwrap();
        let plan = plan(&req, &catalog).unwrap();
        assert_eq!(plan.cases.len(), 2 * 2 * 2);
        assert_eq!(plan.x, XAxis::LoadLimiter);
        let labels: Vec<&str> = plan.cases.iter().map(|c| c.label.as_str()).collect();
        assert!(labels[0].starts_with("fig17:1 seat A"), "{labels:?}");
        assert!(
            labels[1].starts_with("fig17:1 seat A 3396 lbf"),
            "{labels:?}"
        );
        assert!(labels[2].starts_with("fig17:2 seat A"), "{labels:?}");
        assert!(labels[4].starts_with("fig17:1 seat B"), "{labels:?}");
    }

    #[test]
    fn bad_lists_are_named() {
        let e = SweepRequest::from_text(&text(|t| t.pulses = Some("fig17:5..1".into())))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "--pulses `fig17:5..1`: a range is `fig17:1..5` (first ≤ last)"
        );
        let e = SweepRequest::from_text(&text(|t| t.slack = Some("2in,-1in".into())))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--slack `-1in`:"), "{e}");
        let e = vary_arg("RB=1:2:1").unwrap_err().to_string();
        assert!(e.contains("STEPS must be a whole number ≥ 2"), "{e}");
    }
}
