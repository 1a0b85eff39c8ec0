//! The numbers of a shot report: time zero, every channel filtered and
//! compared with the prediction and the lockstep simulation (peaks, their
//! difference, the ISO/TS 18571 rating), pulse acceptance, HIC, limits, the
//! Chapter 4 head-velocity check, and what the record says of itself.
//!
//! How the comparison is made (docs/validation.md, "Reports, replay and
//! export"):
//!
//! * every channel is put on a uniform time base (gaps from lost messages
//!   filled linearly, with a note, and drawn dashed in the figures) and filtered with the CFC of its signal
//!   metadata; simulated curves are filtered with the measured channel's
//!   class when their rate allows it (else left as they are, with a note);
//! * time zero is the first crossing of the onset level (0.5 g) on the
//!   filtered sled acceleration: the measured one for measured channels
//!   and for the lockstep simulation (which ran on it, on the same clock),
//!   the command pulse for the prediction (which ran on it);
//! * a channel zeroed before the shot (it has a `zero_offset`) reads the
//!   change from rest, so it is compared with the simulated value minus the
//!   simulated value at rest (the simulator's first sample; the static
//!   weight on a seat leg, for example);
//! * a channel whose `sim_sign` is −1 is compared (and plotted) negated;
//! * the evaluation interval is from time zero to the end of the measured
//!   pulse (its first return below the onset level) plus
//!   [`ReportOptions::after_pulse_s`]; peaks and ratings are taken in it;
//! * the samples missing from each channel are the host's counts in the
//!   record (`sledctl.gaps`: sequence counters and node times, per node
//!   stream), not the grid's: a channel over its rig-file limit makes the
//!   shot's data invalid for acceptance and scoring (the acceptance verdict
//!   is `invalid: N samples missing on X`, never a pass).
//!
//! The parts: `report` (what a [`Report`] holds), `comparison` (one measured channel against
//! one simulated output), `injury` (HIC and the configured limits) and `cushion` (the
//! Chapter 4 head-velocity check); this file holds the options and [`analyze`].

mod comparison;
mod cushion;
mod injury;
mod report;

pub use report::*;

use std::collections::BTreeMap;

use serde::Serialize;
use sled_analysis::cfc::FilterOptions;
use sled_analysis::curve::{Curve, PeakKind, Polarity, TimeZeroRule, peak, time_zero};
use sled_analysis::shot_acceptance::{self};
use sled_record::shot as layout;
use sled_record::{Ending, SignalKind};

use crate::error::Result;
use crate::shot::{Channel, Shot};
use crate::signal::{Prepared, prepare};
use comparison::{as_measured, channel_scale, compare};
use cushion::head_impact;
use injury::{head_injury, limits};

/// The seat-back cushion the head velocity is checked against (Chapter 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CushionChoice {
    /// Table VII foam, 1 to 5.
    pub foam: u32,
    /// Original thickness, in.
    pub thickness_in: f64,
    /// The head-mass parameter k (the report uses 1.0 to 2.0).
    pub head_k: f64,
}

impl Default for CushionChoice {
    /// The report's worked example: foam 3, 6 in, k = 1.5 (about 347 in/s).
    fn default() -> Self {
        CushionChoice {
            foam: 3,
            thickness_in: 6.0,
            head_k: 1.5,
        }
    }
}

/// How a report is computed.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// The onset level of time zero, g (an acceptance rule's own onset
    /// level is used for acceptance).
    pub onset_g: f64,
    /// The CFC filter's conventions and end treatment.
    pub filter: FilterOptions,
    /// The evaluation interval ends this long after the measured pulse, s.
    pub after_pulse_s: f64,
    /// Plots start this long before time zero, s.
    pub plot_before_s: f64,
    pub cushion: CushionChoice,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            onset_g: 0.5,
            filter: FilterOptions::default(),
            after_pulse_s: 0.1,
            plot_before_s: 0.02,
            cushion: CushionChoice::default(),
        }
    }
}

/// A prepared curve with its time zero.
#[derive(Debug, Clone)]
pub(crate) struct Aligned {
    pub(crate) prepared: Prepared,
    pub(crate) zero_s: f64,
}

impl Aligned {
    fn curve(&self) -> Option<Curve<'_>> {
        Curve::new(&self.prepared.time_s, &self.prepared.values).ok()
    }
}

/// The curves the figures are drawn from, kept from the analysis.
#[derive(Debug, Clone, Default)]
pub(crate) struct Curves {
    /// Measured channels by name (sim_sign applied).
    pub(crate) measured: BTreeMap<String, Aligned>,
    /// Simulated design variables by (simulation, name), in the layout's units.
    pub(crate) simulated: BTreeMap<(String, String), Aligned>,
    /// Command channels by name.
    pub(crate) command: BTreeMap<String, Aligned>,
    /// Simulated curves converted for a measured channel: (simulation, channel).
    pub(crate) compared: BTreeMap<(String, String), Aligned>,
    /// The head resultant, if computed.
    pub(crate) head_resultant: Option<Aligned>,
    /// The prediction corridor's 5th and 95th percentile curves as a
    /// measured channel reads them, by channel.
    pub(crate) corridor: BTreeMap<String, (Aligned, Aligned)>,
}

/// The simulations a report compares with: name and channels.
pub(crate) struct Simulations<'a> {
    pub(crate) runs: Vec<(&'static str, Vec<&'a Channel>)>,
    /// The corridor the report judges and draws: the run whose channels
    /// carry its time bands (`<output>_p05`, `<output>_p95`) and its
    /// metadata. A shot's report takes the one recorded on the command
    /// pulse (run `prediction`); a replay its own on the measured pulse.
    pub(crate) corridor: Option<(&'static str, &'a sled_record::shot::CorridorMeta)>,
}

impl<'a> Simulations<'a> {
    pub(crate) fn of_shot(shot: &'a Shot) -> Self {
        Simulations {
            runs: vec![
                (
                    "prediction",
                    shot.of_kind(SignalKind::SimPrediction).collect(),
                ),
                ("lockstep", shot.of_kind(SignalKind::SimLockstep).collect()),
            ],
            corridor: shot.corridor.as_ref().map(|m| ("prediction", m)),
        }
    }

    /// The name of the run on the measured sled acceleration (`lockstep`, or `replay`).
    pub(crate) fn rerun(&self) -> &'static str {
        self.runs
            .iter()
            .map(|(r, _)| *r)
            .find(|r| *r != "prediction")
            .unwrap_or("lockstep")
    }

    fn channel(&self, run: &str, name: &str) -> Option<&'a Channel> {
        self.runs
            .iter()
            .find(|(r, _)| *r == run)
            .and_then(|(_, chans)| chans.iter().copied().find(|c| c.name == name))
    }
}

/// The largest-magnitude sample in `[from_s, to_s]` after `zero_s`, as a peak.
fn peak_in(a: &Aligned, from_s: f64, to_s: f64) -> Option<PeakInfo> {
    let t = &a.prepared.time_s;
    let lo = t.partition_point(|&x| x - a.zero_s < from_s);
    let hi = t.partition_point(|&x| x - a.zero_s <= to_s);
    if lo >= hi {
        return None;
    }
    let c = Curve::new(&t[lo..hi], &a.prepared.values[lo..hi]).ok()?;
    let p = peak(c, PeakKind::MaxAbs);
    Some(PeakInfo {
        value: p.value,
        time_ms: (p.time_s - a.zero_s) * 1e3,
    })
}

/// The first time after the peak that follows `t0` that the curve falls below `level`.
fn pulse_end_s(c: Curve<'_>, t0: f64, level: f64) -> Option<f64> {
    let (t, v) = (c.time_s(), c.values());
    let first = t.partition_point(|&x| x <= t0);
    let mut ip = first;
    for i in first..v.len() {
        if v[i] > v[ip] {
            ip = i;
        }
    }
    (ip + 1..v.len()).find(|&i| v[i] < level).map(|i| t[i])
}

fn ending_info(shot: &Shot) -> EndingInfo {
    let (outcome, reason) = match &shot.ending {
        Ending::Completed => ("completed", None),
        Ending::Aborted { reason } => ("aborted", Some(reason.clone())),
        Ending::Truncated => ("truncated", None),
    };
    EndingInfo {
        outcome: outcome.to_string(),
        reason,
        summary: shot.integrity.describe(),
        integrity: shot.integrity.clone(),
        lost_messages: shot.losses.iter().map(|l| l.lost).sum(),
        losses: shot.losses.clone(),
        missing_samples: shot.gaps.as_ref().map(|g| g.total_missing()),
        gaps: shot.gaps.clone(),
        invalid: shot.gaps.as_ref().and_then(|g| g.invalid()),
    }
}

/// Computes a report of `shot`.
pub fn analyze(shot: &Shot, options: &ReportOptions) -> Result<Report> {
    let sims = Simulations::of_shot(shot);
    let (report, curves) = analyze_with(shot, &sims, options)?;
    let figures = crate::figures::figures(shot, &report, &curves, &sims, options);
    Ok(Report { figures, ..report })
}

/// Time zero on the filtered measured sled acceleration (s on the
/// record's clock) and the end of the evaluation interval (s after it).
struct MeasuredZero {
    zero_s: Option<f64>,
    eval_end_s: f64,
}

/// The one rule of where a shot's measured data are judged, for the report
/// and a replay's corridor ([`evaluation_window_s`]); what cannot be found
/// is said in `notes`.
fn measured_zero(shot: &Shot, options: &ReportOptions, notes: &mut Vec<String>) -> MeasuredZero {
    let zero_rule = TimeZeroRule {
        threshold_g: options.onset_g,
        polarity: Polarity::Positive,
    };
    let sled = shot.measured(layout::SLED_ACCEL);
    let sled_prepared = sled.and_then(|c| {
        prepare(
            &c.name,
            &c.time_s,
            &c.values,
            c.cfc().or(Some(60.0)),
            &options.filter,
        )
    });
    let measured_zero = sled_prepared.as_ref().and_then(|p| {
        let c = Curve::new(&p.time_s, &p.values).ok()?;
        match time_zero(c, &zero_rule) {
            Ok(t0) => Some(t0),
            Err(e) => {
                notes.push(format!(
                    "no time zero on the measured sled acceleration: {e}"
                ));
                None
            }
        }
    });
    if measured_zero.is_none() {
        notes.push("measured times are from the fire command (no time zero)".into());
    }
    let t0_measured = measured_zero.unwrap_or(0.0);
    // The evaluation interval.
    let pulse_end = sled_prepared.as_ref().and_then(|p| {
        let c = Curve::new(&p.time_s, &p.values).ok()?;
        pulse_end_s(c, t0_measured, options.onset_g)
    });
    let eval_end_s = match pulse_end {
        Some(e) => e - t0_measured + options.after_pulse_s,
        None => {
            let fallback = 0.3;
            notes.push(format!(
                "the measured pulse's end was not found: the evaluation interval is {fallback} s after time zero"
            ));
            fallback
        }
    };
    if let Some(p) = &sled_prepared {
        notes.extend(p.notes.iter().cloned());
    }
    MeasuredZero {
        zero_s: measured_zero,
        eval_end_s,
    }
}

/// Where a report (and a replay) judges the measured peaks, on the record's
/// clock: from time zero (the fire command when none is found) to the end
/// of the evaluation interval.
pub fn evaluation_window_s(shot: &Shot, options: &ReportOptions) -> (f64, f64) {
    let z = measured_zero(shot, options, &mut Vec::new());
    let t0 = z.zero_s.unwrap_or(0.0);
    (t0, t0 + z.eval_end_s)
}

/// The analysis against the given simulations (replay substitutes its own
/// re-run for the lockstep one).
pub(crate) fn analyze_with(
    shot: &Shot,
    sims: &Simulations<'_>,
    options: &ReportOptions,
) -> Result<(Report, Curves)> {
    let mut notes = shot.notes.clone();
    let mut curves = Curves::default();
    let ending = ending_info(shot);
    let zero_rule = TimeZeroRule {
        threshold_g: options.onset_g,
        polarity: Polarity::Positive,
    };

    // Time zero from the filtered measured sled acceleration.
    let MeasuredZero {
        zero_s: measured_zero,
        eval_end_s,
    } = measured_zero(shot, options, &mut notes);
    let t0_measured = measured_zero.unwrap_or(0.0);
    let sled = shot.measured(layout::SLED_ACCEL);
    let command = shot.command(layout::COMMAND_ACCEL);
    let command_prepared =
        command.and_then(|c| prepare(&c.name, &c.time_s, &c.values, Some(60.0), &options.filter));
    let prediction_zero = command_prepared.as_ref().and_then(|p| {
        let c = Curve::new(&p.time_s, &p.values).ok()?;
        time_zero(c, &zero_rule).ok()
    });
    let t0_prediction = prediction_zero.unwrap_or_else(|| {
        notes.push(
            "no time zero on the command pulse: the prediction is aligned on the measured time zero"
                .into(),
        );
        t0_measured
    });

    // Pulse acceptance: the host's evaluator, on the recorded sled samples.
    let pulse_acceptance = match shot.acceptance() {
        Ok(acc) => sled.and_then(|c| {
            let samples: Vec<(f64, f64)> = c
                .time_s
                .iter()
                .zip(&c.values)
                .map(|(t, g)| (*t, g * sled_units::STANDARD_GRAVITY_MPS2))
                .collect();
            let dt_s = shot.control_period_s();
            match shot_acceptance::judge(&acc, &samples, dt_s) {
                Ok(mut verdict) => {
                    // The data decide first: no pass on samples that are not there.
                    if let Some(why) = &ending.invalid {
                        verdict.mark_invalid(why.clone());
                    }
                    Some(AcceptanceInfo {
                        rule: verdict.rule.clone(),
                        source: match &acc {
                            shot_acceptance::Acceptance::Rule(r) => r.source.clone(),
                            shot_acceptance::Acceptance::Tracking { .. } => {
                                "the target pulse (no regulatory rule)".into()
                            }
                        },
                        cfc: 60.0,
                        passed: verdict.passed,
                        invalid: verdict.invalid.clone(),
                        result: verdict.detail.clone(),
                        verdict,
                    })
                }
                Err(e) => {
                    notes.push(format!(
                        "pulse acceptance ({}) could not be judged: {e}",
                        acc.name()
                    ));
                    None
                }
            }
        }),
        Err(why) => {
            notes.push(format!("no pulse acceptance: {why}"));
            None
        }
    };

    for c in shot.of_kind(SignalKind::Command) {
        let cfc = if c.unit == "g" { Some(60.0) } else { c.cfc() };
        if let Some(p) = prepare(&c.name, &c.time_s, &c.values, cfc, &options.filter) {
            curves.command.insert(
                c.name.clone(),
                Aligned {
                    prepared: p,
                    zero_s: t0_prediction,
                },
            );
        }
    }
    for (run, chans) in &sims.runs {
        let zero_s = if *run == "prediction" {
            t0_prediction
        } else {
            t0_measured
        };
        for c in chans {
            if let Some(p) = prepare(&c.name, &c.time_s, &c.values, None, &options.filter) {
                curves.simulated.insert(
                    (run.to_string(), c.name.clone()),
                    Aligned {
                        prepared: p,
                        zero_s,
                    },
                );
            }
        }
    }

    // Every measured channel.
    let mut channels = Vec::new();
    for c in shot.of_kind(SignalKind::Measured) {
        let sign = c.sim_sign();
        let signed: Vec<f64> = c.values.iter().map(|v| v * sign).collect();
        let mut ch_notes = Vec::new();
        let Some(p) = prepare(&c.name, &c.time_s, &signed, c.cfc(), &options.filter) else {
            notes.push(format!("{}: fewer than 3 samples, not analysed", c.name));
            continue;
        };
        ch_notes.extend(p.notes.iter().cloned());
        if c.cfc().is_none() {
            ch_notes.push(format!("{}: no CFC in its metadata, not filtered", c.name));
        }
        let counted = shot
            .gaps
            .as_ref()
            .and_then(|g| g.channel(&c.name))
            .filter(|g| g.missing_samples > 0);
        if let Some(g) = counted {
            ch_notes.push(format!(
                "{}: {} of {} samples missing (counted by the host; {:.2} %, limit {} % for {} channels{})",
                c.name,
                g.missing_samples,
                g.expected_samples,
                g.missing_pct(),
                g.limit_pct,
                g.class,
                if g.over_limit() {
                    ": over it, not valid for acceptance or scoring"
                } else {
                    ""
                }
            ));
        }
        let aligned = Aligned {
            prepared: p,
            zero_s: t0_measured,
        };
        let peak = peak_in(&aligned, 0.0, eval_end_s);
        let mut report = ChannelReport {
            name: c.name.clone(),
            unit: c.unit.clone(),
            topic: c.topic.clone(),
            node: c.node().map(str::to_string),
            iso_mme: c.iso_mme().map(str::to_string),
            cfc: aligned.prepared.cfc,
            sample_rate_hz: aligned.prepared.rate_hz,
            samples: c.finite_samples(),
            full_scale: c.full_scale(),
            zero_offset: c.zero_offset(),
            sim: c.sim().map(str::to_string),
            sim_sign: sign,
            missing_samples: shot
                .gaps
                .as_ref()
                .and_then(|g| g.channel(&c.name))
                .map(|g| g.missing_samples),
            peak_of_full_scale_pct: match (peak, c.full_scale()) {
                (Some(p), Some(fs)) => Some(p.value.abs() / fs * 100.0),
                _ => None,
            },
            peak,
            prediction: None,
            lockstep: None,
            band: None,
            notes: Vec::new(),
        };
        if let Some(output) = c.sim() {
            for (run, _) in &sims.runs {
                let Some(sim) = sims.channel(run, output) else {
                    ch_notes.push(format!("{}: the {run} has no {output}", c.name));
                    continue;
                };
                let zero_s = if *run == "prediction" {
                    t0_prediction
                } else {
                    t0_measured
                };
                match compare(c, &aligned, sim, zero_s, eval_end_s, run, options) {
                    Ok((info, sim_aligned)) => {
                        curves
                            .compared
                            .insert((run.to_string(), c.name.clone()), sim_aligned);
                        match *run {
                            "prediction" => report.prediction = Some(info),
                            _ => report.lockstep = Some(info),
                        }
                    }
                    Err(why) => ch_notes.push(format!("{} against the {run}: {why}", c.name)),
                }
            }
        }
        if let (Some((run, meta)), Some(output)) = (sims.corridor, c.sim()) {
            // The band is read through the run it belongs to, on that
            // run's time zero.
            let zero_s = if run == "prediction" {
                t0_prediction
            } else {
                t0_measured
            };
            let pred = sims.channel(run, output);
            if let (Some(pk), Some(pred)) = (meta.design_peak(output), pred) {
                match channel_scale(c, pred) {
                    Ok((factor, rest)) => {
                        let (a, b) = (pk.p05 * factor - rest, pk.p95 * factor - rest);
                        let (lo, hi) = (a.min(b), a.max(b));
                        report.band = Some(BandInfo {
                            p05: lo,
                            p50: pk.p50 * factor - rest,
                            p95: hi,
                            inside: report.peak.map(|p| lo <= p.value && p.value <= hi),
                        });
                    }
                    Err(why) => ch_notes.push(format!("{}: no corridor band: {why}", c.name)),
                }
            }
            // The band's curves, read as the channel reads the prediction;
            // a band that is zero throughout (no harness) is not drawn.
            let band_curve = |suffix: &str| {
                sims.channel(run, &format!("{output}{suffix}"))
                    .and_then(|b| as_measured(c, &aligned, b, zero_s, "corridor", options).ok())
            };
            if let (Some(lo), Some(hi)) = (
                band_curve(layout::CORRIDOR_LOW),
                band_curve(layout::CORRIDOR_HIGH),
            ) {
                curves.corridor.insert(c.name.clone(), (lo, hi));
            }
        }
        report.notes = ch_notes;
        curves.measured.insert(c.name.clone(), aligned);
        channels.push(report);
    }

    // Design variables.
    let design_variables = crate::shot::design_signals()
        .iter()
        .filter_map(|(name, unit)| {
            let peak_of = |run: &str| {
                curves
                    .simulated
                    .get(&(run.to_string(), name.to_string()))
                    .and_then(|a| peak_in(a, 0.0, eval_end_s))
            };
            let (p, l) = (peak_of("prediction"), peak_of(sims.rerun()));
            (p.is_some() || l.is_some()).then(|| DesignVariableReport {
                name: name.to_string(),
                unit: sims
                    .runs
                    .iter()
                    .find_map(|(r, _)| sims.channel(r, name).map(|c| c.unit.clone()))
                    .unwrap_or_else(|| unit.to_string()),
                prediction_peak: p,
                lockstep_peak: l,
            })
        })
        .collect();

    let hic = head_injury(shot, &curves, t0_measured, eval_end_s, options, &mut notes).map(
        |(h, resultant)| {
            curves.head_resultant = Some(resultant);
            h
        },
    );
    let (limits, unlimited_loads) = limits(shot, sims, &curves, &channels, eval_end_s, &mut notes);
    let head_impact = head_impact(sims, &curves, &channels, eval_end_s, options, &mut notes)?;

    let zero_offsets = shot
        .of_kind(SignalKind::Measured)
        .filter_map(|c| {
            c.zero_offset().map(|offset| ZeroOffset {
                channel: c.name.clone(),
                offset,
                unit: c.unit.clone(),
            })
        })
        .collect();

    let simulator = crate::sim::SimSetup::from_shot(shot)
        .ok()
        .map(|s| s.summary());
    let test = TestInfo {
        test_id: shot.spec.test_id.clone(),
        description: shot.test.as_ref().map(|t| t.description.clone()),
        rig: shot.spec.rig.clone(),
        pulse: shot.spec.pulse.clone(),
        seat: shot.spec.seat.clone(),
        software: shot.spec.software.clone(),
        started_utc: shot.started_utc.clone(),
        record: shot.path.display().to_string(),
        acceptance_rule: shot.test.as_ref().and_then(|t| t.acceptance.clone()),
        simulator,
        can_frames: shot.can_frames.clone(),
    };
    let report = Report {
        test,
        ending,
        time_zero: TimeZeroInfo {
            onset_g: options.onset_g,
            measured_s: measured_zero,
            prediction_s: prediction_zero,
            evaluation_end_ms: eval_end_s * 1e3,
        },
        pulse_acceptance,
        channels,
        design_variables,
        hic,
        limits,
        unlimited_loads,
        head_impact,
        zero_offsets,
        corridor: sims.corridor.map(|(_, m)| m.clone()),
        metadata: shot.metadata.clone(),
        notes,
        figures: Vec::new(),
    };
    Ok((report, curves))
}
