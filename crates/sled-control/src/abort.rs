//! The one abort cause of a shot: [`AbortReason`], with its text (its
//! `Display`, what the record and the operator read) and its code on the
//! wire ([`AbortReason::wire`], `HOST_Abort.Reason`).
//!
//! The control engine cannot allocate, so it reports its own aborts as a
//! [`CtlAbort`]: the same causes by index (node, input, monitored channel)
//! instead of by name. [`CtlAbort::reason`] turns one into its
//! [`AbortReason`] with the names an [`AbortNames`] gives; the limit
//! monitor's findings ([`Violation`]) are one kind of `CtlAbort`. The wire
//! code of a `CtlAbort` is the one of its `AbortReason` (a test checks every
//! kind), so what the sled is told and what the record says never differ.

use std::fmt;

use sled_protocol::msg::{AbortReason as WireReason, DaqState};

use crate::limits::Violation;

/// Which kinematic limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitKind {
    /// The sled position past the track's end stop margin.
    OverTravel,
    /// The sled speed past the rig's maximum.
    OverSpeed,
}

impl LimitKind {
    /// What is limited, as the abort's text says it.
    pub fn what(self) -> &'static str {
        match self {
            LimitKind::OverTravel => "sled position (over-travel)",
            LimitKind::OverSpeed => "sled speed (over-speed)",
        }
    }
}

/// Why a shot was aborted: the one abort cause, recorded as the test's
/// outcome and sent on the wire as [`AbortReason::wire`].
#[derive(Debug, Clone, PartialEq)]
pub enum AbortReason {
    /// The operator pressed abort or Ctrl-C.
    Operator,
    /// A node's heartbeat was missed for the configured number of periods.
    HeartbeatLost { node: String },
    /// A kinematic limit was exceeded (over-travel, over-speed).
    LimitExceeded {
        kind: LimitKind,
        value: f64,
        limit: f64,
        unit: String,
    },
    /// A measurement channel reached its range.
    ChannelSaturated { channel: String },
    /// A measurement channel stopped changing while the sled accelerated.
    ChannelStuck { channel: String, duration_ms: f64 },
    /// The measured sled acceleration left the command by more than allowed.
    AccelOffCommand {
        error_g: f64,
        allowed_g: f64,
        duration_ms: f64,
    },
    /// The recorder's queue overflowed: data would be lost.
    RecorderOverflow { channel: String },
    /// The control loop overran its deadline too many times in a row.
    OverrunStreak { count: u32 },
    /// The sled node reported a fault.
    SledFault { code: u32, text: String },
    /// The sled node went safe on its own (its watchdog, or a local trip).
    SledWentSafe { text: String },
    /// A DAQ node reported a fault during the shot.
    NodeFault { node: String, text: String },
    /// The shot's sequence could not go on (the sled did not take the fire,
    /// did not come to rest, refused a command).
    Sequence { text: String },
}

impl fmt::Display for AbortReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AbortReason::Operator => write!(f, "operator abort"),
            AbortReason::HeartbeatLost { node } => write!(f, "heartbeat lost: {node}"),
            AbortReason::LimitExceeded {
                kind,
                value,
                limit,
                unit,
            } => write!(
                f,
                "limit exceeded: {} {value:.3} {unit} > {limit:.3} {unit}",
                kind.what()
            ),
            AbortReason::ChannelSaturated { channel } => {
                write!(f, "channel at saturation: {channel}")
            }
            AbortReason::ChannelStuck {
                channel,
                duration_ms,
            } => write!(
                f,
                "channel stuck: {channel} did not change for {duration_ms:.0} ms while the sled accelerated"
            ),
            AbortReason::AccelOffCommand {
                error_g,
                allowed_g,
                duration_ms,
            } => write!(
                f,
                "sled acceleration off the command by {error_g:.2} g (allowed {allowed_g:.2} g) for {duration_ms:.1} ms"
            ),
            AbortReason::RecorderOverflow { channel } => {
                write!(f, "recorder overflow on {channel}")
            }
            AbortReason::OverrunStreak { count } => {
                write!(f, "control loop overran {count} periods in a row")
            }
            AbortReason::SledFault { code, text } => write!(f, "sled fault {code}: {text}"),
            AbortReason::SledWentSafe { text } => write!(f, "sled went safe: {text}"),
            AbortReason::NodeFault { node, text } => write!(f, "node {node} fault: {text}"),
            AbortReason::Sequence { text } => f.write_str(text),
        }
    }
}

impl AbortReason {
    /// The code on the wire (`HOST_Abort.Reason`, docs/protocol.md).
    pub fn wire(&self) -> WireReason {
        match self {
            AbortReason::Operator => WireReason::Operator,
            AbortReason::HeartbeatLost { .. } => WireReason::HeartbeatLost,
            AbortReason::LimitExceeded {
                kind: LimitKind::OverTravel,
                ..
            } => WireReason::OverTravel,
            AbortReason::LimitExceeded {
                kind: LimitKind::OverSpeed,
                ..
            } => WireReason::OverSpeed,
            AbortReason::ChannelSaturated { .. } => WireReason::ChannelSaturated,
            AbortReason::ChannelStuck { .. } => WireReason::NodeFault,
            AbortReason::AccelOffCommand { .. } => WireReason::AccelDeviation,
            AbortReason::RecorderOverflow { .. } => WireReason::RecorderOverflow,
            AbortReason::OverrunStreak { .. } => WireReason::ControlOverrun,
            AbortReason::SledFault { .. }
            | AbortReason::NodeFault { .. }
            | AbortReason::SledWentSafe { .. } => WireReason::NodeFault,
            AbortReason::Sequence { .. } => WireReason::Internal,
        }
    }
}

/// The names a [`CtlAbort`] is said with.
pub trait AbortNames {
    /// A node by watchdog index: 0 the sled, then the DAQ nodes.
    fn node(&self, watch_index: usize) -> String;
    /// The channel on input `input` of DAQ node `daq` (0-based).
    fn daq_input(&self, daq: usize, input: usize) -> String;
    /// A channel of the limit monitor by index.
    fn monitor_channel(&self, index: usize) -> String;
    /// The sled's last refusal of a command, or "none".
    fn last_refusal(&self) -> String;
}

/// Why the control thread aborted on its own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CtlAbort {
    /// A limit of the monitor (channel indices into the channel map's DAQ channels).
    Limit(Violation),
    /// The watchdog lost node `node` (watchdog index: 0 sled, then the DAQ nodes).
    NodeLost { node: usize, silent_ns: u64 },
    /// A DAQ heartbeat reported input `input` of node `node` at its range.
    SaturatedInput { node: usize, input: usize },
    /// A node reported a fault during the shot.
    DaqFault { node: usize, faults: u8 },
    /// A DAQ node's heartbeat says it no longer streams (it rebooted or was
    /// reset mid-shot).
    DaqStopped { node: usize, state: DaqState },
    /// The loop overran its deadline this many times in a row.
    OverrunStreak { count: u32 },
    /// A recorder queue dropped data.
    RecorderOverflow { lost: u64 },
    /// The sled went Safe or Fault on its own during the shot.
    SledWentSafe { reason: WireReason, faults: u16 },
    /// The sled did not start firing after `HOST_Fire`.
    FireNotTaken,
    /// The shot did not come to rest in time after the profile ended.
    NoRest,
    /// The supervisor's command queue was abandoned (the supervisor is gone)
    /// while a shot was armed or flying.
    SupervisorGone,
}

impl CtlAbort {
    /// The cause, said with `names`.
    pub fn reason(&self, names: &dyn AbortNames) -> AbortReason {
        match *self {
            CtlAbort::Limit(v) => v.reason(&|i| names.monitor_channel(i)),
            CtlAbort::NodeLost { node, .. } => AbortReason::HeartbeatLost {
                node: names.node(node),
            },
            CtlAbort::SaturatedInput { node, input } => AbortReason::ChannelSaturated {
                channel: names.daq_input(node, input),
            },
            CtlAbort::DaqFault { node, faults } => AbortReason::NodeFault {
                node: names.node(node + 1),
                text: if faults & 0x80 != 0 {
                    format!("state Fault ({})", daq_fault_text(faults & 0x7f))
                } else {
                    daq_fault_text(faults)
                },
            },
            CtlAbort::DaqStopped { node, state } => AbortReason::NodeFault {
                node: names.node(node + 1),
                text: format!("it stopped streaming mid-shot (now {state}: rebooted or reset)"),
            },
            CtlAbort::OverrunStreak { count } => AbortReason::OverrunStreak { count },
            CtlAbort::RecorderOverflow { lost } => AbortReason::RecorderOverflow {
                channel: format!("{lost} message(s) dropped by a full recorder queue"),
            },
            CtlAbort::SledWentSafe { reason, faults } => AbortReason::SledWentSafe {
                text: format!(
                    "its reason {reason}, latched faults: {}",
                    sled_fault_text(faults)
                ),
            },
            CtlAbort::FireNotTaken => AbortReason::Sequence {
                text: format!(
                    "the sled did not start firing after HOST_Fire (its last refusal: {})",
                    names.last_refusal()
                ),
            },
            CtlAbort::NoRest => AbortReason::Sequence {
                text: "the sled did not come to rest after the profile".into(),
            },
            CtlAbort::SupervisorGone => AbortReason::Sequence {
                text: "the supervisor stopped taking part in the shot".into(),
            },
        }
    }

    /// The code on the wire (`HOST_Abort.Reason`), without naming anything
    /// (the control engine sends it from its tick): the same as
    /// `self.reason(..).wire()`.
    pub fn wire(&self) -> WireReason {
        match self {
            CtlAbort::Limit(v) => match v {
                Violation::OverTravel { .. } => WireReason::OverTravel,
                Violation::OverSpeed { .. } => WireReason::OverSpeed,
                Violation::AccelOffCommand { .. } => WireReason::AccelDeviation,
                Violation::ChannelSaturated { .. } => WireReason::ChannelSaturated,
                Violation::ChannelStuck { .. } => WireReason::NodeFault,
            },
            CtlAbort::NodeLost { .. } => WireReason::HeartbeatLost,
            CtlAbort::SaturatedInput { .. } => WireReason::ChannelSaturated,
            CtlAbort::DaqFault { .. } => WireReason::NodeFault,
            CtlAbort::DaqStopped { .. } => WireReason::NodeFault,
            CtlAbort::OverrunStreak { .. } => WireReason::ControlOverrun,
            CtlAbort::RecorderOverflow { .. } => WireReason::RecorderOverflow,
            CtlAbort::SledWentSafe { .. } => WireReason::NodeFault,
            CtlAbort::FireNotTaken => WireReason::Internal,
            CtlAbort::NoRest => WireReason::Internal,
            CtlAbort::SupervisorGone => WireReason::Internal,
        }
    }
}

/// Names of the sled's latched fault bits, in [`SledStatusLite::faults`] order.
pub const SLED_FAULT_NAMES: [&str; 10] = [
    "Watchdog",
    "OverTravel",
    "OverSpeed",
    "SetpointDeviation",
    "SetpointLost",
    "Profile",
    "Actuator",
    "Brake",
    "BusError",
    "Internal",
];

/// The sled's fault bits as words (`OverTravel, Brake`).
pub fn sled_fault_text(bits: u16) -> String {
    bit_names(&SLED_FAULT_NAMES, u32::from(bits))
}

/// The names of the set bits of `bits` (bit i named `names[i]`), or "none".
fn bit_names(names: &[&str], bits: u32) -> String {
    let set: Vec<&str> = names
        .iter()
        .enumerate()
        .filter(|(i, _)| bits & (1 << i) != 0)
        .map(|(_, n)| *n)
        .collect();
    if set.is_empty() {
        "none".into()
    } else {
        set.join(", ")
    }
}

/// Names of a DAQ node's fault bits.
pub const DAQ_FAULT_NAMES: [&str; 4] = ["Adc", "Overrun", "Config", "SyncLost"];

/// A DAQ node's fault bits as words.
pub fn daq_fault_text(bits: u8) -> String {
    bit_names(&DAQ_FAULT_NAMES, u32::from(bits))
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Names;
    impl AbortNames for Names {
        fn node(&self, i: usize) -> String {
            format!("node{i}")
        }
        fn daq_input(&self, daq: usize, input: usize) -> String {
            format!("daq{daq}.in{input}")
        }
        fn monitor_channel(&self, i: usize) -> String {
            format!("ch{i}")
        }
        fn last_refusal(&self) -> String {
            "none".into()
        }
    }

    /// One of every kind the control engine can abort with.
    fn every_ctl_abort() -> Vec<CtlAbort> {
        vec![
            CtlAbort::Limit(Violation::OverTravel {
                position_m: 4.1,
                limit_m: 4.0,
            }),
            CtlAbort::Limit(Violation::OverSpeed {
                velocity_mps: 26.0,
                limit_mps: 25.0,
            }),
            CtlAbort::Limit(Violation::AccelOffCommand {
                error_g: 6.0,
                allowed_g: 5.0,
                duration_ms: 12.0,
            }),
            CtlAbort::Limit(Violation::ChannelSaturated { channel: 1 }),
            CtlAbort::Limit(Violation::ChannelStuck {
                channel: 2,
                duration_ms: 30.0,
            }),
            CtlAbort::NodeLost {
                node: 1,
                silent_ns: 60_000_000,
            },
            CtlAbort::SaturatedInput { node: 0, input: 3 },
            CtlAbort::DaqFault {
                node: 0,
                faults: 0x81,
            },
            CtlAbort::DaqStopped {
                node: 1,
                state: DaqState::Idle,
            },
            CtlAbort::OverrunStreak { count: 5 },
            CtlAbort::RecorderOverflow { lost: 3 },
            CtlAbort::SledWentSafe {
                reason: WireReason::HeartbeatLost,
                faults: 1,
            },
            CtlAbort::FireNotTaken,
            CtlAbort::NoRest,
            CtlAbort::SupervisorGone,
        ]
    }

    #[test]
    fn a_control_abort_has_the_wire_code_of_its_cause() {
        for c in every_ctl_abort() {
            let reason = c.reason(&Names);
            assert_eq!(c.wire(), reason.wire(), "{c:?} → {reason}");
        }
    }

    #[test]
    fn a_control_abort_is_said_with_the_names_given() {
        let said = |c: CtlAbort| c.reason(&Names).to_string();
        assert_eq!(
            said(CtlAbort::NodeLost {
                node: 1,
                silent_ns: 1
            }),
            "heartbeat lost: node1"
        );
        assert_eq!(
            said(CtlAbort::SaturatedInput { node: 0, input: 3 }),
            "channel at saturation: daq0.in3"
        );
        assert_eq!(
            said(CtlAbort::DaqFault {
                node: 0,
                faults: 0x81
            }),
            "node node1 fault: state Fault (Adc)"
        );
        assert_eq!(
            said(CtlAbort::Limit(Violation::OverTravel {
                position_m: 4.1,
                limit_m: 4.0
            })),
            "limit exceeded: sled position (over-travel) 4.100 m > 4.000 m"
        );
    }
}
