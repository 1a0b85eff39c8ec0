//! Tests of the Chapter 2 groups: coverage of the figures, shared runs,
//! the vocabulary helpers and the checks on synthetic numbers.
#![allow(clippy::unwrap_used)]
use super::build::*;
use super::*;

#[test]
fn the_groups_cover_figures_18_to_123_once_each() {
    let groups = chapter2();
    assert_eq!(groups.len(), 13, "the report's 13 sets");
    let mut seen = BTreeSet::new();
    for g in &groups {
        let (a, b) = g.figures_range;
        let nums: Vec<u32> = g.figures.iter().map(|f| f.number).collect();
        assert_eq!(nums, (a..=b).collect::<Vec<_>>(), "{}", g.id);
        for n in nums {
            assert!(seen.insert(n), "figure {n} twice");
        }
        assert!(!g.observations.is_empty(), "{}", g.id);
        assert!(
            g.observations.iter().all(|o| !o.checks.is_empty()),
            "{}",
            g.id
        );
        for f in &g.figures {
            let runs: Vec<usize> = match &f.plot {
                Plot::Time { runs } => {
                    for &r in runs {
                        assert!(g.runs[r].series, "{} fig {}: no series", g.id, f.number);
                    }
                    runs.clone()
                }
                Plot::Maxima { families, .. } => {
                    families.iter().flat_map(|f| f.1.clone()).collect()
                }
            };
            assert!(runs.iter().all(|&r| r < g.runs.len() && g.runs[r].plotted));
        }
    }
    assert_eq!(seen, (18..=123).collect::<BTreeSet<u32>>());
}

#[test]
fn shared_runs_run_once() {
    let groups = chapter2();
    let all: usize = groups.iter().map(|g| g.runs.len()).sum();
    let unique = unique_runs(&groups);
    assert!(unique.len() < all);
    // Figures 43-50 and 51-58 are the same 25 runs; the 15 of 18-26 are
    // among them (with series).
    let k = spec("fig17:2", Column::A, 3396.0).key();
    let hit: Vec<&(RunSpec, bool)> = unique.iter().filter(|(s, _)| s.key() == k).collect();
    assert_eq!(hit.len(), 1);
    assert!(hit[0].1, "series wanted by Figures 18-26");
}

#[test]
fn vocabulary_helpers() {
    assert!((spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]) - 1.0).abs() < 1e-12);
    assert!((spearman(&[1.0, 2.0, 3.0], &[30.0, 20.0, 10.0]) + 1.0).abs() < 1e-12);
    assert!((spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[1.0, 3.0, 2.0, 4.0, 5.0]) - 0.9).abs() < 1e-12);
    assert!((spread(&[90.0, 100.0]) - 0.1).abs() < 1e-12);
    assert!(within(35.6, 31.0, ABOUT) && !within(35.8, 31.0, ABOUT));
    // A hump, a fall, then the maximum: secondary; a rise to the maximum: primary.
    assert_eq!(
        on_secondary_peak(&[0.0, 17.0, 14.0, 0.0, 29.0, 5.0]),
        Some(true)
    );
    assert_eq!(
        on_secondary_peak(&[0.0, 10.0, 30.0, 40.0, 20.0, 25.0]),
        Some(false)
    );
    assert_eq!(
        on_secondary_peak(&[0.0, 17.0, 14.0, 12.0, 29.0]),
        Some(false),
        "a 5 G dip on 29 G is not a new peak"
    );
    assert_eq!(on_secondary_peak(&[0.0, -1.0]), None);
}

/// Synthetic results: every run's peaks from a formula of its spec.
fn synthetic(groups: &[Group], f: impl Fn(&RunSpec, usize) -> f64) -> Results {
    let mut r = Results::new();
    for (spec, series) in unique_runs(groups) {
        let mut peaks = Peaks::default();
        for v in 0..10 {
            peaks.design[v].value = f(&spec, v);
            peaks.design[v].t_s = 0.1 + 0.001 * v as f64;
        }
        let samples = if series {
            (0..=300)
                .map(|k| {
                    let t = k as f64 * 1e-3;
                    let mut values = [0.0; 10];
                    for v in 0..10 {
                        values[v] = peaks.design[v].value * (std::f64::consts::PI * t / 0.3).sin();
                    }
                    DesignSample {
                        t_s: t,
                        pulse_g: 0.0,
                        values,
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        r.insert(
            spec.key(),
            RunOutput {
                peaks,
                seat_failed_s: None,
                series: samples,
                pulse_rise_s: 0.1,
                pulse_peak_g: 20.0,
            },
        );
    }
    r
}

#[test]
fn every_check_reads_its_groups_runs_and_says_so_when_they_are_missing() {
    let groups = chapter2();
    let results = synthetic(&groups, |s, v| {
        s.load_limiter_lbf / 100.0 + v as f64 + s.belt_slack_in
    });
    let empty = Results::new();
    for g in &groups {
        for (o, ev) in g.observations.iter().zip(evaluate(g, &results)) {
            for c in &ev.checks {
                assert!(
                    !c.runs_read.is_empty(),
                    "{} obs {}: {}",
                    g.id,
                    o.number,
                    c.criterion
                );
                assert!(c.runs_read.iter().all(|&i| i < g.runs.len()));
            }
        }
        for ev in evaluate(g, &empty) {
            for c in &ev.checks {
                assert!(
                    c.outcome.is_none(),
                    "{} obs {}: {} without runs",
                    g.id,
                    ev.number,
                    c.criterion
                );
            }
            assert_eq!(ev.verdict(), None);
        }
    }
}

#[test]
fn the_harness_checks_follow_the_numbers() {
    let groups = chapter2();
    let h = groups.iter().find(|g| g.id == "fig115-123").unwrap();
    // Numbers that bear the report out, then numbers that do not.
    let good = |s: &RunSpec, v: usize| -> f64 {
        let belt_only = [
            1.0, 5000.0, 6000.0, -4000.0, 5000.0, 5.0, 31.0, 900.0, 0.0, 3.0,
        ];
        let with = [
            0.5, 1000.0, 6100.0, -4100.0, 4000.0, 2.5, 21.0, 300.0, 2000.0, 1.0,
        ];
        if s.harness { with[v] } else { belt_only[v] }
    };
    let r = synthetic(&groups, good);
    let ev = evaluate(h, &r);
    let pelvis = &ev[5];
    assert_eq!(pelvis.number, 6);
    let o = pelvis.checks[0].outcome.clone().unwrap();
    assert!(o.pass, "{o:?}");
    assert_eq!(o.ours, "31.0 → 21.0 G");
    assert_eq!(ev[6].verdict(), Some(true), "head velocity ÷3");
    let bad = |s: &RunSpec, v: usize| -> f64 {
        let x = good(s, v);
        if s.harness && v == var::PELVIS_G {
            30.0
        } else {
            x
        }
    };
    let r = synthetic(&groups, bad);
    let ev = evaluate(h, &r);
    assert_eq!(ev[5].verdict(), Some(false));
    assert_eq!(ev[6].verdict(), Some(true));
}

#[test]
fn load_limiter_trend_checks_follow_the_numbers() {
    let groups = chapter2();
    let g = groups.iter().find(|g| g.id == "fig43-50").unwrap();
    // Belt load proportional to the setting: a strong function; then flat.
    let strong = synthetic(&groups, |s, v| {
        if v == var::BELT {
            s.load_limiter_lbf
        } else {
            1.0
        }
    });
    assert_eq!(evaluate(g, &strong)[2].verdict(), Some(true));
    let flat = synthetic(&groups, |_, _| 1.0);
    assert_eq!(evaluate(g, &flat)[2].verdict(), Some(false));
    // Head velocity flat is "little affected"; doubling is not.
    assert_eq!(evaluate(g, &flat)[6].verdict(), Some(true));
    let doubling = synthetic(&groups, |s, _| s.load_limiter_lbf);
    assert_eq!(evaluate(g, &doubling)[6].verdict(), Some(false));
}

#[test]
fn figure_curves_come_from_the_runs() {
    let groups = chapter2();
    let r = synthetic(&groups, |s, v| s.load_limiter_lbf + v as f64);
    let g = groups.iter().find(|g| g.id == "fig43-50").unwrap();
    let c = curves(g, &g.figures[1], &r);
    assert_eq!(c.len(), 5);
    assert_eq!(c[0].label, "Pulse 1");
    assert_eq!(c[0].points[0], (3396.0, 3397.0));
    let t = groups.iter().find(|g| g.id == "fig115-123").unwrap();
    let c = curves(t, &t.figures[0], &r);
    assert_eq!(c.len(), 2);
    assert_eq!(c[1].label, "With shoulder harness");
    assert_eq!(c[1].points.len(), 301);
    assert!(curves(t, &t.figures[0], &Results::new()).is_empty());
}
