//! Which measurement channel arrives in which frame, and how raw DAQ counts
//! become engineering units.
//!
//! The DBC has two DAQ nodes: `DAQ_SEAT` (6 inputs, 5 sample sets per
//! frame) and `DAQ_DUMMY` (4 inputs, 7 sets). A rig's DAQ node is the DBC's
//! node of the same name (`seat_daq` is `DAQ_SEAT`:
//! `sled_config::protocol::daq_layout_for`, which the rig reader and the
//! mock rig use too).
//!
//! **Scaling of counts.** A channel's amplifier is set so that its full
//! scale fills the 16-bit converter: ±32767 counts are ±(sensitivity ×
//! full scale) volts, and the input voltage is `offset + sensitivity ×
//! value` (the rig file's `sensitivity` and `offset`). So
//! `value = (counts / 32767 · sensitivity · full_scale − offset) / sensitivity`,
//! and ±32767 counts is the channel at its range (which the limits and the
//! pre-shot checks treat as saturation).

use sled_config::{ChannelConfig, ChannelSource, NodeKind, RigConfig, SledSignal};

use crate::error::{HostError, Result};

/// Counts at the converter's positive full scale.
pub const FULL_SCALE_COUNTS: f64 = 32767.0;

/// Which DBC message pair a DAQ node speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DaqKind {
    /// `DAQ_SEAT_Heartbeat` / `DAQ_SEAT_Samples`.
    Seat,
    /// `DAQ_DUMMY_Heartbeat` / `DAQ_DUMMY_Samples`.
    Dummy,
}

impl DaqKind {
    /// Inputs in each sample set of its frame.
    pub const fn inputs(self) -> usize {
        match self {
            DaqKind::Seat => 6,
            DaqKind::Dummy => 4,
        }
    }

    /// Sample sets in each frame.
    pub const fn sets(self) -> usize {
        match self {
            DaqKind::Seat => 5,
            DaqKind::Dummy => 7,
        }
    }

    /// The channel class its missing-sample limit is set for (the rig's `[acceptance]`).
    pub const fn class(self) -> &'static str {
        match self {
            DaqKind::Seat => "seat",
            DaqKind::Dummy => "dummy",
        }
    }

    /// The DBC node name.
    pub const fn dbc_name(self) -> &'static str {
        match self {
            DaqKind::Seat => "DAQ_SEAT",
            DaqKind::Dummy => "DAQ_DUMMY",
        }
    }

    /// The `HOST_StateRequest.Target` for this node.
    pub fn target(self) -> sled_protocol::msg::NodeTarget {
        match self {
            DaqKind::Seat => sled_protocol::msg::NodeTarget::DaqSeat,
            DaqKind::Dummy => sled_protocol::msg::NodeTarget::DaqDummy,
        }
    }
}

/// One DAQ node of the rig.
#[derive(Debug, Clone, PartialEq)]
pub struct DaqNode {
    /// The rig's name for it (`seat_daq`).
    pub name: String,
    pub kind: DaqKind,
    /// The rig file's sample rate, Hz.
    pub config_rate_hz: f64,
    /// Heartbeat timeout, s.
    pub heartbeat_timeout_s: f64,
    /// Channel index (into [`ChannelMap::channels`]) of each input, if used.
    pub input_channel: Vec<Option<usize>>,
}

/// One DAQ measurement channel.
#[derive(Debug, Clone, PartialEq)]
pub struct DaqChannel {
    pub config: ChannelConfig,
    /// Index into [`ChannelMap::daq`].
    pub node: usize,
    /// Input on that node's sample set.
    pub input: usize,
    /// Volts per count.
    volts_per_count: f64,
    sensitivity_v_per_unit: f64,
    offset_v: f64,
}

impl DaqChannel {
    /// The value (channel unit) of a raw count, before zeroing.
    pub fn value(&self, counts: i16) -> f64 {
        (f64::from(counts) * self.volts_per_count - self.offset_v) / self.sensitivity_v_per_unit
    }

    /// The raw count of a value (what a sensor at `value` would send): the
    /// inverse of [`DaqChannel::value`], rounded and clipped to 16 bits.
    pub fn counts(&self, value: f64) -> i16 {
        let c = ((self.offset_v + self.sensitivity_v_per_unit * value) / self.volts_per_count)
            .round()
            .clamp(-32768.0, 32767.0);
        c as i16
    }

    pub fn name(&self) -> &str {
        &self.config.name
    }
}

/// The rig's channels as the host decodes them.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelMap {
    pub daq: Vec<DaqNode>,
    /// Every DAQ channel, in rig-file order.
    pub channels: Vec<DaqChannel>,
    /// The rig's sled-node channel of each signal, if it lists one.
    pub sled_accel: Option<ChannelConfig>,
    pub sled_velocity: Option<ChannelConfig>,
    pub sled_position: Option<ChannelConfig>,
    /// The sled node's `SLED_Motion` rate, Hz (the rig file's, else the control rate).
    pub sled_rate_hz: f64,
}

fn record_name_ok(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl ChannelMap {
    /// Maps the rig's nodes and channels onto the DBC's messages; anything
    /// that cannot be carried is a configuration error naming the channel.
    pub fn new(rig: &RigConfig, file: &str) -> Result<ChannelMap> {
        let bad = |why: String| HostError::config(file, why);
        let daq_nodes: Vec<_> = rig
            .nodes
            .iter()
            .filter(|n| n.kind == NodeKind::Daq)
            .collect();
        if daq_nodes.len() > 2 {
            return Err(bad(format!(
                "{} DAQ nodes, but the CAN database has two (DAQ_SEAT, DAQ_DUMMY)",
                daq_nodes.len()
            )));
        }
        let Some(sled_node) = rig.node_of_kind(NodeKind::Sled) else {
            return Err(bad("no sled node (`kind = \"sled\"`) in [nodes]".into()));
        };
        let mut daq: Vec<DaqNode> = Vec::with_capacity(daq_nodes.len());
        for n in &daq_nodes {
            let kind = match sled_config::protocol::daq_layout_for(&n.name).map(|l| l.node) {
                Some("DAQ_SEAT") => DaqKind::Seat,
                Some("DAQ_DUMMY") => DaqKind::Dummy,
                _ => {
                    return Err(bad(format!(
                        "DAQ node `{}` is neither of the database's DAQ nodes (`seat_daq` = DAQ_SEAT, `dummy_daq` = DAQ_DUMMY)",
                        n.name
                    )));
                }
            };
            if let Some(other) = daq.iter().find(|d| d.kind == kind) {
                return Err(bad(format!(
                    "DAQ nodes `{}` and `{}` are both the database's {}",
                    other.name,
                    n.name,
                    kind.dbc_name()
                )));
            }
            daq.push(DaqNode {
                name: n.name.clone(),
                kind,
                config_rate_hz: n.sample_rate_hz.unwrap_or(0.0),
                heartbeat_timeout_s: n.heartbeat_timeout_s,
                input_channel: vec![None; kind.inputs()],
            });
        }
        let mut map = ChannelMap {
            daq: Vec::new(),
            channels: Vec::new(),
            sled_accel: None,
            sled_velocity: None,
            sled_position: None,
            sled_rate_hz: sled_node.sample_rate_hz.unwrap_or(rig.control.rate_hz),
        };
        for ch in &rig.channels {
            match ch.source {
                ChannelSource::Sled(sig) => {
                    let slot = match sig {
                        SledSignal::Accel => &mut map.sled_accel,
                        SledSignal::Velocity => &mut map.sled_velocity,
                        SledSignal::Position => &mut map.sled_position,
                    };
                    if slot.is_some() {
                        return Err(bad(format!(
                            "channel `{}`: the sled's {} is already channel `{}`",
                            ch.name,
                            sig.name(),
                            slot.as_ref().map_or("", |c| c.name.as_str())
                        )));
                    }
                    *slot = Some(ch.clone());
                }
                ChannelSource::DaqInput(input) => {
                    if !record_name_ok(&ch.name) {
                        return Err(bad(format!(
                            "channel `{}`: a recorded channel name has letters, digits and `_` only",
                            ch.name
                        )));
                    }
                    let Some(node) = daq.iter().position(|n| n.name == ch.node) else {
                        return Err(bad(format!(
                            "channel `{}`: node `{}` is not a DAQ node",
                            ch.name, ch.node
                        )));
                    };
                    let input = usize::from(input);
                    let kind = daq[node].kind;
                    if input >= kind.inputs() {
                        return Err(bad(format!(
                            "channel `{}`: input {input} does not exist on the wire: node `{}` is the database's {}, whose sample sets carry {} inputs (0 to {})",
                            ch.name,
                            ch.node,
                            kind.dbc_name(),
                            kind.inputs(),
                            kind.inputs() - 1
                        )));
                    }
                    if let Some(other) = daq[node].input_channel[input] {
                        return Err(bad(format!(
                            "channel `{}`: input {input} of `{}` is already channel `{}`",
                            ch.name, ch.node, map.channels[other].config.name
                        )));
                    }
                    let Some(cal) = ch.calibration else {
                        return Err(bad(format!(
                            "channel `{}`: a DAQ channel needs its sensitivity",
                            ch.name
                        )));
                    };
                    daq[node].input_channel[input] = Some(map.channels.len());
                    map.channels.push(DaqChannel {
                        config: ch.clone(),
                        node,
                        input,
                        volts_per_count: cal.sensitivity_v_per_unit * ch.full_scale
                            / FULL_SCALE_COUNTS,
                        sensitivity_v_per_unit: cal.sensitivity_v_per_unit,
                        offset_v: cal.offset_v,
                    });
                }
            }
        }
        map.daq = daq;
        Ok(map)
    }

    /// The DAQ node speaking `kind`, if the rig has one.
    pub fn node_of(&self, kind: DaqKind) -> Option<usize> {
        self.daq.iter().position(|n| n.kind == kind)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use sled_config::builtin;

    #[test]
    fn the_mock_rig_maps_onto_the_database() {
        let rig = builtin::mock_rig().unwrap();
        let map = ChannelMap::new(&rig, "mock.toml").unwrap();
        assert_eq!(map.daq.len(), 2);
        assert_eq!(map.daq[0].kind, DaqKind::Seat);
        assert_eq!(map.daq[1].kind, DaqKind::Dummy);
        assert!(map.sled_accel.is_some() && map.sled_position.is_some());
        let belt = map
            .channels
            .iter()
            .find(|c| c.name() == "belt_load")
            .unwrap();
        assert_eq!((belt.node, belt.input), (0, 3));
        // Full scale fills the converter; counts and values invert.
        assert!((belt.value(32767) - 8000.0).abs() < 1e-9);
        assert!((belt.value(-32767) + 8000.0).abs() < 1e-9);
        for v in [-7999.0, -12.3, 0.0, 0.25, 4321.0] {
            let back = belt.value(belt.counts(v));
            assert!(
                (back - v).abs() <= 8000.0 / 32767.0 / 2.0 + 1e-9,
                "{v} -> {back}"
            );
        }
        assert_eq!(belt.counts(1e9), 32767);
    }

    #[test]
    fn inputs_beyond_the_frame_are_refused() {
        let mut rig = builtin::mock_rig().unwrap();
        let i = rig
            .channels
            .iter()
            .position(|c| c.name == "head_accel_z")
            .unwrap();
        rig.channels[i].source = ChannelSource::DaqInput(5);
        let e = ChannelMap::new(&rig, "mock.toml").unwrap_err().to_string();
        assert!(e.contains("head_accel_z") && e.contains("DAQ_DUMMY"), "{e}");
    }
}
