//! `sledctl study chapter2`: every curve group of the report's Chapter 2
//! (Figures 18–123) run, with each group's data sheet, figures and the
//! report's written observations checked against our numbers, as an atlas
//! document (`sled_report::atlas`) and a JSON summary.
//!
//! The groups, runs, observations and criteria are `sled_model::study`
//! (pure); here the pulses and seat presets are resolved, the distinct runs
//! are run on the worker pool ([`crate::run::run_cases`]) and the atlas
//! is assembled. Rendering and writing it are the caller's.

use std::collections::BTreeMap;
use std::time::Duration;

use serde::Serialize;
use sled_model::study::{self, Column, Figure, Group, Results, RunOutput, RunSpec, XQuantity};
use sled_model::sweep::{Case, Progress};
use sled_model::{DesignVariables, Method, RunOptions, SeatParams};
use sled_pulse::{Catalog, Pulse};
use sled_report::atlas::{
    Atlas, AtlasCheck, AtlasFigure, AtlasGroup, AtlasObservation, Tally, Verdict,
};
use sled_report::plot::{LineChart, Series};

use crate::error::{Context, Result, StudyError};
use crate::input::{self, ShapePulse};
use crate::run::{Ran, run_cases};

/// Which groups `only` names (ids like `fig115-123` or any figure number in
/// a group, comma-separated); all without it.
pub fn selected(groups: &[Group], only: Option<&str>) -> Result<Vec<bool>> {
    let Some(list) = only else {
        return Ok(vec![true; groups.len()]);
    };
    let mut sel = vec![false; groups.len()];
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let t = item.to_ascii_lowercase();
        let hit = groups.iter().position(|g| {
            g.id == t || {
                let n = t.strip_prefix("fig").unwrap_or(&t);
                n.split('-')
                    .next()
                    .and_then(|n| n.parse::<u32>().ok())
                    .is_some_and(|n| (g.figures_range.0..=g.figures_range.1).contains(&n))
            }
        });
        match hit {
            Some(i) => sel[i] = true,
            None => {
                return Err(StudyError::Invalid(format!(
                    "--only `{item}`: not a group of Chapter 2 (ids {} or a figure number 18–123)",
                    groups.iter().map(|g| g.id).collect::<Vec<_>>().join(", ")
                )));
            }
        }
    }
    Ok(sel)
}

fn column_letter(c: Column) -> &'static str {
    match c {
        Column::A => "A",
        Column::B => "B",
        Column::C => "C",
    }
}

/// How the Chapter 2 runs are integrated.
#[derive(Debug, Clone)]
pub struct Chapter2Request {
    /// The integrator.
    pub method: Method,
    /// Its name, for the footer.
    pub method_name: &'static str,
    /// Simulated time per run, s.
    pub t_end_s: f64,
    /// Sample interval of the time histories, s.
    pub interval_s: f64,
    /// Worker threads (default: one per core).
    pub threads: Option<usize>,
}

/// The groups, which of them ran, and the outputs of their runs.
#[derive(Debug)]
pub struct Chapter2Run {
    /// Every group of Chapter 2.
    pub groups: Vec<Group>,
    /// Which were run.
    pub selected: Vec<bool>,
    /// The distinct runs (and whether a time history is kept).
    pub runs: Vec<(RunSpec, bool)>,
    /// Their outputs, by [`RunSpec::key`].
    pub results: Results,
    /// The runs that failed: `key: error`.
    pub failures: Vec<String>,
    /// Wall time of the runs.
    pub wall: Duration,
    /// Worker threads used.
    pub threads: usize,
}

/// Runs the distinct runs of the selected groups.
pub fn run(
    groups: Vec<Group>,
    selected: Vec<bool>,
    req: &Chapter2Request,
    catalog: &Catalog,
    progress: &(dyn Fn(&Progress<'_>) + Sync),
) -> Result<Chapter2Run> {
    let chosen: Vec<&Group> = groups
        .iter()
        .zip(&selected)
        .filter_map(|(g, s)| s.then_some(g))
        .collect();
    let runs = study::unique_runs(chosen.iter().copied());

    // Resolve pulses and presets once.
    let mut pulses: BTreeMap<&str, Pulse> = BTreeMap::new();
    let mut columns: BTreeMap<&str, SeatParams> = BTreeMap::new();
    let mut cases = Vec::with_capacity(runs.len());
    for (spec, series) in &runs {
        if !pulses.contains_key(spec.pulse) {
            let p = input::pulse(spec.pulse, catalog)
                .with_context(|| format!("the pulse of Chapter 2 `{}`", spec.pulse))?;
            pulses.insert(spec.pulse, p);
        }
        let letter = column_letter(spec.column);
        if !columns.contains_key(letter) {
            columns.insert(letter, input::seat_params(&input::seat_preset(letter)?)?);
        }
        let (Some(pulse), Some(base)) = (pulses.get(spec.pulse), columns.get(letter)) else {
            return Err(StudyError::Invalid(format!(
                "internal: {} not resolved",
                spec.key()
            )));
        };
        let mut params = base.clone();
        spec.apply(&mut params)?;
        let case = Case::new(
            spec.key(),
            params,
            spec.scenario(),
            ShapePulse::new(&pulse.shape),
        );
        cases.push(if *series {
            case.with_series(req.interval_s)
        } else {
            case
        });
    }
    let opts = RunOptions {
        method: req.method,
        t_end_s: req.t_end_s,
        output_interval_s: 0.0,
    };
    let Ran {
        results: ran,
        wall,
        threads,
    } = run_cases(&cases, &opts, req.threads, progress)?;
    let mut results = Results::new();
    let mut failures = Vec::new();
    for ((spec, _), r) in runs.iter().zip(ran) {
        match r {
            Ok(r) => {
                let shape = &pulses[spec.pulse].shape;
                results.insert(
                    spec.key(),
                    RunOutput {
                        peaks: r.peaks,
                        seat_failed_s: r.seat_failed_s,
                        series: r.series,
                        pulse_rise_s: shape.rise_time_s(),
                        pulse_peak_g: shape.peak_g(),
                    },
                );
            }
            Err(e) => failures.push(format!("{}: {e}", spec.key())),
        }
    }
    Ok(Chapter2Run {
        groups,
        selected,
        runs,
        results,
        failures,
        wall,
        threads,
    })
}

fn chart(group: &Group, fig: &Figure, results: &Results, t_end: f64) -> Option<LineChart> {
    let curves = study::curves(group, fig, results);
    if curves.is_empty() {
        return None;
    }
    let var = DesignVariables::TABLE[fig.variable];
    let x_label = match fig.x() {
        XQuantity::Time => "time (s)",
        XQuantity::LoadLimiter => "load-limiter setting (lb)",
        XQuantity::RiseTime => "rise time of the pulse (s)",
    };
    let mut c = LineChart::new(
        format!("Figure {}", fig.number),
        x_label,
        format!("{} ({})", var.caption.to_lowercase(), var.unit),
    )
    .with_size(640, 400);
    if fig.x() == XQuantity::Time {
        c = c.with_x_range(0.0, t_end);
    }
    for cv in curves {
        let mut pts = cv.points;
        if fig.x() != XQuantity::Time {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        c = c.with_series(Series::solid(cv.label, pts));
    }
    Some(c)
}

fn describe(spec: &RunSpec) -> String {
    format!(
        "{}, Table II column {}{}, {:.0} lb, QUO {}, belt slack {} in, {}",
        spec.pulse,
        column_letter(spec.column),
        if spec.zero_damping {
            " with CAY2F = CAY2R = 0 (*)"
        } else {
            ""
        },
        spec.load_limiter_lbf,
        spec.quo,
        spec.belt_slack_in,
        if spec.harness {
            "belt and shoulder harness"
        } else {
            "belt only"
        }
    )
}

/// One group of the atlas with what the summary adds: its seat failures
/// and its number of runs.
#[derive(Debug, Clone)]
pub struct GroupSummary {
    /// The atlas's group.
    pub group: AtlasGroup,
    /// `label: seat failed at t s`, one per run whose seat collapsed.
    pub seat_failures: Vec<String>,
    /// Runs of the group.
    pub runs: usize,
}

/// The atlas of `run`, and one summary per group.
pub fn atlas(run: &Chapter2Run, req: &Chapter2Request) -> (Atlas, Vec<GroupSummary>) {
    let results = &run.results;
    let mut atlas_groups = Vec::new();
    let mut outs = Vec::new();
    for (g, &ran) in run.groups.iter().zip(&run.selected) {
        let evals = study::evaluate(g, results);
        let observations: Vec<AtlasObservation> = evals
            .iter()
            .map(|o| AtlasObservation {
                number: u32::from(o.number),
                text: o.text.to_string(),
                checks: o
                    .checks
                    .iter()
                    .map(|c| AtlasCheck {
                        criterion: c.criterion.clone(),
                        ours: c
                            .outcome
                            .as_ref()
                            .map_or_else(|| "not evaluated".into(), |o| o.ours.clone()),
                        verdict: match &c.outcome {
                            Some(o) if o.pass => Verdict::Pass,
                            Some(_) => Verdict::Fail,
                            None => Verdict::NotEvaluated,
                        },
                    })
                    .collect(),
            })
            .collect();
        let figures: Vec<AtlasFigure> = g
            .figures
            .iter()
            .map(|f| AtlasFigure {
                number: f.number,
                caption: f.caption.clone(),
                chart: if ran {
                    chart(g, f, results, req.t_end_s)
                } else {
                    None
                },
                missing: if ran {
                    "no result (a run failed)".into()
                } else {
                    "not run in this build (--only)".into()
                },
            })
            .collect();
        let seat_failures: Vec<String> = g
            .runs
            .iter()
            .filter_map(|r| {
                let out = results.get(&r.spec.key())?;
                out.seat_failed_s
                    .map(|t| format!("{}: seat failed at {t:.4} s", r.label))
            })
            .collect();
        let mut runs_rows: Vec<(String, String)> = g
            .runs
            .iter()
            .map(|r| {
                let mut what = describe(&r.spec);
                if !r.plotted {
                    what.push_str("; run for a check, not plotted");
                }
                if let Some(t) = results.get(&r.spec.key()).and_then(|o| o.seat_failed_s) {
                    what.push_str(&format!("; SEAT FAILED at {t:.4} s"));
                }
                (r.label.clone(), what)
            })
            .collect();
        runs_rows.dedup();
        let ag = AtlasGroup {
            id: g.id.to_string(),
            title: format!(
                "Figures {}–{}: {}",
                g.figures_range.0, g.figures_range.1, g.title
            ),
            data_sheet: g
                .data_sheet
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
            notes: g.notes.clone(),
            runs: runs_rows,
            ran,
            observations,
            figures,
        };
        outs.push(GroupSummary {
            group: ag.clone(),
            seat_failures,
            runs: g.runs.len(),
        });
        atlas_groups.push(ag);
    }
    let n_groups_run = run.selected.iter().filter(|s| **s).count();
    let atlas = Atlas {
        title: "USAAVLABS TR 67-17, Chapter 2: the curve groups against this simulator".into(),
        intro: vec![
            "Every curve group of Chapter 2 (Figures 18–123), run with sledctl's reconstruction of the report's Chapter 1 model. Beside each group: its data sheet as the report prints it, how we read it, and the report's own written observations, each checked against our runs: ✓ our numbers bear it out, ✗ they do not, – not evaluated. Every check is computed from the runs; its criterion is stated beside it, and the table below says how the report's words are read as numbers.".into(),
            "The report warns on every data sheet that its quantitative values shifted as the program changed (Appendix III), and Figure 17's pulses are reconstructed (docs/pulses.md). Nothing here is tuned to the report: the crosses show honestly where our model and the report's observations part.".into(),
        ],
        vocabulary: study::VOCABULARY
            .iter()
            .map(|t| (t.words.to_string(), t.criterion.to_string()))
            .collect(),
        groups: atlas_groups,
        footer: vec![
            format!(
                "{} distinct runs ({} of {} groups) in {:.2} s on {} threads; {} s simulated per run, {}, time histories every {} ms.",
                run.runs.len(),
                n_groups_run,
                run.groups.len(),
                run.wall.as_secs_f64(),
                run.threads,
                req.t_end_s,
                req.method_name,
                req.interval_s * 1e3
            ),
            format!("Made by `sledctl study chapter2` (sledctl {}).", env!("CARGO_PKG_VERSION")),
        ],
    };
    (atlas, outs)
}

// ---------------------------------------------------------------- summary

/// One check, for JSON.
#[derive(Debug, Serialize)]
pub struct CheckOut<'a> {
    pub criterion: &'a str,
    pub ours: &'a str,
    pub verdict: &'static str,
}

/// One observation, for JSON.
#[derive(Debug, Serialize)]
pub struct ObservationOut<'a> {
    pub number: u32,
    pub text: &'a str,
    pub verdict: &'static str,
    pub checks: Vec<CheckOut<'a>>,
}

/// One group, for JSON.
#[derive(Debug, Serialize)]
pub struct GroupOut<'a> {
    pub id: &'a str,
    pub title: &'a str,
    pub figures: Vec<u32>,
    pub ran: bool,
    pub runs: usize,
    pub seat_failures: Vec<String>,
    pub observations: Vec<ObservationOut<'a>>,
}

/// Verdict counts over every group.
#[derive(Debug, Serialize)]
pub struct Totals {
    pub observations: usize,
    pub observations_pass: usize,
    pub observations_fail: usize,
    pub observations_not_evaluated: usize,
    pub checks: usize,
    pub checks_pass: usize,
    pub checks_fail: usize,
    pub checks_not_evaluated: usize,
}

/// `chapter2.json` (and `sledctl study chapter2 --json`).
#[derive(Debug, Serialize)]
pub struct Chapter2Out<'a> {
    pub atlas: String,
    pub groups_run: usize,
    pub distinct_runs: usize,
    pub runs_failed: usize,
    pub threads: usize,
    pub runs_wall_time_s: f64,
    pub total_wall_time_s: f64,
    pub totals: Totals,
    pub groups: Vec<GroupOut<'a>>,
}

/// The word of a verdict in the summary.
pub fn verdict_word(v: Verdict) -> &'static str {
    match v {
        Verdict::Pass => "pass",
        Verdict::Fail => "fail",
        Verdict::NotEvaluated => "not evaluated",
    }
}

impl Chapter2Out<'_> {
    /// The summary of `run`, whose atlas (written at `atlas_path`) is `atlas`.
    pub fn new<'a>(
        atlas_path: String,
        run: &Chapter2Run,
        atlas: &Atlas,
        groups: &'a [GroupSummary],
        total_wall_time_s: f64,
    ) -> Chapter2Out<'a> {
        let (mut to, mut tc) = (Tally::default(), Tally::default());
        for g in &atlas.groups {
            let (a, b) = (Tally::observations(g), Tally::checks(g));
            to.pass += a.pass;
            to.fail += a.fail;
            to.not_evaluated += a.not_evaluated;
            tc.pass += b.pass;
            tc.fail += b.fail;
            tc.not_evaluated += b.not_evaluated;
        }
        Chapter2Out {
            atlas: atlas_path,
            groups_run: run.selected.iter().filter(|s| **s).count(),
            distinct_runs: run.runs.len(),
            runs_failed: run.failures.len(),
            threads: run.threads,
            runs_wall_time_s: run.wall.as_secs_f64(),
            total_wall_time_s,
            totals: Totals {
                observations: to.pass + to.fail + to.not_evaluated,
                observations_pass: to.pass,
                observations_fail: to.fail,
                observations_not_evaluated: to.not_evaluated,
                checks: tc.pass + tc.fail + tc.not_evaluated,
                checks_pass: tc.pass,
                checks_fail: tc.fail,
                checks_not_evaluated: tc.not_evaluated,
            },
            groups: groups
                .iter()
                .map(|s| {
                    let g = &s.group;
                    GroupOut {
                        id: &g.id,
                        title: &g.title,
                        figures: g.figures.iter().map(|f| f.number).collect(),
                        ran: g.ran,
                        runs: s.runs,
                        seat_failures: s.seat_failures.clone(),
                        observations: g
                            .observations
                            .iter()
                            .map(|o| ObservationOut {
                                number: o.number,
                                text: &o.text,
                                verdict: verdict_word(o.verdict()),
                                checks: o
                                    .checks
                                    .iter()
                                    .map(|c| CheckOut {
                                        criterion: &c.criterion,
                                        ours: &c.ours,
                                        verdict: verdict_word(c.verdict),
                                    })
                                    .collect(),
                            })
                            .collect(),
                    }
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn groups_are_chosen_by_id_or_figure_number() {
        let groups = study::chapter2();
        let sel = selected(&groups, Some("115,fig83-90")).unwrap();
        let ids: Vec<&str> = groups
            .iter()
            .zip(&sel)
            .filter_map(|(g, s)| s.then_some(g.id))
            .collect();
        assert_eq!(ids, ["fig83-90", "fig115-123"]);
        let e = selected(&groups, Some("fig12")).unwrap_err().to_string();
        assert!(
            e.starts_with("--only `fig12`: not a group of Chapter 2"),
            "{e}"
        );
        assert!(selected(&groups, None).unwrap().iter().all(|s| *s));
    }
}
