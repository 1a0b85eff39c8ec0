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

use std::collections::BTreeMap;

use serde::Serialize;
use sled_analysis::PulseAcceptance;
use sled_analysis::cfc::FilterOptions;
use sled_analysis::compare::{CompareOptions, compare_channel};
use sled_analysis::curve::{Curve, PeakKind, Polarity, TimeZeroRule, peak, time_zero};
use sled_analysis::injury::{Limit, check_limit, hic15, hic36, resultant};
use sled_analysis::iso18571::Grade;
use sled_analysis::shot_acceptance::{self, Verdict};
use sled_config::SimOutput;
use sled_design::head_impact::{
    Cushion, CushionCheck, FoamCurve, Governing, Head, ImpactSettings, TABLE_VII,
    check_head_velocity,
};
use sled_record::shot as layout;
use sled_record::{Ending, Integrity, Loss, SignalKind};

use crate::error::{ReportError, Result};
use crate::shot::{Channel, MetaTable, Shot};
use crate::signal::{Prepared, prepare};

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

/// A peak: its value in the channel's unit and its time after time zero.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeakInfo {
    pub value: f64,
    pub time_ms: f64,
}

/// The ISO/TS 18571 rating of one pair of curves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatingInfo {
    pub corridor: f64,
    pub phase: f64,
    pub magnitude: f64,
    pub slope: f64,
    pub total: f64,
    pub grade: Grade,
    /// The phase shift found, ms (positive: the simulation lags).
    pub phase_shift_ms: f64,
}

/// A measured channel against one simulation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonInfo {
    /// `prediction`, `lockstep` or `replay`.
    pub simulation: String,
    /// The simulator output, converted to the channel's unit.
    pub output: String,
    pub measured_peak: PeakInfo,
    pub simulated_peak: PeakInfo,
    /// `(|simulated| − |measured|)/|measured|`, %.
    pub peak_difference_pct: Option<f64>,
    /// Simulated time of peak minus measured, ms.
    pub peak_time_difference_ms: f64,
    /// The simulated value at rest removed before comparing (zeroed channels), in the channel's unit.
    pub rest_value_removed: f64,
    /// The class the simulated curve was filtered with (`None`: not filtered).
    pub simulated_cfc: Option<f64>,
    pub rating: RatingInfo,
    /// The evaluation interval, ms after time zero.
    pub interval_ms: (f64, f64),
}

/// One measured channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelReport {
    pub name: String,
    pub unit: String,
    pub topic: String,
    pub node: Option<String>,
    pub iso_mme: Option<String>,
    /// The class it was filtered with (`None`: not filtered).
    pub cfc: Option<f64>,
    pub sample_rate_hz: f64,
    pub samples: usize,
    pub full_scale: Option<f64>,
    pub zero_offset: Option<f64>,
    /// The simulator output it is compared with.
    pub sim: Option<String>,
    pub sim_sign: f64,
    /// Samples the host counted missing on it (`None`: the record has no counts).
    pub missing_samples: Option<u64>,
    /// The peak (largest magnitude) in the evaluation interval, filtered.
    pub peak: Option<PeakInfo>,
    /// |peak| in % of full scale.
    pub peak_of_full_scale_pct: Option<f64>,
    pub prediction: Option<ComparisonInfo>,
    pub lockstep: Option<ComparisonInfo>,
    pub notes: Vec<String>,
}

/// One design variable of the simulation, peaks of both runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignVariableReport {
    pub name: String,
    pub unit: String,
    pub prediction_peak: Option<PeakInfo>,
    pub lockstep_peak: Option<PeakInfo>,
}

/// HIC of the head accelerometers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HicReport {
    /// The channels the resultant is made of.
    pub channels: Vec<String>,
    pub cfc: Option<f64>,
    pub peak_resultant_g: f64,
    pub peak_time_ms: f64,
    pub hic15: HicValue,
    pub hic36: HicValue,
}

/// One HIC value and its interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HicValue {
    pub value: f64,
    pub t1_ms: f64,
    pub t2_ms: f64,
}

/// A peak checked against the test's configured limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitReport {
    /// The limited simulator output (`belt_load`).
    pub output: String,
    /// What was checked: `measured <channel>`, `prediction`, `lockstep`.
    pub source: String,
    pub unit: String,
    /// |value| ≤ limit.
    pub limit: f64,
    pub peak: PeakInfo,
    /// limit − |peak|.
    pub margin: f64,
    pub margin_pct: Option<f64>,
    pub passed: bool,
}

/// A load channel of the seat or belt with no configured limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnlimitedLoad {
    pub output: String,
    pub source: String,
    pub unit: String,
    pub peak: PeakInfo,
}

/// The Chapter 4 check of a head velocity against the chosen cushion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeadImpactReport {
    pub foam: u32,
    pub foam_description: String,
    pub thickness_in: f64,
    pub head_weight_lb: f64,
    pub head_k: f64,
    pub strain_limit_velocity_in_s: f64,
    pub tolerance_limit_velocity_in_s: Option<f64>,
    pub limiting_velocity_in_s: f64,
    pub governed_by: Governing,
    pub checks: Vec<HeadCheck>,
}

/// One head velocity checked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeadCheck {
    /// `prediction`, `lockstep`, or `measured <channel>`.
    pub source: String,
    pub head_velocity_in_s: f64,
    pub time_ms: f64,
    pub exceeds: bool,
    pub margin_in_s: f64,
}

/// A zero offset removed before the shot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZeroOffset {
    pub channel: String,
    pub offset: f64,
    pub unit: String,
}

/// The test's identity and set-up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestInfo {
    pub test_id: String,
    pub description: Option<String>,
    pub rig: String,
    pub pulse: String,
    pub seat: String,
    pub software: String,
    pub started_utc: Option<String>,
    pub record: String,
    pub acceptance_rule: Option<String>,
    pub simulator: Option<crate::sim::SetupSummary>,
    /// Raw CAN frames recorded, per bus.
    pub can_frames: BTreeMap<String, u64>,
}

/// How the test ended and what the record holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EndingInfo {
    /// `completed`, `aborted` or `truncated`.
    pub outcome: String,
    pub reason: Option<String>,
    /// One sentence: complete, or what was recovered.
    pub summary: String,
    pub integrity: Integrity,
    pub lost_messages: u64,
    pub losses: Vec<Loss>,
    /// Samples missing over every channel, as the host counted them (`None`: not counted).
    pub missing_samples: Option<u64>,
    /// The counts per stream and channel with their limits.
    pub gaps: Option<sled_record::shot::GapsMeta>,
    /// `invalid: N samples missing on X`: the data are not valid for acceptance and scoring.
    pub invalid: Option<String>,
}

/// Time zero of each curve family, s on the record's clock.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeZeroInfo {
    pub onset_g: f64,
    /// From the filtered measured sled acceleration; also the lockstep's.
    pub measured_s: Option<f64>,
    /// From the filtered command pulse: the prediction's.
    pub prediction_s: Option<f64>,
    /// End of the evaluation interval, ms after time zero.
    pub evaluation_end_ms: f64,
}

/// Pulse acceptance with the rule's provenance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AcceptanceInfo {
    pub rule: String,
    pub source: String,
    /// The class the sled acceleration was filtered with for judging.
    pub cfc: f64,
    /// Never with `invalid`.
    pub passed: bool,
    /// Why the data are not valid for acceptance (too many missing samples).
    pub invalid: Option<String>,
    /// The verdict of `sled_analysis::shot_acceptance`, the evaluator the
    /// host's run summary uses: the same shot gets the same verdict in both.
    pub verdict: Verdict,
    /// A regulatory rule's full result (times in s on the record's clock);
    /// `None` for a tracking rule.
    pub result: Option<PulseAcceptance>,
}

/// A figure: its file stem, title, and the chart (not serialised).
#[derive(Debug, Clone)]
pub struct Figure {
    pub id: String,
    pub title: String,
    pub caption: String,
    pub chart: crate::plot::LineChart,
}

/// Everything a report shows.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub test: TestInfo,
    pub ending: EndingInfo,
    pub time_zero: TimeZeroInfo,
    pub pulse_acceptance: Option<AcceptanceInfo>,
    pub channels: Vec<ChannelReport>,
    pub design_variables: Vec<DesignVariableReport>,
    pub hic: Option<HicReport>,
    pub limits: Vec<LimitReport>,
    pub unlimited_loads: Vec<UnlimitedLoad>,
    pub head_impact: Option<HeadImpactReport>,
    pub zero_offsets: Vec<ZeroOffset>,
    pub metadata: BTreeMap<String, MetaTable>,
    pub notes: Vec<String>,
    #[serde(skip)]
    pub figures: Vec<Figure>,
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
}

/// The simulations a report compares with: name and channels.
pub(crate) struct Simulations<'a> {
    pub(crate) runs: Vec<(&'static str, Vec<&'a Channel>)>,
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
        metadata: shot.metadata.clone(),
        notes,
        figures: Vec::new(),
    };
    Ok((report, curves))
}

/// One measured channel against one simulated output.
fn compare(
    measured: &Channel,
    m: &Aligned,
    sim: &Channel,
    sim_zero_s: f64,
    eval_end_s: f64,
    run: &str,
    options: &ReportOptions,
) -> std::result::Result<(ComparisonInfo, Aligned), String> {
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
    let s = Aligned {
        prepared,
        zero_s: sim_zero_s,
    };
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

fn head_injury(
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

fn limits(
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

fn head_impact(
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
