//! What a [`Report`] holds: the test and its ending, time zeros, every channel with its
//! peaks and comparisons, the design variables, HIC, limits, the head-impact check, pulse
//! acceptance, notes and figures. Plain data, serialised for `report --json`.

use std::collections::BTreeMap;

use serde::Serialize;
use sled_analysis::PulseAcceptance;
use sled_analysis::iso18571::Grade;
use sled_analysis::shot_acceptance::Verdict;
use sled_design::head_impact::Governing;
use sled_record::{Integrity, Loss};

use crate::shot::MetaTable;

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
    /// The prediction corridor's 90 % band of this channel's peak, as the
    /// channel reads it, with the verdict on the measured peak.
    pub band: Option<BandInfo>,
    pub notes: Vec<String>,
}

/// A channel's 90 % band (the prediction corridor), in the channel's unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandInfo {
    pub p05: f64,
    pub p50: f64,
    pub p95: f64,
    /// Whether the measured peak lies in [p05, p95].
    pub inside: Option<bool>,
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
    /// The prediction corridor the host recorded (`sledctl.corridor`).
    pub corridor: Option<sled_record::shot::CorridorMeta>,
    pub metadata: BTreeMap<String, MetaTable>,
    pub notes: Vec<String>,
    #[serde(skip)]
    pub figures: Vec<Figure>,
}
