//! The report's figures: Figures 9–13 of TR 67-17 for this shot (sled
//! acceleration, front-leg vertical, horizontal seat, rear-leg vertical and
//! seat-belt load, measured against simulated), every other measured
//! channel, the head resultant with its HIC intervals, and the design
//! variables of both simulations. Measured curves are dashed, simulated
//! solid; time is in ms after each curve's own time zero. Where a measured
//! curve was filled by interpolation across missing samples, the span is
//! shaded (orange) under it, with the count in the legend: a filled peak
//! must never look measured.

use crate::analysis::{Aligned, Curves, Figure, Report, ReportOptions, Simulations};
use crate::plot::{LineChart, Rgb, Series};
use crate::shot::Shot;
use crate::signal::thin;
use sled_record::shot as layout;

/// Points per series at most (min/max thinning keeps the peaks).
const MAX_POINTS: usize = 1600;

const MEASURED: Rgb = Rgb(0, 0, 0);
const PREDICTION: Rgb = Rgb(31, 119, 180);
const RERUN: Rgb = Rgb(214, 39, 40);
const COMMAND: Rgb = Rgb(31, 119, 180);
const TARGET: Rgb = Rgb(44, 160, 44);
const FILLED: Rgb = Rgb(255, 127, 14);

/// The report's Figures 10–13: simulator output, figure number, title.
pub const REPORT_FIGURES: [(&str, u32, &str); 4] = [
    ("front_leg_vertical", 10, "Front-leg vertical load"),
    ("horizontal_seat", 11, "Horizontal seat load"),
    ("rear_leg_vertical", 12, "Rear-leg vertical load"),
    ("belt_load", 13, "Seat-belt load"),
];

fn points(a: &Aligned, from_ms: f64, to_ms: f64) -> Vec<(f64, f64)> {
    let from_s = a.zero_s + from_ms / 1e3;
    let to_s = a.zero_s + to_ms / 1e3;
    thin(
        &a.prepared.time_s,
        &a.prepared.values,
        from_s,
        to_s,
        MAX_POINTS,
    )
    .into_iter()
    .map(|(t, v)| ((t - a.zero_s) * 1e3, v))
    .collect()
}

/// The shaded spans of a measured curve filled across missing samples, in
/// the frame (ms after its time zero); `None` without any.
fn filled_bands(name: &str, a: &Aligned, from_ms: f64, to_ms: f64) -> Option<Series> {
    let spans: Vec<(f64, f64)> = a
        .prepared
        .filled_spans_s
        .iter()
        .map(|(f, t)| ((f - a.zero_s) * 1e3, (t - a.zero_s) * 1e3))
        .filter(|(f, t)| *t >= from_ms && *f <= to_ms)
        .collect();
    if spans.is_empty() {
        return None;
    }
    let dt_ms = 1e3 / a.prepared.rate_hz;
    let missing: f64 = spans
        .iter()
        .map(|(f, t)| ((t - f) / dt_ms).round() - 1.0)
        .sum();
    Some(
        Series::bands(
            format!("{name}: interpolated across {missing:.0} missing samples"),
            spans,
        )
        .color(FILLED),
    )
}

fn cfc_text(a: &Aligned) -> String {
    match a.prepared.cfc {
        Some(c) => format!("CFC {c}"),
        None => "unfiltered".into(),
    }
}

struct Frame<'a> {
    test_id: &'a str,
    pulse: &'a str,
    from_ms: f64,
    to_ms: f64,
}

impl Frame<'_> {
    fn chart(&self, title: &str, y_label: &str) -> LineChart {
        LineChart::new(
            format!("{title} — {}, pulse {}", self.test_id, self.pulse),
            "time after time zero (ms)",
            y_label,
        )
        .with_x_range(self.from_ms, self.to_ms)
    }

    fn add(&self, chart: LineChart, series: Series) -> LineChart {
        if series.points.is_empty() {
            chart
        } else {
            chart.with_series(series)
        }
    }
}

fn run_label(run: &str) -> &str {
    match run {
        "prediction" => "prediction (command pulse)",
        "lockstep" => "lockstep (measured pulse)",
        "replay" => "replay (measured pulse, replay parameters)",
        other => other,
    }
}

fn run_color(run: &str) -> Rgb {
    if run == "prediction" {
        PREDICTION
    } else {
        RERUN
    }
}

/// Builds every figure of the report.
pub(crate) fn figures(
    shot: &Shot,
    report: &Report,
    curves: &Curves,
    sims: &Simulations<'_>,
    options: &ReportOptions,
) -> Vec<Figure> {
    let frame = Frame {
        test_id: &shot.spec.test_id,
        pulse: &shot.spec.pulse,
        from_ms: -options.plot_before_s * 1e3,
        to_ms: report.time_zero.evaluation_end_ms,
    };
    let runs: Vec<&'static str> = sims.runs.iter().map(|(r, _)| *r).collect();
    let mut out = Vec::new();
    let mut drawn: Vec<String> = Vec::new();

    // Figure 9: sled acceleration, measured against the pulses the simulations ran on.
    {
        let mut chart = frame.chart("Fig. 9: sled acceleration", "sled acceleration (g)");
        if let Some(m) = curves.measured.get(layout::SLED_ACCEL) {
            chart = frame.add(
                chart,
                Series::dashed(
                    format!("measured ({})", cfc_text(m)),
                    points(m, frame.from_ms, frame.to_ms),
                )
                .color(MEASURED),
            );
            if let Some(b) = filled_bands("measured", m, frame.from_ms, frame.to_ms) {
                chart = frame.add(chart, b);
            }
            drawn.push(layout::SLED_ACCEL.to_string());
        }
        if let Some(c) = curves.command.get(layout::COMMAND_ACCEL) {
            chart = frame.add(
                chart,
                Series::solid(
                    "command (the prediction's input)",
                    points(c, frame.from_ms, frame.to_ms),
                )
                .color(COMMAND),
            );
        }
        if let Some(c) = curves.command.get(layout::TARGET_ACCEL) {
            chart = frame.add(
                chart,
                Series::solid("target pulse", points(c, frame.from_ms, frame.to_ms)).color(TARGET),
            );
        }
        push(
            &mut out,
            "fig09_sled_accel",
            chart,
            "Sled acceleration: measured (dashed, the lockstep simulation's input) against the command pulse the prediction ran on and the target pulse (solid), each from its own time zero.",
        );
    }

    // Figures 10–13.
    for (output, number, title) in REPORT_FIGURES {
        let measured = report
            .channels
            .iter()
            .find(|c| c.sim.as_deref() == Some(output));
        let id = format!("fig{number}_{output}");
        let chart = match measured {
            Some(ch) => {
                drawn.push(ch.name.clone());
                channel_chart(
                    &frame,
                    &format!("Fig. {number}: {}", title.to_lowercase()),
                    &ch.name,
                    &ch.unit,
                    ch.sim_sign,
                    curves,
                    &runs,
                )
            }
            None => {
                let unit = report
                    .design_variables
                    .iter()
                    .find(|d| d.name == output)
                    .map(|d| d.unit.clone())
                    .unwrap_or_default();
                let mut chart = frame.chart(
                    &format!(
                        "Fig. {number}: {} (no measured channel)",
                        title.to_lowercase()
                    ),
                    &format!("{output} ({unit})"),
                );
                for run in &runs {
                    if let Some(a) = curves.simulated.get(&(run.to_string(), output.to_string())) {
                        chart = frame.add(
                            chart,
                            Series::solid(run_label(run), points(a, frame.from_ms, frame.to_ms))
                                .color(run_color(run)),
                        );
                    }
                }
                chart
            }
        };
        push(
            &mut out,
            &id,
            chart,
            &format!(
                "{title}: measured (dashed, filtered with its CFC) against the prediction and the simulation on the measured pulse (solid), each from its own time zero."
            ),
        );
    }

    // What drives each headline peak of the prediction: a tornado chart.
    if let Some(meta) = &report.corridor {
        for (output, title) in TORNADO_PEAKS {
            if let Some(chart) = tornado(meta, output, title, &frame) {
                push(
                    &mut out,
                    &format!("tornado_{output}"),
                    chart,
                    &format!(
                        "{title}: what drives the predicted peak — Spearman's rank correlation of each uncertain reading with the peak over the corridor's {} samples (seed {}); red raises it, blue lowers it.",
                        meta.samples, meta.seed
                    ),
                );
            }
        }
    }

    // Every other measured channel.
    for ch in &report.channels {
        if drawn.contains(&ch.name) {
            continue;
        }
        let mut chart = channel_chart(
            &frame,
            &ch.name,
            &ch.name,
            &ch.unit,
            ch.sim_sign,
            curves,
            &runs,
        );
        let command = match ch.name.as_str() {
            layout::SLED_VELOCITY => Some(layout::COMMAND_VELOCITY),
            layout::SLED_POSITION => Some(layout::COMMAND_POSITION),
            _ => None,
        };
        if let Some(c) = command.and_then(|c| curves.command.get(c)) {
            chart = frame.add(
                chart,
                Series::solid("command", points(c, frame.from_ms, frame.to_ms)).color(COMMAND),
            );
        }
        push(
            &mut out,
            &format!("ch_{}", ch.name),
            chart,
            &format!(
                "{} ({}): measured (dashed){}.",
                ch.name,
                ch.unit,
                if ch.sim.is_some() {
                    " against the simulations (solid)"
                } else {
                    ""
                }
            ),
        );
    }

    // Head resultant with the HIC intervals.
    if let (Some(a), Some(h)) = (&curves.head_resultant, &report.hic) {
        let mut chart = frame.chart("Head resultant acceleration", "resultant acceleration (g)");
        chart = frame.add(
            chart,
            Series::dashed(
                format!("measured resultant ({})", cfc_text(a)),
                points(a, frame.from_ms, frame.to_ms),
            )
            .color(MEASURED),
        );
        let top = h.peak_resultant_g;
        for (label, v, color) in [("HIC15", &h.hic15, PREDICTION), ("HIC36", &h.hic36, TARGET)] {
            let box_points = vec![
                (v.t1_ms, 0.0),
                (v.t1_ms, top),
                (v.t2_ms, top),
                (v.t2_ms, 0.0),
            ];
            chart = frame.add(
                chart,
                Series::solid(
                    format!(
                        "{label} = {:.0} ({:.1}–{:.1} ms)",
                        v.value, v.t1_ms, v.t2_ms
                    ),
                    box_points,
                )
                .color(color),
            );
        }
        push(
            &mut out,
            "head_resultant",
            chart,
            "Head resultant acceleration (dashed) with the HIC15 and HIC36 intervals.",
        );
    }

    // Design variables of the simulations.
    for dv in &report.design_variables {
        let mut chart = frame.chart(
            &format!("Simulation: {}", dv.name),
            &format!("{} ({})", dv.name, dv.unit),
        );
        for run in &runs {
            if let Some(a) = curves.simulated.get(&(run.to_string(), dv.name.clone())) {
                chart = frame.add(
                    chart,
                    Series::solid(run_label(run), points(a, frame.from_ms, frame.to_ms))
                        .color(run_color(run)),
                );
            }
        }
        push(
            &mut out,
            &format!("dv_{}", dv.name),
            chart,
            &format!(
                "Design variable {} ({}) of the prediction and of the simulation on the measured pulse.",
                dv.name, dv.unit
            ),
        );
    }
    out
}

/// The peaks that get a tornado chart: Figures 10–13's and the pelvis's.
const TORNADO_PEAKS: [(&str, &str); 5] = [
    ("front_leg_vertical", "Front-leg vertical load"),
    ("horizontal_seat", "Horizontal seat load"),
    ("rear_leg_vertical", "Rear-leg vertical load"),
    ("belt_load", "Seat-belt load"),
    ("pelvis_decel", "Pelvis deceleration"),
];

/// A tornado chart of one predicted peak's drivers, most influential at the
/// top; `None` when no input moves it (a band of no width).
fn tornado(
    meta: &layout::CorridorMeta,
    output: &str,
    title: &str,
    frame: &Frame<'_>,
) -> Option<LineChart> {
    let peak = meta.design_peak(output)?;
    let drivers: Vec<&layout::CorridorDriver> =
        peak.drivers.iter().filter(|d| d.index != 0.0).collect();
    if drivers.is_empty() {
        return None;
    }
    let n = drivers.len();
    // Tick k from the bottom names the (n - k)th most influential input.
    let names: Vec<String> = (0..n).map(|k| drivers[n - 1 - k].code.clone()).collect();
    let mut chart = LineChart::new(
        format!(
            "Tornado: predicted {} peak — {}, pulse {}",
            title.to_lowercase(),
            frame.test_id,
            frame.pulse
        ),
        "Spearman rank correlation with the peak (−1 to 1)",
        "uncertain reading",
    )
    .with_x_range(-1.0, 1.0)
    .with_y_range(-0.6, n as f64 - 0.4)
    .with_y_names(names);
    let (raise, lower): (Vec<_>, Vec<_>) = drivers
        .iter()
        .enumerate()
        .map(|(r, d)| (d.index, (n - 1 - r) as f64))
        .partition(|(x, _)| *x > 0.0);
    if !raise.is_empty() {
        chart = chart.with_series(Series::bars("raises the peak", raise).color(RERUN));
    }
    if !lower.is_empty() {
        chart = chart.with_series(Series::bars("lowers the peak", lower).color(PREDICTION));
    }
    Some(chart)
}

fn channel_chart(
    frame: &Frame<'_>,
    title: &str,
    name: &str,
    unit: &str,
    sign: f64,
    curves: &Curves,
    runs: &[&'static str],
) -> LineChart {
    let y = if sign < 0.0 {
        format!("−{name} ({unit})")
    } else {
        format!("{name} ({unit})")
    };
    let mut chart = frame.chart(title, &y);
    // The corridor first, so the curves are drawn over it.
    if let Some((lo, hi)) = curves.corridor.get(name) {
        chart = frame.add(
            chart,
            Series::area(
                "prediction corridor (90 % band)",
                &points(lo, frame.from_ms, frame.to_ms),
                &points(hi, frame.from_ms, frame.to_ms),
            )
            .color(PREDICTION),
        );
    }
    if let Some(m) = curves.measured.get(name) {
        let label = if sign < 0.0 {
            format!("measured, sign reversed ({})", cfc_text(m))
        } else {
            format!("measured ({})", cfc_text(m))
        };
        chart = frame.add(
            chart,
            Series::dashed(label, points(m, frame.from_ms, frame.to_ms)).color(MEASURED),
        );
        if let Some(b) = filled_bands("measured", m, frame.from_ms, frame.to_ms) {
            chart = frame.add(chart, b);
        }
    }
    for run in runs {
        if let Some(a) = curves.compared.get(&(run.to_string(), name.to_string())) {
            chart = frame.add(
                chart,
                Series::solid(run_label(run), points(a, frame.from_ms, frame.to_ms))
                    .color(run_color(run)),
            );
        }
    }
    chart
}

fn push(out: &mut Vec<Figure>, id: &str, chart: LineChart, caption: &str) {
    if chart.series.iter().all(|s| s.points.is_empty()) {
        return;
    }
    out.push(Figure {
        id: id.to_string(),
        title: chart.title.clone(),
        caption: caption.to_string(),
        chart,
    });
}
