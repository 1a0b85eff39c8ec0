//! What the groups are built from: the helpers that word and compare
//! numbers, the run-list builder, the data-sheet and figure builders, and
//! the checks several groups share.

use super::*;

// ------------------------------------------------------------- helpers

pub(super) fn fmt_v(x: f64, v: usize) -> String {
    DesignVariables::TABLE[v].format(x)
}

pub(super) fn words(v: usize) -> String {
    DesignVariables::TABLE[v].caption.to_lowercase()
}

pub(super) fn within(x: f64, target: f64, tol: f64) -> bool {
    target != 0.0 && (x / target - 1.0).abs() <= tol
}

/// (max − min) / max of the magnitudes.
pub(super) fn spread(xs: &[f64]) -> f64 {
    let mags: Vec<f64> = xs.iter().map(|x| x.abs()).collect();
    let hi = mags.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    if hi > 0.0 { (hi - lo) / hi } else { 0.0 }
}

pub(super) use crate::stats::spearman;

/// Whether the maximum of `xs` comes on a secondary peak (see [`VOCABULARY`]).
pub(super) fn on_secondary_peak(xs: &[f64]) -> Option<bool> {
    let (imax, m) = xs
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if m <= 0.0 {
        return None;
    }
    let mut min_after = xs[imax];
    for j in (0..imax).rev() {
        if xs[j] >= 0.5 * m && xs[j] - min_after >= 0.25 * m {
            return Some(true);
        }
        min_after = min_after.min(xs[j]);
    }
    Some(false)
}

pub(super) fn peak_kind(view: &View<'_>, run: usize, v: usize) -> Option<bool> {
    let s = view.series(run)?;
    let xs: Vec<f64> = s.iter().map(|d| d.values[v]).collect();
    on_secondary_peak(&xs)
}

pub(super) fn kind_word(secondary: bool) -> &'static str {
    if secondary { "secondary" } else { "primary" }
}

pub(super) fn all_some<T>(xs: impl IntoIterator<Item = Option<T>>) -> Option<Vec<T>> {
    xs.into_iter().collect()
}

pub(super) fn join_vals(xs: &[f64], v: usize) -> String {
    xs.iter()
        .map(|x| fmt_v(*x, v))
        .collect::<Vec<_>>()
        .join(" / ")
}

pub(super) fn pct(x: f64) -> String {
    format!("{:.0} %", 100.0 * x)
}

pub(super) fn lbs(settings: &[f64]) -> String {
    settings
        .iter()
        .map(|s| format!("{s:.0}"))
        .collect::<Vec<_>>()
        .join(" / ")
        + " lb"
}

// ------------------------------------------------------------- builders

pub(super) struct Builder {
    pub(super) runs: Vec<GroupRun>,
}

impl Builder {
    pub(super) fn new() -> Builder {
        Builder { runs: Vec::new() }
    }
    pub(super) fn run(&mut self, label: impl Into<String>, spec: RunSpec, series: bool) -> usize {
        self.runs.push(GroupRun {
            label: label.into(),
            spec,
            series,
            plotted: true,
        });
        self.runs.len() - 1
    }
    pub(super) fn reference(&mut self, label: impl Into<String>, spec: RunSpec) -> usize {
        let i = self.run(label, spec, false);
        self.runs[i].plotted = false;
        i
    }
}

pub(super) fn spec(pulse: &'static str, column: Column, ll: f64) -> RunSpec {
    RunSpec {
        pulse,
        column,
        load_limiter_lbf: ll,
        belt_slack_in: 0.0,
        quo: 0.2,
        harness: false,
        zero_damping: false,
    }
}

pub(super) fn star(mut s: RunSpec) -> RunSpec {
    s.zero_damping = true;
    s
}

pub(super) const PULSES_1_TO_5: [&str; 5] = ["fig17:1", "fig17:2", "fig17:3", "fig17:4", "fig17:5"];

pub(super) fn pulse_no(id: &str) -> &str {
    id.rsplit(':').next().unwrap_or(id)
}

pub(super) fn sheet(
    pulses: &str,
    ll: &str,
    quo: &str,
    column: &str,
    passenger: &str,
    asterisk: bool,
) -> Vec<SheetRow> {
    let mut rows = vec![
        (
            "Pulse",
            format!("{pulses} (for pulse shapes see Figure 17)"),
        ),
        ("Seat belt", "Typical (see Figure 4)".to_string()),
        ("Passenger weight", passenger.to_string()),
        ("Load-limiter setting", ll.to_string()),
        (
            "Ratio of vertical to horizontal acceleration",
            quo.to_string(),
        ),
        ("Additional input conditions", column.to_string()),
    ];
    if asterisk {
        rows.push((
            "*",
            "Seat damping coefficients are zero in computer program (here CAY2F = CAY2R = 0)"
                .to_string(),
        ));
    }
    rows
}

/// Time-history figures, one per variable, numbered from `first`.
pub(super) fn time_figures(first: u32, vars: &[usize], runs: &[usize]) -> Vec<Figure> {
    vars.iter()
        .enumerate()
        .map(|(k, &v)| Figure {
            number: first + k as u32,
            caption: format!("{} Versus Time", DesignVariables::TABLE[v].caption),
            variable: v,
            plot: Plot::Time {
                runs: runs.to_vec(),
            },
        })
        .collect()
}

/// "Maximum … Versus …" figures, one per variable, numbered from `first`.
pub(super) fn maxima_figures(
    first: u32,
    vars: &[usize],
    x: XQuantity,
    families: &[(String, Vec<usize>)],
) -> Vec<Figure> {
    let versus = match x {
        XQuantity::RiseTime => "Rise Time",
        _ => "Load-Limiter Setting",
    };
    vars.iter()
        .enumerate()
        .map(|(k, &v)| Figure {
            number: first + k as u32,
            caption: format!(
                "Maximum {} Versus {versus}",
                DesignVariables::TABLE[v].caption
            ),
            variable: v,
            plot: Plot::Maxima {
                x,
                families: families.to_vec(),
            },
        })
        .collect()
}

// ------------------------------------------------------------- shared checks

/// "the maximum X of run b is about `target`" (±15 %).
pub(super) fn about_check(run: usize, label: &str, v: usize, target: f64) -> Check {
    Check::new(
        format!(
            "maximum {} of {label} is about {} (±15 %: {}–{})",
            words(v),
            fmt_v(target, v),
            fmt_v(target * (1.0 - ABOUT), v),
            fmt_v(target * (1.0 + ABOUT), v)
        ),
        move |w| {
            let x = w.mag(run, v)?;
            Some(Outcome {
                pass: within(x, target, ABOUT),
                ours: fmt_v(x, v),
            })
        },
    )
}

/// "the other runs about the same as the reference in v" (±`tol`).
pub(super) fn same_check(
    names: &str,
    reference: usize,
    others: Vec<usize>,
    v: usize,
    tol: f64,
    how: &'static str,
) -> Check {
    Check::new(
        format!(
            "maximum {} of {names} within ±{:.0} % ({how})",
            words(v),
            100.0 * tol
        ),
        move |w| {
            let r = w.mag(reference, v)?;
            let xs = all_some(others.iter().map(|&i| w.mag(i, v)))?;
            let parts: Vec<String> =
                std::iter::once(format!("{} {}", w.label(reference), fmt_v(r, v)))
                    .chain(others.iter().zip(&xs).map(|(&i, x)| {
                        format!(
                            "{} {} ({:+.0} %)",
                            w.label(i),
                            fmt_v(*x, v),
                            100.0 * (x / r - 1.0)
                        )
                    }))
                    .collect();
            Some(Outcome {
                pass: xs.iter().all(|x| within(*x, r, tol)),
                ours: parts.join("; "),
            })
        },
    )
}

/// "the short pulse `early` results in early peak values in all design variables".
pub(super) fn early_peaks_check(early: usize, others: Vec<usize>) -> Check {
    Check::new(
        "for each of the eight design variables, the maximum with the 40 G pulse comes earlier than with the other pulses of the group",
        move |w| {
            let mut late = Vec::new();
            for v in var::EIGHT {
                let te = w.t(early, v)?;
                let tmin = all_some(others.iter().map(|&i| w.t(i, v)))?
                    .into_iter()
                    .fold(f64::INFINITY, f64::min);
                if te >= tmin {
                    late.push(format!("{} {:.3} s vs {:.3} s", words(v), te, tmin));
                }
            }
            Some(Outcome {
                pass: late.is_empty(),
                ours: if late.is_empty() {
                    "earlier in all eight".into()
                } else {
                    format!(
                        "earlier in {} of 8; not in: {}",
                        8 - late.len(),
                        late.join(", ")
                    )
                },
            })
        },
    )
}

/// The 40 G pulse's maximum on its primary peak, the 20 G pulse's on a secondary.
pub(super) fn primary_secondary_check(forty: usize, twenty: usize) -> Check {
    Check::new(
        "the maximum pelvic deceleration of the 40 G pulse is on a primary peak, that of the 20 G pulse on a secondary peak (criterion in the vocabulary)",
        move |w| {
            let a = peak_kind(w, forty, var::PELVIS_G)?;
            let b = peak_kind(w, twenty, var::PELVIS_G)?;
            Some(Outcome {
                pass: !a && b,
                ours: format!(
                    "{}: {}; {}: {}",
                    w.label(forty),
                    kind_word(a),
                    w.label(twenty),
                    kind_word(b)
                ),
            })
        },
    )
}
