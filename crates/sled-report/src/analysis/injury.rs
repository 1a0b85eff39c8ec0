//! Injury numbers and limits: the head accelerometers' resultant and HIC, and every peak
//! checked against the test's configured limit (with the seat and belt loads that have none
//! stated as such).

use sled_analysis::curve::{Curve, PeakKind, peak};
use sled_analysis::injury::{Limit, check_limit, hic15, hic36, resultant};
use sled_config::SimOutput;
use sled_record::SignalKind;

use super::report::{ChannelReport, HicReport, HicValue, LimitReport, PeakInfo, UnlimitedLoad};
use super::{Aligned, Curves, ReportOptions, Simulations, peak_in};
use crate::shot::{Channel, Shot};
use crate::signal::Prepared;

/// A head accelerometer component: (direction letter, channel).
fn head_components(shot: &Shot) -> Vec<(char, &Channel)> {
    shot.of_kind(SignalKind::Measured)
        .filter_map(|c| {
            if let Some(code) = c.iso_mme().filter(|code| code.len() == 16) {
                let b = code.as_bytes();
                if &code[2..6] == "HEAD" && &code[12..14] == "AC" {
                    return Some((char::from(b[14]).to_ascii_uppercase(), c));
                }
                return None;
            }
            let name = c.name.to_ascii_lowercase();
            let dir = name.strip_prefix("head_accel_")?;
            let d = dir.chars().next()?.to_ascii_uppercase();
            (dir.len() == 1 && "XYZR".contains(d) && c.unit == "g").then_some((d, c))
        })
        .collect()
}

pub(super) fn head_injury(
    shot: &Shot,
    curves: &Curves,
    t0: f64,
    eval_end_s: f64,
    _options: &ReportOptions,
    notes: &mut Vec<String>,
) -> Option<(HicReport, Aligned)> {
    let comps = head_components(shot);
    if comps.is_empty() {
        return None;
    }
    let get = |c: &Channel| curves.measured.get(&c.name);
    let (names, cfc, times, values): (Vec<String>, Option<f64>, Vec<f64>, Vec<f64>) =
        if let Some((_, r)) = comps.iter().find(|(d, _)| *d == 'R') {
            let a = get(r)?;
            (
                vec![r.name.clone()],
                a.prepared.cfc,
                a.prepared.time_s.clone(),
                a.prepared.values.iter().map(|v| v.abs()).collect(),
            )
        } else {
            // The components on the first one's time base.
            let parts: Vec<(&Channel, &Aligned)> = comps
                .iter()
                .filter(|(d, _)| "XYZ".contains(*d))
                .filter_map(|(_, c)| get(c).map(|a| (*c, a)))
                .collect();
            let (_, base) = parts.first()?;
            let t = base.prepared.time_s.clone();
            let mut on_base: Vec<Vec<f64>> = Vec::new();
            for (_, a) in &parts {
                let c = a.curve()?;
                on_base.push(t.iter().map(|&x| c.value_at(x).unwrap_or(0.0)).collect());
            }
            while on_base.len() < 3 {
                on_base.push(vec![0.0; t.len()]);
            }
            let r = resultant(&on_base[0], &on_base[1], &on_base[2]).ok()?;
            (
                parts.iter().map(|(c, _)| c.name.clone()).collect(),
                base.prepared.cfc,
                t,
                r,
            )
        };
    let from = t0 - 0.01;
    let to = t0 + eval_end_s;
    let lo = times.partition_point(|&x| x < from);
    let hi = times.partition_point(|&x| x <= to);
    if hi <= lo + 2 {
        notes.push("HIC: the head accelerometers do not cover the pulse".into());
        return None;
    }
    let (tw, vw) = (&times[lo..hi], &values[lo..hi]);
    let curve = Curve::new(tw, vw).ok()?;
    let (h15, h36) = match (hic15(curve), hic36(curve)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            notes.push(format!("HIC could not be computed: {e}"));
            return None;
        }
    };
    let p = peak(curve, PeakKind::Max);
    let hv = |h: sled_analysis::Hic| HicValue {
        value: h.value,
        t1_ms: (h.t1_s - t0) * 1e3,
        t2_ms: (h.t2_s - t0) * 1e3,
    };
    let rate = 1.0 / (times[1] - times[0]);
    Some((
        HicReport {
            channels: names,
            cfc,
            peak_resultant_g: p.value,
            peak_time_ms: (p.time_s - t0) * 1e3,
            hic15: hv(h15),
            hic36: hv(h36),
        },
        Aligned {
            prepared: Prepared {
                time_s: times,
                values,
                rate_hz: rate,
                cfc,
                notes: Vec::new(),
                filled_spans_s: Vec::new(),
            },
            zero_s: t0,
        },
    ))
}

/// The SI unit `sled-config` hands a limit out in, for each output.
fn si_unit(output: SimOutput) -> &'static str {
    use sled_units::Dimension;
    let d = output.dimension();
    if d == Dimension::FORCE {
        "N"
    } else if d == Dimension::LENGTH {
        "m"
    } else if d == Dimension::ACCELERATION {
        "m/s^2"
    } else {
        "m/s"
    }
}

/// The seat and belt loads the report always states with their limits.
const LOAD_OUTPUTS: [SimOutput; 5] = [
    SimOutput::BeltLoad,
    SimOutput::FrontLegVertical,
    SimOutput::RearLegVertical,
    SimOutput::HorizontalSeat,
    SimOutput::HarnessLoad,
];

pub(super) fn limits(
    shot: &Shot,
    sims: &Simulations<'_>,
    curves: &Curves,
    channels: &[ChannelReport],
    eval_end_s: f64,
    notes: &mut Vec<String>,
) -> (Vec<LimitReport>, Vec<UnlimitedLoad>) {
    let configured = shot
        .test
        .as_ref()
        .map(|t| t.limits.clone())
        .unwrap_or_default();
    let mut out = Vec::new();
    let mut unlimited = Vec::new();
    let mut outputs: Vec<SimOutput> = configured.keys().copied().collect();
    for o in LOAD_OUTPUTS {
        if !outputs.contains(&o) {
            outputs.push(o);
        }
    }
    for output in outputs {
        let name = output.name();
        // Measured channels compared with this output, then both simulations.
        let mut sources: Vec<(String, String, &Aligned)> = Vec::new();
        for ch in channels.iter().filter(|c| c.sim.as_deref() == Some(name)) {
            if let Some(a) = curves.measured.get(&ch.name) {
                sources.push((format!("measured {}", ch.name), ch.unit.clone(), a));
            }
        }
        for (run, _) in &sims.runs {
            if let (Some(a), Some(c)) = (
                curves.simulated.get(&(run.to_string(), name.to_string())),
                sims.channel(run, name),
            ) {
                sources.push((run.to_string(), c.unit.clone(), a));
            }
        }
        for (source, unit, a) in sources {
            let Some(p) = peak_in(a, 0.0, eval_end_s) else {
                continue;
            };
            let Some(limit_si) = configured.get(&output) else {
                unlimited.push(UnlimitedLoad {
                    output: name.to_string(),
                    source,
                    unit,
                    peak: p,
                });
                continue;
            };
            let limit = match sled_units::convert_value(*limit_si, si_unit(output), &unit) {
                Ok(l) => l,
                Err(e) => {
                    notes.push(format!(
                        "limit on {name} cannot be applied to {source} [{unit}]: {e}"
                    ));
                    continue;
                }
            };
            let t = &a.prepared.time_s;
            let lo = t.partition_point(|&x| x - a.zero_s < 0.0);
            let hi = t.partition_point(|&x| x - a.zero_s <= eval_end_s);
            let Ok(curve) = Curve::new(&t[lo..hi], &a.prepared.values[lo..hi]) else {
                continue;
            };
            match check_limit(curve, &Limit::magnitude(limit)) {
                Ok(check) => {
                    let worst = [check.upper, check.lower]
                        .into_iter()
                        .flatten()
                        .min_by(|x, y| x.margin.total_cmp(&y.margin));
                    if let Some(side) = worst {
                        out.push(LimitReport {
                            output: name.to_string(),
                            source,
                            unit,
                            limit: limit.abs(),
                            peak: PeakInfo {
                                value: side.peak.value,
                                time_ms: (side.peak.time_s - a.zero_s) * 1e3,
                            },
                            margin: side.margin,
                            margin_pct: side.margin_pct,
                            passed: check.passed,
                        });
                    }
                }
                Err(e) => notes.push(format!("limit on {name} for {source}: {e}")),
            }
        }
    }
    (out, unlimited)
}
