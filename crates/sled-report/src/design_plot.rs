//! The plots of `sledctl design head-impact --plot`: an impact's
//! deceleration history, a cushion's limit lines (Figures 157/158), and the
//! report's design curves, drawn from `sled_design::tools`' results.

use sled_design::tools::{Curve, Impact, Limit, LimitLines};

use crate::plot::{LineChart, Series};

/// The deceleration history of `impact`, its average and the tolerance at
/// its duration, against time in ms.
pub fn impact_chart(impact: &Impact) -> LineChart {
    let ms = |t: f64| 1e3 * t;
    let s = impact.result.summary;
    let tau = ms(s.pulse_duration_s);
    LineChart::new(
        format!(
            "Head impact: {}, {} in, k = {}, {} in/s",
            impact.setup.foam_name(),
            impact.cushion.thickness_in,
            impact.setup.head.mass_parameter_k,
            impact.velocity_in_s
        ),
        "time (ms)",
        "deceleration (G)",
    )
    .with_series(Series::solid(
        "deceleration",
        impact
            .result
            .samples
            .iter()
            .map(|p| (ms(p.time_s), p.decel_g))
            .collect(),
    ))
    .with_series(Series::dashed(
        "average",
        vec![(0.0, s.average_decel_g), (tau, s.average_decel_g)],
    ))
    .with_series(Series::dashed(
        "tolerance at this duration",
        vec![(0.0, s.tolerance_g), (tau, s.tolerance_g)],
    ))
}

/// The limit lines around `limit`'s cushion, the cushion's thickness and,
/// when given, the head velocity.
pub fn limit_chart(limit: &Limit, lines: LimitLines, velocity_in_s: Option<f64>) -> LineChart {
    let l = limit.thickness_in;
    let top = lines
        .strain
        .iter()
        .chain(&lines.tolerance)
        .map(|p| p.1)
        .fold(0.0, f64::max);
    let mut chart = LineChart::new(
        format!(
            "Limiting velocity (Figs. 157/158): {}, k = {}",
            limit.setup.foam_name(),
            limit.setup.head.mass_parameter_k
        ),
        "original foam thickness (in)",
        "initial head velocity (in/s)",
    )
    .with_series(Series::solid("strain limit", lines.strain))
    .with_series(Series::solid("tolerance limit", lines.tolerance))
    .with_series(Series::dashed(
        format!("{l} in cushion"),
        vec![(l, 0.0), (l, top)],
    ));
    if let Some(v) = velocity_in_s {
        chart = chart.with_series(Series::dashed(
            format!("head velocity {v} in/s"),
            vec![(0.0, v), (3.0 * l, v)],
        ));
    }
    chart
}

/// A design curve's lines under its title and axes.
pub fn curve_chart(curve: &Curve) -> LineChart {
    let mut chart = LineChart::new(curve.title.clone(), curve.x_label, curve.y_label);
    for line in &curve.data.lines {
        chart = chart.with_series(Series::solid(line.label.clone(), line.points.clone()));
    }
    chart
}
