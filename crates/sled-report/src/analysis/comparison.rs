//! One measured channel against one simulated output: units converted, the value at rest
//! removed for a zeroed channel, filtered with the measured channel's class where the rate
//! allows, peaks and the ISO/TS 18571 rating over the evaluation interval.

use sled_analysis::compare::{CompareOptions, compare_channel};

use super::report::{ComparisonInfo, PeakInfo, RatingInfo};
use super::{Aligned, ReportOptions};
use crate::shot::Channel;
use crate::signal::prepare;

/// One measured channel against one simulated output.
/// How a simulated value reads on a measured channel: `value · factor −
/// rest`, with the unit's factor and, for a channel zeroed before the shot
/// (it measures the change from rest), the simulation's value at rest
/// (its first finite sample) in the channel's unit.
pub(super) fn channel_scale(
    measured: &Channel,
    sim: &Channel,
) -> std::result::Result<(f64, f64), String> {
    let factor = sled_units::convert_value(1.0, &sim.unit, &measured.unit).map_err(|e| {
        format!(
            "{} [{}] cannot be compared with [{}]: {e}",
            sim.name, sim.unit, measured.unit
        )
    })?;
    let rest = if measured.zero_offset().is_some() {
        sim.values
            .iter()
            .copied()
            .find(|v| v.is_finite())
            .unwrap_or(0.0)
            * factor
    } else {
        0.0
    };
    Ok((factor, rest))
}

/// A simulated curve as the measured channel `m` reads it
/// ([`channel_scale`]), filtered with the channel's CFC, on `sim_zero_s`.
pub(super) fn as_measured(
    measured: &Channel,
    m: &Aligned,
    sim: &Channel,
    sim_zero_s: f64,
    run: &str,
    options: &ReportOptions,
) -> std::result::Result<Aligned, String> {
    let (factor, rest) = channel_scale(measured, sim)?;
    let converted: Vec<f64> = sim.values.iter().map(|v| v * factor - rest).collect();
    if converted.iter().all(|v| !v.is_finite() || *v == 0.0) {
        return Err(format!(
            "the {run}'s {} is zero throughout (not part of this test's simulation, e.g. no harness): not rated",
            sim.name
        ));
    }
    let prepared = prepare(
        &format!("{run} {}", sim.name),
        &sim.time_s,
        &converted,
        m.prepared.cfc,
        &options.filter,
    )
    .ok_or_else(|| format!("the {run}'s {} has fewer than 3 samples", sim.name))?;
    Ok(Aligned {
        prepared,
        zero_s: sim_zero_s,
    })
}

pub(super) fn compare(
    measured: &Channel,
    m: &Aligned,
    sim: &Channel,
    sim_zero_s: f64,
    eval_end_s: f64,
    run: &str,
    options: &ReportOptions,
) -> std::result::Result<(ComparisonInfo, Aligned), String> {
    let (_, rest) = channel_scale(measured, sim)?;
    let s = as_measured(measured, m, sim, sim_zero_s, run, options)?;
    let (Some(mc), Some(sc)) = (m.curve(), s.curve()) else {
        return Err("a curve is not finite".into());
    };
    let compare_options = CompareOptions {
        interval_s: Some((0.0, eval_end_s)),
        ..CompareOptions::default()
    };
    let r =
        compare_channel(mc, m.zero_s, sc, s.zero_s, &compare_options).map_err(|e| e.to_string())?;
    let step_ms = r.time_base.step_s * 1e3;
    let shift_ms = match r.rating.shift_direction {
        sled_analysis::iso18571::ShiftDirection::None => 0.0,
        sled_analysis::iso18571::ShiftDirection::ComparisonEarlier => {
            r.rating.shift_samples as f64 * step_ms
        }
        sled_analysis::iso18571::ShiftDirection::ComparisonLater => {
            -(r.rating.shift_samples as f64) * step_ms
        }
    };
    let info = ComparisonInfo {
        simulation: run.to_string(),
        output: sim.name.clone(),
        measured_peak: PeakInfo {
            value: r.measured_peak.value,
            time_ms: r.measured_peak.time_s * 1e3,
        },
        simulated_peak: PeakInfo {
            value: r.simulated_peak.value,
            time_ms: r.simulated_peak.time_s * 1e3,
        },
        peak_difference_pct: r.peak_difference_pct,
        peak_time_difference_ms: r.peak_time_difference_s * 1e3,
        rest_value_removed: rest,
        simulated_cfc: s.prepared.cfc,
        rating: RatingInfo {
            corridor: r.rating.corridor,
            phase: r.rating.phase,
            magnitude: r.rating.magnitude,
            slope: r.rating.slope,
            total: r.rating.total,
            grade: r.rating.grade,
            phase_shift_ms: shift_ms,
        },
        interval_ms: (r.time_base.start_s * 1e3, r.time_base.end_s() * 1e3),
    };
    Ok((info, s))
}
