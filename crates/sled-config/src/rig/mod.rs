//! The rig file: CAN interface and transport, nodes and their heartbeats,
//! control rate and arming, the sled's limits, the measurement channels, and
//! (for the mock rig) a `[mock]` section.
//!
//! ```toml
//! [rig]       name, description
//! [can]       interface ("can0", "vcan0" or "vbus:NAME"), mode ("classic"|"fd"),
//!             bitrate, data_bitrate (FD only)
//! [control]   rate (1 kHz), arm_window (30 s), pre_shot_hold (500 ms),
//!             late_tick (1 ms), max_late_fraction (1 %): the pre-shot timer check
//! [nodes.X]   kind ("host"|"sled"|"daq"), id (1-127), heartbeat,
//!             heartbeat_timeout (3 periods), inputs and sample_rate (DAQ),
//!             sample_rate (sled; the control rate if absent)
//! [sled]      max_accel, max_jerk | actuator_bandwidth, max_velocity, stroke,
//!             stroke_margin, carriage_mass, payload_mass, max_thrust,
//!             braking_decel, coast, post_hold
//! [acceptance] max_missing_sled, max_missing_seat, max_missing_dummy: the
//!             missing samples a channel of that class may have, in % of its
//!             expected samples (default 0.1 %), beyond which the shot's data
//!             are invalid for acceptance and scoring
//! [[channel]] see crate::channel
//! [security]  key_file: the rig key shared with the sled node (32 hex
//!             digits, owner-only permissions; `~/` is the home directory,
//!             a relative path is relative to the rig file); or key =
//!             "test": the public test key, on a `vbus:` interface only
//!             (also the default there). See crate::key.
//! [record]    fallback_dir (absolute or `~/...`): where a record goes whole when
//!             writing it to its own directory fails (default: the user's state directory)
//! [sensors]   file: the rig's sensor file (relative to the rig file; see
//!             crate::sensor), which every DAQ channel's `sensor` names
//! [catalog]   url: a PostgreSQL server for the catalog of the rig's records
//!             (`postgres://…`; default: SQLite beside the records; see crate::catalog)
//! [mock]      the mock rig's own section (crate::mock)
//! ```
//!
//! Adding a section: give it a module with `fn parse(Table, &mut Ctx) ->
//! Option<T>`, call it from `read::parse` and add the key to the root's known
//! keys by reading it there.
//!
//! This file holds what a rig is (the types); `read` reads one from its TOML.

mod read;

pub(crate) use read::parse;

use sled_pulse::RigLimits;

use crate::channel::ChannelConfig;
use crate::mock::MockSection;

/// How the host reaches the bus.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Transport {
    /// A kernel SocketCAN interface (`can0`, `vcan0`).
    SocketCan {
        /// Interface name.
        interface: String,
    },
    /// The project's userspace virtual bus (`vbus:NAME`), for machines
    /// without kernel CAN.
    VirtualBus {
        /// Bus name.
        name: String,
    },
}

/// Classic CAN or CAN FD.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CanMode {
    /// Classic CAN (8-byte frames).
    Classic,
    /// CAN FD (64-byte frames, faster data phase).
    Fd,
}

/// The `[can]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct CanConfig {
    /// The interface as written.
    pub interface: String,
    /// The transport it implies.
    pub transport: Transport,
    /// Classic or FD.
    pub mode: CanMode,
    /// Nominal (arbitration) bitrate, bit/s.
    pub bitrate_bps: f64,
    /// FD data-phase bitrate, bit/s.
    pub data_bitrate_bps: Option<f64>,
}

/// What a node is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    /// The host (this program).
    Host,
    /// The sled controller.
    Sled,
    /// A data-acquisition node.
    Daq,
}

/// One node on the bus.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    /// Name (the key under `[nodes]`).
    pub name: String,
    /// Kind.
    pub kind: NodeKind,
    /// Node id, 1-127.
    pub id: u8,
    /// Heartbeat period, s.
    pub heartbeat_period_s: f64,
    /// Heartbeat timeout, s (three periods unless given).
    pub heartbeat_timeout_s: f64,
    /// Inputs on the sample block (DAQ nodes).
    pub inputs: Option<u16>,
    /// Sample rate, Hz (DAQ and sled nodes).
    pub sample_rate_hz: Option<f64>,
}

/// The `[control]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlConfig {
    /// Control loop rate, Hz (default 1 kHz).
    pub rate_hz: f64,
    /// How long an arm stays valid without a fire, s (default 30 s).
    pub arm_window_s: f64,
    /// Time at rest before the pulse, s (default 0.5 s).
    pub pre_shot_hold_s: f64,
    /// The pre-shot timer check: a control tick that wakes later than this
    /// after its deadline is late, s (default 1 ms).
    pub late_tick_s: f64,
    /// The pre-shot timer check: the largest fraction of late ticks with
    /// which a real interface may still be armed (default 1 %; the mock rig
    /// only warns).
    pub max_late_fraction: f64,
}

/// The `[sled]` section: the sled's limits, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct SledConfig {
    /// Peak acceleration, m/s².
    pub max_accel_mps2: f64,
    /// Jerk limit, m/s³.
    pub max_jerk_mps3: Option<f64>,
    /// Actuator bandwidth, Hz.
    pub actuator_bandwidth_hz: Option<f64>,
    /// Top velocity, m/s.
    pub max_velocity_mps: f64,
    /// Usable stroke, m.
    pub stroke_m: f64,
    /// Clearance kept from the end stop, m.
    pub stroke_margin_m: f64,
    /// Carriage mass, kg.
    pub carriage_mass_kg: f64,
    /// Payload the rig is planned for (seat, dummy, fixture), kg.
    pub payload_mass_kg: f64,
    /// Thrust limit, N.
    pub max_thrust_n: Option<f64>,
    /// Braking deceleration, m/s².
    pub braking_decel_mps2: f64,
    /// Coast between pulse and braking, s.
    pub coast_s: f64,
    /// Rest after braking, s.
    pub post_hold_s: f64,
}

/// Missing samples a channel may have before its shot's data are invalid for acceptance
/// and scoring, by default: 0.1 % of the samples expected (1 in 1000; at 10 kHz over a
/// 3 s record, 30 samples). A gap is filled by linear interpolation for the filters, and a
/// filled peak is a guess: a few isolated samples are tolerable, a lost burst is not.
pub const DEFAULT_MAX_MISSING_PCT: f64 = 0.1;

/// The `[acceptance]` section: data-completeness limits, % of each channel's expected
/// samples, per channel class (the node a channel comes from).
#[derive(Debug, Clone, PartialEq)]
pub struct DataAcceptance {
    /// Sled-node channels (`SLED_Motion`), %.
    pub max_missing_sled_pct: f64,
    /// Seat DAQ channels (load cells), %.
    pub max_missing_seat_pct: f64,
    /// Dummy DAQ channels (accelerometers), %.
    pub max_missing_dummy_pct: f64,
}

impl Default for DataAcceptance {
    fn default() -> Self {
        DataAcceptance {
            max_missing_sled_pct: DEFAULT_MAX_MISSING_PCT,
            max_missing_seat_pct: DEFAULT_MAX_MISSING_PCT,
            max_missing_dummy_pct: DEFAULT_MAX_MISSING_PCT,
        }
    }
}

impl DataAcceptance {
    /// The limit of a channel class (`sled`, `seat`, `dummy`), %; an unknown class gets
    /// the strictest.
    pub fn max_missing_pct(&self, class: &str) -> f64 {
        match class {
            "sled" => self.max_missing_sled_pct,
            "seat" => self.max_missing_seat_pct,
            "dummy" => self.max_missing_dummy_pct,
            _ => self
                .max_missing_sled_pct
                .min(self.max_missing_seat_pct)
                .min(self.max_missing_dummy_pct),
        }
    }
}

/// Where the rig key (HOST_Arm/HOST_Fire authentication) comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KeySource {
    /// The public test key of the userspace virtual bus.
    Test,
    /// A key file: as written in the rig file, then resolved by
    /// [`crate::load::load_rig`] (relative to the rig file) and by
    /// [`crate::key::read_key`] (`~/`).
    File(std::path::PathBuf),
}

/// The `[record]` section.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordSection {
    /// Where a record is written whole when writing it to its own directory fails, as
    /// written (absolute, or `~/...` for the user's home); `None`: the user's state directory.
    pub fallback_dir: Option<String>,
}

/// A rig file.
#[derive(Debug, Clone, PartialEq)]
pub struct RigConfig {
    /// Name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// The bus.
    pub can: CanConfig,
    /// Control loop and arming.
    pub control: ControlConfig,
    /// The nodes, in file order.
    pub nodes: Vec<NodeConfig>,
    /// The sled's limits.
    pub sled: SledConfig,
    /// The channels, in file order.
    pub channels: Vec<ChannelConfig>,
    /// Data-completeness limits.
    pub acceptance: DataAcceptance,
    /// The mock rig's section, when present.
    pub mock: Option<MockSection>,
    /// The rig key's source (`[security]`).
    pub key: KeySource,
    /// Recording settings.
    pub record: RecordSection,
    /// `[sensors] file` as written (relative to the rig file), when given.
    pub sensor_file: Option<String>,
    /// The sensors of that file, once [`crate::sensor::resolve`]d against the
    /// channels (empty before, and for a rig without a sensor file).
    pub sensors: Vec<crate::sensor::Sensor>,
    /// Where the catalog of the rig's records is kept (`[catalog]`).
    pub catalog: crate::catalog::CatalogSection,
}

impl RigConfig {
    /// The profiler's view of this rig, for the planned payload.
    pub fn rig_limits(&self) -> RigLimits {
        self.rig_limits_with_payload(self.sled.payload_mass_kg)
    }

    /// The profiler's view of this rig for a given payload, kg.
    pub fn rig_limits_with_payload(&self, payload_kg: f64) -> RigLimits {
        let s = &self.sled;
        RigLimits {
            max_accel_mps2: s.max_accel_mps2,
            max_jerk_mps3: s.max_jerk_mps3,
            actuator_bandwidth_hz: s.actuator_bandwidth_hz,
            max_velocity_mps: s.max_velocity_mps,
            stroke_m: s.stroke_m,
            stroke_margin_m: s.stroke_margin_m,
            moving_mass_kg: s.carriage_mass_kg + payload_kg,
            max_thrust_n: s.max_thrust_n,
            braking_decel_mps2: s.braking_decel_mps2,
            control_rate_hz: self.control.rate_hz,
            pre_shot_hold_s: self.control.pre_shot_hold_s,
            coast_s: s.coast_s,
            post_hold_s: s.post_hold_s,
        }
    }

    /// A node by name.
    pub fn node(&self, name: &str) -> Option<&NodeConfig> {
        self.nodes.iter().find(|n| n.name == name)
    }

    /// The node of a kind (the first, for DAQ nodes).
    pub fn node_of_kind(&self, kind: NodeKind) -> Option<&NodeConfig> {
        self.nodes.iter().find(|n| n.kind == kind)
    }

    /// Every channel's sensor, in channel order (channels without one are
    /// left out).
    pub fn used_sensors(&self) -> Vec<crate::sensor::UsedSensor> {
        self.channels
            .iter()
            .filter_map(|c| {
                let serial = c.sensor.as_ref()?;
                let sensor = self.sensors.iter().find(|s| &s.serial == serial)?;
                Some(crate::sensor::UsedSensor {
                    channel: c.name.clone(),
                    sensor: sensor.clone(),
                })
            })
            .collect()
    }

    /// A channel by name.
    pub fn channel(&self, name: &str) -> Option<&ChannelConfig> {
        self.channels.iter().find(|c| c.name == name)
    }
}
