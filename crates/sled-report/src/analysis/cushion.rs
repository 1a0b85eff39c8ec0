//! The Chapter 4 check: the head velocities of the simulations against the chosen seat-back
//! cushion's limiting velocity.

use sled_config::SimOutput;
use sled_design::head_impact::{
    Cushion, CushionCheck, FoamCurve, Head, ImpactSettings, TABLE_VII, check_head_velocity,
};

use super::report::{ChannelReport, HeadCheck, HeadImpactReport, PeakInfo};
use super::{Curves, ReportOptions, Simulations, peak_in};
use crate::error::{ReportError, Result};

pub(super) fn head_impact(
    sims: &Simulations<'_>,
    curves: &Curves,
    channels: &[ChannelReport],
    eval_end_s: f64,
    options: &ReportOptions,
    notes: &mut Vec<String>,
) -> Result<Option<HeadImpactReport>> {
    let name = SimOutput::HeadVelocity.name();
    let mut velocities: Vec<(String, PeakInfo)> = Vec::new();
    for (run, _) in &sims.runs {
        if let Some(p) = curves
            .simulated
            .get(&(run.to_string(), name.to_string()))
            .and_then(|a| peak_in(a, 0.0, eval_end_s))
        {
            velocities.push((run.to_string(), p));
        }
    }
    for ch in channels.iter().filter(|c| c.sim.as_deref() == Some(name)) {
        if let Some(p) = ch.peak {
            match sled_units::convert_value(p.value, &ch.unit, "in/s") {
                Ok(v) => {
                    velocities.push((format!("measured {}", ch.name), PeakInfo { value: v, ..p }))
                }
                Err(e) => notes.push(format!(
                    "{}: head velocity in [{}] not usable: {e}",
                    ch.name, ch.unit
                )),
            }
        }
    }
    if velocities.is_empty() {
        return Ok(None);
    }
    let choice = options.cushion;
    let foam = FoamCurve::table_vii(choice.foam).map_err(|e| ReportError::Design {
        context: format!("cushion foam {}", choice.foam),
        cause: e,
    })?;
    let cushion = Cushion::new(foam, choice.thickness_in).map_err(|e| ReportError::Design {
        context: "cushion".into(),
        cause: e,
    })?;
    let head = Head::with_k(choice.head_k).map_err(|e| ReportError::Design {
        context: "head".into(),
        cause: e,
    })?;
    let settings = ImpactSettings::default();
    let mut checks = Vec::new();
    let mut limits_seen: Option<CushionCheck> = None;
    for (source, p) in velocities {
        let v = p.value.abs();
        if v.is_nan() || v <= 0.0 {
            notes.push(format!(
                "head velocity of the {source} is zero: not checked"
            ));
            continue;
        }
        let check = check_head_velocity(v, &cushion, &head, &settings).map_err(|e| {
            ReportError::Design {
                context: format!("head velocity check ({source})"),
                cause: e,
            }
        })?;
        checks.push(HeadCheck {
            source,
            head_velocity_in_s: v,
            time_ms: p.time_ms,
            exceeds: check.exceeds,
            margin_in_s: check.margin_in_s,
        });
        limits_seen = Some(check);
    }
    let Some(l) = limits_seen else {
        return Ok(None);
    };
    let description = TABLE_VII
        .iter()
        .find(|f| f.number == choice.foam)
        .map(|f| f.description.to_string())
        .unwrap_or_default();
    Ok(Some(HeadImpactReport {
        foam: choice.foam,
        foam_description: description,
        thickness_in: choice.thickness_in,
        head_weight_lb: head.weight_lb,
        head_k: choice.head_k,
        strain_limit_velocity_in_s: l.limits.strain_limit_velocity_in_s,
        tolerance_limit_velocity_in_s: l.limits.tolerance_limit_velocity_in_s,
        limiting_velocity_in_s: l.limits.limiting_velocity_in_s,
        governed_by: l.limits.governed_by,
        checks,
    }))
}
