//! What `sledctl sim`, `sweep` and `study chapter2` print for people: one
//! run's set-up and peaks, a sweep's table of maxima, and the Chapter 2
//! study's verdicts per group; and the charts of one run. Pure text and
//! charts: the caller prints and saves them.

use std::fmt::Write as _;
use std::path::Path;

use sled_model::sweep::DesignSample;
use sled_model::{DesignVariables, Trace, format_value};
use sled_report::plot::{LineChart, Series};

use crate::chapter2::Chapter2Out;
use crate::sim::{RunNames, Setup, code_unit, extra_peaks, seat_failed_sentence};
use crate::sweep::SweepDoc;

/// One run for people: the pulse, seat, load limiter, scenario and
/// integration, each design variable's peak and its time, and the step counts.
pub fn sim_text(s: &Setup, run: RunNames, trace: &Trace, wall_s: f64) -> String {
    let mut out = String::new();
    let sum = s.pulse.summary();
    let occupied = s.params.passenger_weight_lb() + s.params.ws;
    let (ll, ll_g) = s.load_limiter();
    _ = writeln!(out, "pulse         {}  {}", s.pulse.id, s.pulse.title);
    _ = writeln!(
        out,
        "              peak {:.2} G, duration {:.4} s, rise {:.4} s, ΔV {:.1} ft/s",
        sum.peak_g, sum.duration_s, sum.rise_time_s, sum.delta_v_fps
    );
    _ = writeln!(
        out,
        "seat          {} ({}); passenger {:.1} lb, seat {:.1} lb",
        s.preset.name,
        s.preset.description,
        s.params.passenger_weight_lb(),
        s.params.ws
    );
    if !s.overrides.is_empty() {
        let list: Vec<String> = s
            .overrides
            .iter()
            .map(|o| format!("{} = {} {}", o.code, o.value, code_unit(o.code)))
            .collect();
        _ = writeln!(out, "overrides     {}", list.join(", "));
    }
    _ = writeln!(
        out,
        "load limiter  {ll:.0} lbf ({ll_g:.2} G of {occupied:.1} lb)"
    );
    let restraint = match s.scenario.harness {
        Some(h) => format!(
            "belt and shoulder harness (harness slack {} in)",
            h.slack_in
        ),
        None => "belt only".to_string(),
    };
    _ = writeln!(
        out,
        "scenario      QUO {}, belt slack {} in, {restraint}",
        s.scenario.quo, s.scenario.belt_slack_in
    );
    _ = writeln!(
        out,
        "run           {} seat, {}, {} s",
        run.seat_law, run.method, run.t_end_s
    );
    _ = writeln!(out);
    _ = writeln!(out, "{:34} {:>12}  {:>9}", "design variable", "peak", "at");
    for (v, p) in DesignVariables::TABLE.iter().zip(trace.peaks.design) {
        _ = writeln!(
            out,
            "{:34} {:>12}  {:>7.4} s",
            v.words,
            v.format(p.value),
            p.t_s
        );
    }
    for (words, unit, p) in extra_peaks(&trace.peaks) {
        _ = writeln!(
            out,
            "{words:34} {:>12}  {:>7.4} s",
            format_value(p.value, unit),
            p.t_s
        );
    }
    _ = writeln!(out);
    if let Some(t) = trace.seat_failed_s {
        _ = writeln!(out, "{}", seat_failed_sentence(t, &s.params));
    }
    _ = writeln!(
        out,
        "{} steps ({} rejected), {} evaluations, {:.4} s wall",
        trace.stats.steps, trace.stats.rejected, trace.stats.evals, wall_s
    );
    out
}

/// One chart per design variable against time, each with its file stem
/// (`belt_load_lbf`), titled `<variable>, <title>`.
/// The prediction corridors of `sledctl sim --uncertainty N`: per peak key
/// the nominal run's peak, the 5–95 % band of the samples and the input
/// that drives it most (Spearman's rank correlation).
pub fn uncertainty_text(u: &crate::uncertainty::Uncertainty) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "\nprediction corridors: {} samples (Latin hypercube, seed {}) of {} uncertain readings and model choices{}",
        u.samples,
        u.seed,
        u.inputs.len(),
        failed_text(u)
    );
    let _ = writeln!(
        t,
        "  {:<28} {:>10} {:>10} {:>10} {:>10}  unit  most driven by",
        "peak", "nominal", "p05", "p50", "p95"
    );
    for p in &u.peaks {
        let driver = main_driver(p);
        let _ = writeln!(
            t,
            "  {:<28} {:>10.4} {:>10.4} {:>10.4} {:>10.4}  {:<5} {driver}",
            p.key, p.nominal, p.band.p05, p.band.p50, p.band.p95, p.unit
        );
    }
    t
}

/// One chart per design variable against time; with a corridor, its 90 %
/// band (p05–p95 over the samples, on the corridor's time base) shaded
/// behind the curve.
/// `, N failed and left out` when samples failed, else nothing.
pub fn failed_text(u: &crate::uncertainty::Uncertainty) -> String {
    if u.failed > 0 {
        format!(", {} failed and left out", u.failed)
    } else {
        String::new()
    }
}

/// A peak's most influential input with its rank correlation
/// (`ELB (ρ -0.64)`), or `-` when no input moves it.
pub fn main_driver(p: &crate::uncertainty::PeakCorridor) -> String {
    p.sensitivity
        .first()
        .filter(|s| s.index != 0.0)
        .map_or_else(
            || "-".to_string(),
            |s| format!("{} (ρ {:+.2})", s.code, s.index),
        )
}

pub fn sim_charts(
    title: &str,
    series: &[DesignSample],
    corridor: Option<&crate::uncertainty::Uncertainty>,
) -> Vec<(&'static str, LineChart)> {
    DesignVariables::TABLE
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let pts: Vec<(f64, f64)> = series.iter().map(|d| (d.t_s, d.values[i])).collect();
            let mut chart =
                LineChart::new(format!("{}, {title}", v.words), "time (s)", v.axis_label());
            if let Some(band) = corridor.and_then(|u| u.peaks.get(i).map(|p| (u, &p.time_band))) {
                let (u, b) = band;
                let at = |y: &[f64]| -> Vec<(f64, f64)> {
                    u.t_s.iter().zip(y).map(|(t, y)| (*t, *y)).collect()
                };
                if !b.p05.is_empty() {
                    chart = chart.with_series(Series::area(
                        format!("90 % band ({} samples)", u.samples),
                        &at(&b.p05),
                        &at(&b.p95),
                    ));
                }
            }
            (
                v.name,
                chart.with_series(Series::solid(v.words.to_string(), pts)),
            )
        })
        .collect()
}

/// A sweep for people: one line per case with its main maxima (or its
/// error), the counts and wall time, the baseline, and what was written.
pub fn sweep_text(doc: &SweepDoc, out: Option<&Path>) -> String {
    let mut s = String::new();
    let w = doc
        .cases
        .iter()
        .map(|c| c.label.len())
        .max()
        .unwrap_or(4)
        .max(4);
    _ = writeln!(
        s,
        "{:<w$} {:>9} {:>8} {:>9} {:>9} {:>8} {:>8}",
        "case", "seat in", "belt lb", "horiz lb", "pelvis G", "head ips", "failed"
    );
    for c in &doc.cases {
        match &c.peaks {
            Some(p) => {
                let d = &p.0.design;
                _ = writeln!(
                    s,
                    "{:<w$} {:>9.2} {:>8.0} {:>9.0} {:>9.1} {:>8.0} {:>8}",
                    c.label,
                    d[0].value,
                    d[1].value,
                    d[4].value,
                    d[6].value,
                    d[7].value,
                    c.seat_failed_s
                        .map(|t| format!("{t:.3} s"))
                        .unwrap_or_else(|| "-".into())
                );
            }
            None => {
                _ = writeln!(
                    s,
                    "{:<w$} error: {}",
                    c.label,
                    c.error.as_deref().unwrap_or("")
                )
            }
        }
    }
    _ = writeln!(
        s,
        "{} cases ({} failed) in {:.2} s on {} thread(s); {:.4} s of a thread per case",
        doc.cases_run, doc.cases_failed, doc.wall_time_s, doc.threads, doc.per_case_mean_s
    );
    if let Some(b) = doc.baseline {
        _ = writeln!(
            s,
            "baseline: the standard case alone {:.4} s (median of {}); the sweep took {:.1} of them",
            b.median_s, b.runs, b.sweep_ratio
        );
    }
    if let Some(dir) = out {
        _ = writeln!(
            s,
            "wrote {}/sweep.csv, sweep.json and one plot per design variable",
            dir.display()
        );
    }
    s
}

/// The Chapter 2 study for people: per group its verdicts and each failed
/// check, then the totals and what was written.
pub fn chapter2_text(doc: &Chapter2Out<'_>, out: &Path) -> String {
    let mut s = String::new();
    for g in &doc.groups {
        let (mut p, mut f, mut n) = (0, 0, 0);
        for o in &g.observations {
            match o.verdict {
                "pass" => p += 1,
                "fail" => f += 1,
                _ => n += 1,
            }
        }
        _ = writeln!(
            s,
            "{:<12} {:>2} ✓ {:>2} ✗ {:>2} –  {}{}",
            g.id,
            p,
            f,
            n,
            g.title,
            if g.ran { "" } else { " (not run)" }
        );
        for o in &g.observations {
            for c in o.checks.iter().filter(|c| c.verdict == "fail") {
                _ = writeln!(s, "    ✗ {}. {} — ours: {}", o.number, c.criterion, c.ours);
            }
        }
    }
    let t = &doc.totals;
    _ = writeln!(
        s,
        "observations: {} ✓, {} ✗, {} –; checks: {} ✓, {} ✗, {} –",
        t.observations_pass,
        t.observations_fail,
        t.observations_not_evaluated,
        t.checks_pass,
        t.checks_fail,
        t.checks_not_evaluated
    );
    _ = writeln!(
        s,
        "{} distinct runs in {:.2} s on {} threads ({:.2} s in all); wrote {}/chapter2-atlas.html and chapter2.json",
        doc.distinct_runs,
        doc.runs_wall_time_s,
        doc.threads,
        doc.total_wall_time_s,
        out.display()
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use sled_model::RunOptions;

    fn standard() -> (Setup, Trace) {
        let catalog = sled_config::load::catalog_with(None).unwrap();
        let s = crate::sim::setup(&crate::sim::SimRequest::default(), &catalog).unwrap();
        let opts = RunOptions {
            output_interval_s: 0.01,
            ..RunOptions::default()
        };
        let (trace, _) = crate::sim::run(&s, &opts).unwrap();
        (s, trace)
    }

    #[test]
    fn one_run_lists_every_design_variable_with_its_time() {
        let (s, trace) = standard();
        let run = RunNames {
            seat_law: "ratchet",
            method: "predictor-corrector",
            t_end_s: 0.3,
        };
        let text = sim_text(&s, run, &trace, 0.125);
        assert!(text.starts_with("pulse         fig17:3  "), "{text}");
        assert!(
            text.contains("run           ratchet seat, predictor-corrector, 0.3 s\n"),
            "{text}"
        );
        for v in DesignVariables::TABLE {
            assert!(
                text.lines().any(|l| l.starts_with(v.words)),
                "{}: {text}",
                v.words
            );
        }
        assert!(text.ends_with(" evaluations, 0.1250 s wall\n"), "{text}");
    }

    #[test]
    fn one_chart_per_design_variable() {
        let (s, trace) = standard();
        let series: Vec<DesignSample> = trace
            .samples
            .iter()
            .map(DesignSample::from_sample)
            .collect();
        let charts = sim_charts(&s.pulse.id, &series, None);
        let names: Vec<&str> = charts.iter().map(|(n, _)| *n).collect();
        let expected: Vec<&str> = DesignVariables::TABLE.iter().map(|v| v.name).collect();
        assert_eq!(names, expected);
        assert!(
            charts[0]
                .1
                .render_svg()
                .unwrap()
                .contains("seat displacement, fig17:3")
        );
        assert_eq!(charts[0].1.series.len(), 1);
        // With a corridor, its band is shaded behind each curve.
        let spec = crate::uncertainty::default_spec(&s.params, &s.scenario);
        let u = crate::uncertainty::run(
            &s,
            &spec,
            &crate::uncertainty::Options::new(6, 2),
            &|_, _| {},
        )
        .unwrap();
        let banded = sim_charts(&s.pulse.id, &series, Some(&u));
        let belt = &banded[1].1;
        assert_eq!(belt.series.len(), 2);
        assert_eq!(belt.series[0].style, sled_report::plot::LineStyle::Area);
        assert!(belt.render_svg().unwrap().contains("90 % band (6 samples)"));
    }
}
