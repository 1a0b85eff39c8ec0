//! The layout of a shot record: the groups, signals and metadata that the
//! host writes and that reports, replay and export read.
//!
//! One place for these names so that writer and readers cannot drift. The
//! recorder itself is generic (any group, any signal); this module is the
//! convention for records of a sled test.
//!
//! | what | topic | signals (unit) |
//! | --- | --- | --- |
//! | sled node kinematics | `/measured/sled` | `sled_accel` (g, positive in the thrust direction: the pulse), `sled_velocity` (m/s), `sled_position` (m) |
//! | DAQ channels | `/measured/<node>` | one signal per rig channel, named as the channel, in the channel's configured unit, zero offset already removed |
//! | the command trajectory | `/command/profile` | `target_accel` (g), `command_accel` (g), `command_velocity` (m/s), `command_position` (m) — written once before firing, on the fire time base |
//! | the setpoints sent | `/command/setpoint` | `setpoint_accel` (g), `feedback_accel` (g) |
//! | loop timing | `/control/timing` | (the recorder's loop-timing group) |
//! | simulator on the command pulse | `/sim/prediction/design` | one signal per design variable, by its base name (`belt_load`, …) in the model's units (lbf, in, g, in/s) |
//! | simulator in lockstep on the measured sled acceleration | `/sim/lockstep/design` | the same signals |
//!
//! Every measured signal carries metadata: [`SIGNAL_META_SIM`] (the
//! simulator output it is compared with, if any), [`SIGNAL_META_CFC`] (its
//! SAE J211 class), [`SIGNAL_META_FULL_SCALE`], [`SIGNAL_META_ISO_MME`]
//! (its ISO-MME channel code, if configured), [`SIGNAL_META_ZERO_OFFSET`]
//! (the offset removed by pre-shot zeroing, in its unit), and optionally
//! [`SIGNAL_META_SIM_SIGN`] (`-1` when the sensor's sign is opposite to the
//! simulator output's, e.g. a pelvis accelerometer, x forward, against the
//! model's pelvic deceleration).
//!
//! The simulator's set-up goes into [`META_SCENARIO`] as a [`ScenarioMeta`]
//! (written with `Recorder::add_metadata_from`): replay re-runs the lockstep
//! simulation from it. The lockstep simulator is fed the recorded samples of
//! [`ScenarioMeta::lockstep_input`] exactly as recorded (same times, same
//! values), starting from rest at the first one at or after
//! [`ScenarioMeta::lockstep_start_s`], and writes one `/sim/lockstep/design`
//! row at each input sample's time. The prediction (`/sim/prediction/design`)
//! ran on `command_accel` and is on the same time base as `/command/profile`.
//!
//! Time zero of every series is the fire command (the record's
//! `time_origin_ns`); samples before it are the pre-shot window.

/// Group of the sled node's kinematics under `/measured/`.
pub const GROUP_SLED: &str = "sled";
/// Sled acceleration, g, positive in the thrust direction.
pub const SLED_ACCEL: &str = "sled_accel";
/// Sled velocity, m/s.
pub const SLED_VELOCITY: &str = "sled_velocity";
/// Sled position along the track, m.
pub const SLED_POSITION: &str = "sled_position";

/// Group of the command trajectory under `/command/`.
pub const GROUP_PROFILE: &str = "profile";
/// The target pulse, g.
pub const TARGET_ACCEL: &str = "target_accel";
/// The command acceleration (target after the profiler), g.
pub const COMMAND_ACCEL: &str = "command_accel";
/// The command velocity, m/s.
pub const COMMAND_VELOCITY: &str = "command_velocity";
/// The command position, m.
pub const COMMAND_POSITION: &str = "command_position";

/// Group of the setpoints actually sent, under `/command/`.
pub const GROUP_SETPOINT: &str = "setpoint";
/// The acceleration setpoint sent, g.
pub const SETPOINT_ACCEL: &str = "setpoint_accel";
/// The feedback part of it, g.
pub const FEEDBACK_ACCEL: &str = "feedback_accel";

/// Group of the simulator's design variables under `/sim/prediction/` and `/sim/lockstep/`.
pub const GROUP_SIM_DESIGN: &str = "design";

/// Signal metadata: the simulator output a measured channel is compared with.
pub const SIGNAL_META_SIM: &str = "sim";
/// Signal metadata: the channel's SAE J211 / ISO 6487 channel frequency class.
pub const SIGNAL_META_CFC: &str = "cfc";
/// Signal metadata: ± full scale in the channel's unit.
pub const SIGNAL_META_FULL_SCALE: &str = "full_scale";
/// Signal metadata: the ISO-MME channel code.
pub const SIGNAL_META_ISO_MME: &str = "iso_mme";
/// Signal metadata: the zero offset removed before the shot, in the channel's unit.
pub const SIGNAL_META_ZERO_OFFSET: &str = "zero_offset";
/// Signal metadata: the node that measured it.
pub const SIGNAL_META_NODE: &str = "node";
/// Signal metadata: `-1` when the channel's sign is opposite to that of the simulator output
/// it is compared with (`1`, the default, when absent). Reports compare `sim_sign × value`.
pub const SIGNAL_META_SIM_SIGN: &str = "sim_sign";

/// Metadata record: the pre-shot checks (every channel's offset, noise, range; JSON).
pub const META_PRESHOT: &str = "sledctl.preshot";
/// Metadata record: what the OS granted the control thread (SCHED_FIFO, mlockall, affinity).
pub const META_REALTIME: &str = "sledctl.realtime";
/// Metadata record: the simulator's scenario and parameters (after overrides).
pub const META_SCENARIO: &str = "sledctl.scenario";
/// Metadata record: the profile (feasibility, limits and margins, distortion).
pub const META_PROFILE: &str = "sledctl.profile";
/// Metadata record: the mapping of node time onto host time (method, offsets, drifts, residuals).
pub const META_TIMESYNC: &str = "sledctl.timesync";
/// Metadata record: the samples missing from each node's stream and each channel, counted by
/// the host's receive thread, and the rig's limits applied to them ([`GapsMeta`]).
pub const META_GAPS: &str = "sledctl.gaps";

/// Signal metadata: the serial of the channel's sensor (the rig's sensor file).
pub const SIGNAL_META_SENSOR_SERIAL: &str = "sensor_serial";
/// Signal metadata: the sensor's calibrated sensitivity as written (`0.25 mV/lbf`).
pub const SIGNAL_META_SENSOR_SENSITIVITY: &str = "sensor_sensitivity";
/// Signal metadata: the sensor's last calibration date (`YYYY-MM-DD`).
pub const SIGNAL_META_CALIBRATION_DATE: &str = "calibration_date";

/// Metadata record: every sensor of the shot's channels with its calibration, how each stood
/// on the day of the shot and any operator override ([`SensorsMeta`]).
pub const META_SENSORS: &str = "sledctl.sensors";

/// One sensor of a shot, as [`META_SENSORS`] keeps it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorEntry {
    pub channel: String,
    pub serial: String,
    pub model: String,
    /// `load_cell`, `accelerometer`, `displacement`, `velocity`.
    pub kind: String,
    /// As written in the sensor file (`0.25 mV/lbf`).
    pub sensitivity: String,
    pub excitation_v: f64,
    /// ± rated range as written (`8000 lbf`).
    pub range: String,
    /// `positive` or `negative`.
    pub polarity: String,
    /// `YYYY-MM-DD`.
    pub calibrated: String,
    /// `YYYY-MM-DD`.
    pub due: String,
    pub certificate: String,
    /// On the day of the shot: `ok`, `due_soon` or `expired`.
    pub status: String,
    /// Days from the shot to the due date (negative: past due).
    pub days_to_due: i64,
}

/// What [`META_SENSORS`] holds.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorsMeta {
    /// The day the calibrations were judged on (`YYYY-MM-DD`, UTC).
    pub checked_on: String,
    /// The rig's sensor file, as the rig names it (empty: none).
    pub sensor_file: String,
    pub sensors: Vec<SensorEntry>,
    /// DAQ channels that name no sensor (calibration not checked).
    pub unchecked_channels: Vec<String>,
    /// The operator's reason to shoot with an expired calibration, when given.
    pub override_reason: Option<String>,
    pub warnings: Vec<String>,
}

/// The channel classes a missing-sample limit is set for (the rig file's `[acceptance]`).
pub const GAP_CLASSES: [&str; 3] = ["sled", "seat", "dummy"];

/// What one node's sample stream lost, as the host's receive thread counted it (one sample
/// is one `SLED_Motion` frame or one DAQ sample set: every channel of the node shares it).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StreamGaps {
    /// The rig's node name (`sled`, `seat_daq`).
    pub node: String,
    /// The channel class (one of [`GAP_CLASSES`]).
    pub class: String,
    /// The node's sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Samples received once (duplicates not counted).
    pub received: u64,
    /// Samples of blocks skipped by the sequence counter (and not received late).
    pub missing_by_sequence: u64,
    /// Samples missing from node time beyond what the counter says (the node did not sample,
    /// or skipped sending without counting).
    pub missing_by_time: u64,
    /// Samples missing across a node restart (counter and clock reset), estimated from the
    /// host's receive times.
    pub missing_at_restart: u64,
    /// Samples received but not recorded (a full recorder queue).
    pub dropped_by_recorder: u64,
    /// Blocks received twice (not recorded again).
    pub duplicates: u64,
    /// Blocks that arrived after a later one (received, so not missing).
    pub reordered: u64,
    /// Node restarts seen (counter and node time started again).
    pub restarts: u64,
    /// Node-time jumps that the receive times do not show (a clock step, not lost data).
    pub clock_jumps: u64,
}

impl StreamGaps {
    /// Every sample the record lacks from this stream.
    pub fn missing(&self) -> u64 {
        self.missing_by_sequence
            + self.missing_by_time
            + self.missing_at_restart
            + self.dropped_by_recorder
    }

    /// Samples the node should have delivered over the recorded span.
    pub fn expected(&self) -> u64 {
        self.received + self.missing_by_sequence + self.missing_by_time + self.missing_at_restart
    }
}

/// One channel's missing samples against its class's limit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChannelGaps {
    pub channel: String,
    pub node: String,
    /// One of [`GAP_CLASSES`].
    pub class: String,
    pub missing_samples: u64,
    pub expected_samples: u64,
    /// The class's limit, % of the expected samples.
    pub limit_pct: f64,
}

impl ChannelGaps {
    /// Missing samples in % of the expected ones (0 with nothing expected).
    pub fn missing_pct(&self) -> f64 {
        if self.expected_samples == 0 {
            0.0
        } else {
            self.missing_samples as f64 * 100.0 / self.expected_samples as f64
        }
    }

    /// More missing than the class allows: the channel's data are not valid for acceptance
    /// or scoring. (The one rule: host, report and replay all call it.)
    pub fn over_limit(&self) -> bool {
        self.missing_samples > 0 && self.missing_pct() > self.limit_pct
    }
}

/// What [`META_GAPS`] holds.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GapsMeta {
    /// How the samples were counted, for people.
    pub method: String,
    /// One per node stream: the sled, then the DAQ nodes.
    pub streams: Vec<StreamGaps>,
    /// One per recorded channel.
    pub channels: Vec<ChannelGaps>,
}

impl GapsMeta {
    /// Every missing sample of every channel.
    pub fn total_missing(&self) -> u64 {
        self.channels.iter().map(|c| c.missing_samples).sum()
    }

    /// The channels over their limit.
    pub fn over_limit(&self) -> impl Iterator<Item = &ChannelGaps> {
        self.channels.iter().filter(|c| c.over_limit())
    }

    /// `Some("invalid: N samples missing on X, ...")` when any channel is over its limit: the
    /// shot's data are then not valid for acceptance and scoring.
    pub fn invalid(&self) -> Option<String> {
        let over: Vec<String> = self
            .over_limit()
            .map(|c| {
                format!(
                    "{} samples missing on {} ({:.2} % > {} % allowed for {} channels)",
                    c.missing_samples,
                    c.channel,
                    c.missing_pct(),
                    c.limit_pct,
                    c.class
                )
            })
            .collect();
        (!over.is_empty()).then(|| format!("invalid: {}", over.join("; ")))
    }

    /// A channel's counts by name.
    pub fn channel(&self, name: &str) -> Option<&ChannelGaps> {
        self.channels.iter().find(|c| c.channel == name)
    }
}

/// What [`META_SCENARIO`] holds: the simulator's set-up as the host ran it, enough to re-run
/// the lockstep simulation exactly (`sledctl replay`). Units are the simulator's (Table II's).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScenarioMeta {
    /// The seat preset's name (`B`), for people.
    pub seat: String,
    /// Every Table II code with its value in the report's units, after the test's overrides.
    pub codes: std::collections::BTreeMap<String, f64>,
    /// Load-limiter setting, lbf (a setting in G already converted).
    pub load_limiter_lbf: f64,
    /// Initial belt slack, in.
    pub belt_slack_in: f64,
    /// Initial harness slack, in; absent without a shoulder harness.
    #[serde(default)]
    pub harness_slack_in: Option<f64>,
    /// Vertical-to-horizontal floor acceleration ratio (Eq. 17).
    pub quo: f64,
    /// The seat routine: `ratchet` (the report's) or `elastic-plastic`.
    #[serde(default = "default_seat_law")]
    pub seat_law: String,
    /// The integrator: `predictor-corrector` (sled-model's default limits) or `dormand-prince`.
    #[serde(default = "default_method")]
    pub method: String,
    /// The signal the lockstep simulator was fed, `<topic>.<field>`
    /// (`/measured/sled.sled_accel`), g of pulse (positive in the thrust direction).
    #[serde(default = "default_lockstep_input")]
    pub lockstep_input: String,
    /// The lockstep simulator started from rest at the first input sample at or after this
    /// time, s on the record's time axis.
    #[serde(default)]
    pub lockstep_start_s: f64,
}

fn default_seat_law() -> String {
    "ratchet".into()
}
fn default_method() -> String {
    "predictor-corrector".into()
}
fn default_lockstep_input() -> String {
    format!("/measured/{GROUP_SLED}.{SLED_ACCEL}")
}

/// Attachment names: the files as they were at the shot.
pub const ATTACH_RIG: &str = "rig.toml";
pub const ATTACH_TEST: &str = "test.toml";
pub const ATTACH_SEAT: &str = "seat.toml";
pub const ATTACH_DBC: &str = "sled.dbc";

/// Metadata record: the shot's prediction corridor ([`CorridorMeta`]), the simulator's
/// Monte Carlo over its uncertain readings on the command pulse (issue 15).
pub const META_CORRIDOR: &str = "sledctl.corridor";
/// The corridor's lower time band: group `corridor_p05` of kind `sim.prediction`
/// (`/sim/prediction/corridor_p05`), one signal per design variable,
/// `<name>`[`CORRIDOR_LOW`] (`belt_load_p05`), in its unit.
pub const GROUP_SIM_CORRIDOR_LOW: &str = "corridor_p05";
/// The upper time band: `/sim/prediction/corridor_p95`, `<name>`[`CORRIDOR_HIGH`].
pub const GROUP_SIM_CORRIDOR_HIGH: &str = "corridor_p95";
/// Suffix of a design variable's 5th-percentile curve.
pub const CORRIDOR_LOW: &str = "_p05";
/// Suffix of a design variable's 95th-percentile curve.
pub const CORRIDOR_HIGH: &str = "_p95";

/// One uncertain input of a corridor.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CorridorInput {
    /// A Table II code (`ELB`), `friction_slip` or `cushion_angle`.
    pub code: String,
    /// Its unit in the report's system (`in`, `lb/in`), empty for a choice.
    pub unit: String,
    /// The distribution, for people (`uniform 3 to 8 in`).
    pub distribution: String,
    /// Why it is uncertain (docs/model.md).
    pub reason: String,
}

/// How strongly one input drives one peak.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CorridorDriver {
    /// The input's code.
    pub code: String,
    /// Spearman's rank correlation of the input with the peak, −1 to 1.
    pub index: f64,
}

/// One peak's band.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CorridorPeak {
    /// The key of `sledctl sim --json`'s `"peaks"` (`belt_load_lbf`).
    pub key: String,
    /// The design variable it is the peak of (`belt_load`), if it is one.
    pub design: Option<String>,
    /// The unit of the numbers (`lb`).
    pub unit: String,
    /// The deterministic run's peak (the prediction).
    pub nominal: f64,
    /// 5th, 50th and 95th percentiles of the peak over the samples.
    pub p05: f64,
    pub p50: f64,
    pub p95: f64,
    /// Every input, most influential first.
    pub drivers: Vec<CorridorDriver>,
}

/// What [`META_CORRIDOR`] holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CorridorMeta {
    /// Samples of the Monte Carlo.
    pub samples: usize,
    /// Its seed: the same seed gives the same corridor.
    pub seed: u64,
    /// Samples whose run failed (left out).
    pub failed: usize,
    /// The pulse it ran on (`command`: the command pulse, like the prediction;
    /// `measured`: a replay's measured sled acceleration).
    pub pulse: String,
    /// Start of the simulated pulse, s after fire (the time bands' origin).
    pub start_s: f64,
    /// The inputs varied.
    pub inputs: Vec<CorridorInput>,
    /// One per peak key.
    pub peaks: Vec<CorridorPeak>,
}

impl CorridorMeta {
    /// The band of a design variable's peak (`belt_load`).
    pub fn design_peak(&self, design: &str) -> Option<&CorridorPeak> {
        self.peaks
            .iter()
            .find(|p| p.design.as_deref() == Some(design))
    }
}
