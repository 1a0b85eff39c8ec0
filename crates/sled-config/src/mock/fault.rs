//! Fault injection specs of the mock rig, one syntax for `sledctl mock-rig
//! --fault SPEC` and for `faults = [...]` in `[mock]`:
//!
//! ```text
//! TARGET:KIND[=VALUE][@START][+DURATION]
//!
//!   dummy_daq:silent@50ms        the dummy DAQ node stops sending 50 ms after the fire
//!   sled:silent@0.3s+100ms       the sled node is silent for 100 ms
//!   seat_daq:drop=20%            a fifth of the seat node's frames are lost (from the start)
//!   sled:delay=3ms@0s            every sled frame leaves 3 ms late from the fire on
//!   dummy_daq:bus_off@0.1s+50ms  the node's controller is off the bus for 50 ms
//!   seat_daq:reboot@0.1s         the DAQ node restarts 100 ms after the fire: counters
//!                                and clock from zero, back to Init, not streaming
//!   dummy_daq:clock_jump=5ms@0.1s  the DAQ node's clock jumps 5 ms ahead (once)
//!   belt_load:stuck@20ms         the channel holds the value it had 20 ms after the fire
//!   head_accel_x:saturated=-@0.2s  the channel reads its negative full scale
//!   brake:weak=30%               the brake gives 30 % of its capacity (default 30 %)
//!   brake:fail@0.5s              no brake at all: the sled over-travels into the end stop
//!   stroke:short=4m              the track ends 4 m from the start (default half the stroke)
//!   interlock:open=door          an interlock is open (estop, door, hydraulic, brake, home, track_clear)
//! ```
//!
//! TARGET is a node (its name in the rig file, or the protocol's: `daq_dummy`,
//! `DAQ_SEAT`, `sled`), a channel of the rig, or one of the words `brake`,
//! `stroke`, `interlock`. START is a time after the sled accepts `HOST_Fire`
//! (without it the fault is there from the rig's start); DURATION limits it
//! (without it the fault lasts until the rig stops).

use std::fmt;

use sled_units::{Dimension, Expected, parse_as};

use crate::channel::ChannelConfig;
use crate::rig::NodeKind;

/// One of the sled node's interlocks (`SLED_Status.Ilk*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Interlock {
    Estop,
    Door,
    Hydraulic,
    Brake,
    Home,
    TrackClear,
}

impl Interlock {
    /// Every interlock, in `SLED_Status` order.
    pub const ALL: [Interlock; 6] = [
        Interlock::Estop,
        Interlock::Door,
        Interlock::Hydraulic,
        Interlock::Brake,
        Interlock::Home,
        Interlock::TrackClear,
    ];

    /// The name in fault specs.
    pub fn name(self) -> &'static str {
        match self {
            Interlock::Estop => "estop",
            Interlock::Door => "door",
            Interlock::Hydraulic => "hydraulic",
            Interlock::Brake => "brake",
            Interlock::Home => "home",
            Interlock::TrackClear => "track_clear",
        }
    }

    fn from_name(s: &str) -> Option<Interlock> {
        Interlock::ALL.into_iter().find(|i| i.name() == s)
    }
}

/// What a fault targets, with the rig's own names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FaultTarget {
    /// A node (its name in `[nodes]`).
    Node(String),
    /// A channel (its name in `[[channel]]`).
    Channel(String),
    /// The sled's brake.
    Brake,
    /// The track (its length to the end stop).
    Stroke,
    /// The interlock chain.
    Interlock,
}

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// The node sends nothing.
    Silent,
    /// Each frame the node sends is lost with this probability.
    Drop { probability: f64 },
    /// Each frame the node sends leaves this much later (order kept).
    Delay { delay_s: f64 },
    /// The node's controller is off the bus: it neither sends nor receives.
    BusOff,
    /// The channel holds the value it had when the fault started.
    Stuck,
    /// The channel reads its full scale, with this sign (+1 or −1).
    Saturated { sign: f64 },
    /// The brake gives this fraction of its capacity.
    BrakeWeak { fraction: f64 },
    /// The track ends this far from the start, m (`None`: half the rig's stroke).
    StrokeShort { stroke_m: Option<f64> },
    /// This interlock is open.
    InterlockOpen { interlock: Interlock },
    /// The (DAQ) node restarts when the fault begins: sequence counters and
    /// clock from zero, back to Init; it streams again only when asked.
    Reboot,
    /// The (DAQ) node's clock jumps by this much when the fault begins, s
    /// (forward when positive).
    ClockJump { jump_s: f64 },
}

/// When a fault starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultStart {
    /// From the rig's start.
    Always,
    /// This long after the sled accepted the fire, s.
    AfterFire(f64),
}

/// One injected fault.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSpec {
    /// The spec as written.
    pub text: String,
    pub target: FaultTarget,
    pub kind: FaultKind,
    pub start: FaultStart,
    /// How long it lasts, s (`None`: until the rig stops).
    pub duration_s: Option<f64>,
}

impl fmt::Display for FaultSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

const NODE_KINDS: [&str; 6] = ["silent", "drop", "delay", "bus_off", "reboot", "clock_jump"];
const CHANNEL_KINDS: [&str; 2] = ["stuck", "saturated"];

/// The syntax, for error messages and `--help`.
pub const SYNTAX: &str = "TARGET:KIND[=VALUE][@START][+DURATION], e.g. `dummy_daq:silent@50ms`, `belt_load:stuck@20ms`, `brake:weak=30%`, `interlock:open=door`";

fn time(text: &str, what: &str) -> Result<f64, String> {
    let q = parse_as(text, &Expected::dim(Dimension::TIME))
        .map_err(|e| format!("{what} `{text}`: {e}"))?;
    let s = q.value_si();
    if !(s.is_finite() && s >= 0.0) {
        return Err(format!("{what} `{text}` must not be negative"));
    }
    Ok(s)
}

fn fraction(text: &str, what: &str) -> Result<f64, String> {
    let q = parse_as(text, &Expected::dim(Dimension::NONE))
        .map_err(|e| format!("{what} `{text}`: {e}"))?;
    let x = q.value_si();
    if !(0.0..=1.0).contains(&x) {
        return Err(format!(
            "{what} `{text}` is out of range: expected 0 to 100 %"
        ));
    }
    Ok(x)
}

impl FaultSpec {
    /// Parses a spec. Node and channel names are checked by
    /// [`FaultSpec::resolve`]; until then a node or channel target holds the
    /// name as written.
    pub fn parse(text: &str) -> Result<FaultSpec, String> {
        let t = text.trim();
        let bad = |why: String| format!("fault `{t}`: {why}; expected {SYNTAX}");
        // `saturated=+` would read as a duration: name the sign instead.
        let spelled = t
            .replace("saturated=+", "saturated=high")
            .replace("saturated=-", "saturated=low");
        let (target, rest) = spelled
            .split_once(':')
            .ok_or_else(|| bad("no `:` between target and kind".into()))?;
        let target = target.trim();
        if target.is_empty() {
            return Err(bad("no target".into()));
        }
        // KIND[=VALUE] then @START then +DURATION.
        let (head, timing) = match rest.find(['@', '+']) {
            Some(i) => (&rest[..i], &rest[i..]),
            None => (rest, ""),
        };
        let (kind, value) = match head.split_once('=') {
            Some((k, v)) => (k.trim(), Some(v.trim())),
            None => (head.trim(), None),
        };
        let (start, duration_s) = {
            let (at, plus) = match timing.strip_prefix('@') {
                Some(r) => match r.split_once('+') {
                    Some((a, d)) => (Some(a), Some(d)),
                    None => (Some(r), None),
                },
                None => (None, timing.strip_prefix('+')),
            };
            let start = match at {
                Some(a) => FaultStart::AfterFire(time(a.trim(), "start").map_err(bad)?),
                None => FaultStart::Always,
            };
            let dur = match plus {
                Some(d) => {
                    let s = time(d.trim(), "duration").map_err(bad)?;
                    if s <= 0.0 {
                        return Err(bad(format!("duration `{d}` must be > 0")));
                    }
                    Some(s)
                }
                None => None,
            };
            (start, dur)
        };
        let no_value = |k: &str| -> Result<(), String> {
            match value {
                Some(v) => Err(bad(format!("`{k}` takes no value, got `={v}`"))),
                None => Ok(()),
            }
        };
        let need = |k: &str, example: &str| -> Result<&str, String> {
            value.ok_or_else(|| bad(format!("`{k}` needs a value, e.g. `{k}={example}`")))
        };
        let (target, kind) = match (target, kind) {
            ("brake", "weak") => {
                let f = match value {
                    Some(v) => fraction(v, "brake fraction").map_err(bad)?,
                    None => 0.3,
                };
                (FaultTarget::Brake, FaultKind::BrakeWeak { fraction: f })
            }
            // The over-travel fault: no brake at all, so the sled runs on past
            // its travel limit into the end-stop buffer.
            ("brake", "fail") => {
                no_value("fail")?;
                (FaultTarget::Brake, FaultKind::BrakeWeak { fraction: 0.0 })
            }
            ("brake", k) => {
                return Err(bad(format!("the brake can be `weak` or `fail`, not `{k}`")));
            }
            ("stroke", "short") => {
                let stroke_m = match value {
                    Some(v) => {
                        let q = parse_as(v, &Expected::dim(Dimension::LENGTH))
                            .map_err(|e| bad(format!("stroke `{v}`: {e}")))?;
                        if q.value_si() <= 0.0 {
                            return Err(bad(format!("stroke `{v}` must be > 0")));
                        }
                        Some(q.value_si())
                    }
                    None => None,
                };
                (FaultTarget::Stroke, FaultKind::StrokeShort { stroke_m })
            }
            ("stroke", k) => return Err(bad(format!("the stroke can be `short`, not `{k}`"))),
            ("interlock", "open") => {
                let name = value.unwrap_or("door");
                let interlock = Interlock::from_name(name).ok_or_else(|| {
                    let names: Vec<&str> = Interlock::ALL.iter().map(|i| i.name()).collect();
                    bad(format!(
                        "no interlock `{name}`: expected one of {}",
                        names.join(", ")
                    ))
                })?;
                (
                    FaultTarget::Interlock,
                    FaultKind::InterlockOpen { interlock },
                )
            }
            ("interlock", k) => {
                return Err(bad(format!("an interlock can be `open`, not `{k}`")));
            }
            (node, "silent") => {
                no_value("silent")?;
                (FaultTarget::Node(node.into()), FaultKind::Silent)
            }
            (node, "bus_off") => {
                no_value("bus_off")?;
                (FaultTarget::Node(node.into()), FaultKind::BusOff)
            }
            (node, "drop") => {
                let p = fraction(need("drop", "20%")?, "drop probability").map_err(bad)?;
                (
                    FaultTarget::Node(node.into()),
                    FaultKind::Drop { probability: p },
                )
            }
            (node, "delay") => {
                let d = time(need("delay", "3ms")?, "delay").map_err(bad)?;
                (
                    FaultTarget::Node(node.into()),
                    FaultKind::Delay { delay_s: d },
                )
            }
            (node, "reboot") => {
                no_value("reboot")?;
                (FaultTarget::Node(node.into()), FaultKind::Reboot)
            }
            (node, "clock_jump") => {
                let v = need("clock_jump", "5ms")?;
                let (sign, mag) = match v.strip_prefix('-') {
                    Some(m) => (-1.0, m),
                    None => (1.0, v.strip_prefix('+').unwrap_or(v)),
                };
                let d = time(mag.trim(), "clock jump").map_err(bad)?;
                if d == 0.0 {
                    return Err(bad(format!("clock jump `{v}` must not be zero")));
                }
                (
                    FaultTarget::Node(node.into()),
                    FaultKind::ClockJump { jump_s: sign * d },
                )
            }
            (ch, "stuck") => {
                no_value("stuck")?;
                (FaultTarget::Channel(ch.into()), FaultKind::Stuck)
            }
            (ch, "saturated") => {
                let sign = match value {
                    None | Some("high") => 1.0,
                    Some("low") => -1.0,
                    Some(v) => {
                        return Err(bad(format!(
                            "`saturated={v}`: expected `+` (or `high`) or `-` (or `low`)"
                        )));
                    }
                };
                (
                    FaultTarget::Channel(ch.into()),
                    FaultKind::Saturated { sign },
                )
            }
            (_, k) => {
                return Err(bad(format!(
                    "unknown kind `{k}`: a node can be {}, a channel {}, and `brake:weak`, `stroke:short`, `interlock:open`",
                    NODE_KINDS.join(", "),
                    CHANNEL_KINDS.join(", ")
                )));
            }
        };
        Ok(FaultSpec {
            text: t.to_string(),
            target,
            kind,
            start,
            duration_s,
        })
    }

    /// Parses a spec and checks it against `rig` ([`FaultSpec::parse`] then
    /// [`FaultSpec::resolve`]): what `sledctl mock-rig --fault` and the tests
    /// that inject faults call.
    pub fn parse_for(text: &str, rig: &crate::RigConfig) -> Result<FaultSpec, String> {
        let mut f = FaultSpec::parse(text)?;
        let nodes: Vec<(String, NodeKind)> =
            rig.nodes.iter().map(|n| (n.name.clone(), n.kind)).collect();
        f.resolve(&nodes, &rig.channels)?;
        Ok(f)
    }

    /// Checks the target against the rig's nodes and channels and rewrites a
    /// node given by its protocol name (`daq_dummy`) to the rig's name.
    pub fn resolve(
        &mut self,
        nodes: &[(String, NodeKind)],
        channels: &[ChannelConfig],
    ) -> Result<(), String> {
        let t = self.text.clone();
        match &mut self.target {
            FaultTarget::Node(name) => {
                let daq_only = matches!(self.kind, FaultKind::Reboot | FaultKind::ClockJump { .. });
                if let Some((n, kind)) = nodes.iter().find(|(n, _)| n == name) {
                    if *kind == NodeKind::Host {
                        return Err(format!(
                            "fault `{t}`: `{n}` is the host; the mock rig can silence the sled and DAQ nodes"
                        ));
                    }
                    if daq_only && *kind != NodeKind::Daq {
                        return Err(format!(
                            "fault `{t}`: `{n}` is not a DAQ node; reboot and clock_jump apply to DAQ nodes"
                        ));
                    }
                    return Ok(());
                }
                if daq_only && name.eq_ignore_ascii_case("sled") {
                    return Err(format!(
                        "fault `{t}`: the sled is not a DAQ node; reboot and clock_jump apply to DAQ nodes"
                    ));
                }
                let by_protocol = if name.eq_ignore_ascii_case("sled") {
                    nodes.iter().find(|(_, k)| *k == NodeKind::Sled)
                } else {
                    crate::protocol::daq_layout_for(name).and_then(|l| {
                        nodes.iter().find(|(n, k)| {
                            *k == NodeKind::Daq
                                && crate::protocol::daq_layout_for(n).map(|m| m.node)
                                    == Some(l.node)
                        })
                    })
                };
                match by_protocol {
                    Some((n, _)) => {
                        *name = n.clone();
                        Ok(())
                    }
                    None => {
                        let names: Vec<&str> = nodes
                            .iter()
                            .filter(|(_, k)| *k != NodeKind::Host)
                            .map(|(n, _)| n.as_str())
                            .collect();
                        Err(format!(
                            "fault `{t}`: no node `{name}` on this rig: expected one of {}",
                            names.join(", ")
                        ))
                    }
                }
            }
            FaultTarget::Channel(name) => match channels.iter().find(|c| &c.name == name) {
                Some(c) if matches!(c.source, crate::ChannelSource::DaqInput(_)) => Ok(()),
                Some(_) => Err(format!(
                    "fault `{t}`: `{name}` is a sled-node signal; stuck and saturated sensors are DAQ inputs"
                )),
                None => {
                    let names: Vec<&str> = channels
                        .iter()
                        .filter(|c| matches!(c.source, crate::ChannelSource::DaqInput(_)))
                        .map(|c| c.name.as_str())
                        .collect();
                    Err(format!(
                        "fault `{t}`: no DAQ channel `{name}` on this rig: expected one of {}",
                        names.join(", ")
                    ))
                }
            },
            FaultTarget::Brake | FaultTarget::Stroke | FaultTarget::Interlock => Ok(()),
        }
    }

    /// Whether the fault is in force at `now_s` (rig time), given when the
    /// sled fired (`None`: not yet).
    pub fn active(&self, now_s: f64, fired_at_s: Option<f64>) -> bool {
        let from = match self.start {
            FaultStart::Always => 0.0,
            FaultStart::AfterFire(d) => match fired_at_s {
                Some(f) => f + d,
                None => return false,
            },
        };
        now_s >= from && self.duration_s.is_none_or(|d| now_s < from + d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reboot_and_clock_jump_parse_and_apply_to_daq_nodes_only() {
        let f = FaultSpec::parse("seat_daq:reboot@0.1s").unwrap();
        assert_eq!(f.kind, FaultKind::Reboot);
        assert_eq!(f.start, FaultStart::AfterFire(0.1));
        let f = FaultSpec::parse("dummy_daq:clock_jump=-5ms@50ms").unwrap();
        assert_eq!(f.kind, FaultKind::ClockJump { jump_s: -0.005 });
        let e = FaultSpec::parse("seat_daq:clock_jump").unwrap_err();
        assert!(e.contains("needs a value"), "{e}");
        let e = FaultSpec::parse("seat_daq:reboot=1").unwrap_err();
        assert!(e.contains("takes no value"), "{e}");
        let nodes = vec![
            ("sled".to_string(), NodeKind::Sled),
            ("seat_daq".to_string(), NodeKind::Daq),
        ];
        let mut f = FaultSpec::parse("sled:reboot").unwrap();
        let e = f.resolve(&nodes, &[]).unwrap_err();
        assert!(e.contains("not a DAQ node"), "{e}");
        let mut f = FaultSpec::parse("seat_daq:reboot").unwrap();
        f.resolve(&nodes, &[]).unwrap();
    }

    #[test]
    fn specs_parse() {
        let f = FaultSpec::parse("daq_dummy:silent@0.05s").unwrap();
        assert_eq!(f.target, FaultTarget::Node("daq_dummy".into()));
        assert_eq!(f.kind, FaultKind::Silent);
        assert_eq!(f.start, FaultStart::AfterFire(0.05));
        assert_eq!(f.duration_s, None);
        let f = FaultSpec::parse("sled:silent@300ms+100ms").unwrap();
        assert_eq!(f.start, FaultStart::AfterFire(0.3));
        assert!((f.duration_s.unwrap() - 0.1).abs() < 1e-12);
        let f = FaultSpec::parse("seat_daq:drop=20%").unwrap();
        assert_eq!(f.kind, FaultKind::Drop { probability: 0.2 });
        assert_eq!(f.start, FaultStart::Always);
        let f = FaultSpec::parse("sled:delay=3ms+1s").unwrap();
        assert!(matches!(f.kind, FaultKind::Delay { delay_s } if (delay_s - 0.003).abs() < 1e-12));
        assert_eq!(f.duration_s, Some(1.0));
        let f = FaultSpec::parse("belt_load:stuck@0.02s").unwrap();
        assert_eq!(
            (f.target, f.kind),
            (FaultTarget::Channel("belt_load".into()), FaultKind::Stuck)
        );
        let f = FaultSpec::parse("head_accel_x:saturated=-").unwrap();
        assert_eq!(f.kind, FaultKind::Saturated { sign: -1.0 });
        let f = FaultSpec::parse("head_accel_x:saturated=+@1s+2s").unwrap();
        assert_eq!(f.kind, FaultKind::Saturated { sign: 1.0 });
        assert_eq!(
            (f.start, f.duration_s),
            (FaultStart::AfterFire(1.0), Some(2.0))
        );
        assert_eq!(
            FaultSpec::parse("brake:weak").unwrap().kind,
            FaultKind::BrakeWeak { fraction: 0.3 }
        );
        assert_eq!(
            FaultSpec::parse("brake:fail@0.5s").unwrap().kind,
            FaultKind::BrakeWeak { fraction: 0.0 }
        );
        assert_eq!(
            FaultSpec::parse("stroke:short=4 m").unwrap().kind,
            FaultKind::StrokeShort {
                stroke_m: Some(4.0)
            }
        );
        assert_eq!(
            FaultSpec::parse("interlock:open").unwrap().kind,
            FaultKind::InterlockOpen {
                interlock: Interlock::Door
            }
        );
        assert_eq!(
            FaultSpec::parse("interlock:open=track_clear").unwrap().kind,
            FaultKind::InterlockOpen {
                interlock: Interlock::TrackClear
            }
        );
    }

    #[test]
    fn bad_specs_say_why() {
        for (bad, why) in [
            ("daq_dummy", "no `:`"),
            (":silent", "no target"),
            ("sled:explode", "unknown kind `explode`"),
            ("sled:silent=3", "takes no value"),
            ("sled:drop", "needs a value"),
            ("sled:drop=150%", "out of range"),
            ("sled:delay=3 kg", "delay `3 kg`"),
            ("sled:silent@-1s", "must not be negative"),
            ("sled:silent@1s+0s", "must be > 0"),
            ("brake:gone", "`weak` or `fail`"),
            ("brake:fail=50%", "takes no value"),
            ("interlock:open=window", "no interlock `window`"),
            ("belt_load:saturated=up", "expected `+`"),
        ] {
            let e = FaultSpec::parse(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
            assert!(e.contains("TARGET:KIND"), "{bad}: {e}");
        }
    }

    #[test]
    fn faults_are_active_from_their_start_for_their_duration() {
        let f = FaultSpec::parse("sled:silent@0.1s+0.2s").unwrap();
        assert!(!f.active(5.0, None), "not before the fire");
        assert!(!f.active(1.05, Some(1.0)));
        assert!(f.active(1.1, Some(1.0)));
        assert!(f.active(1.29, Some(1.0)));
        assert!(!f.active(1.3, Some(1.0)));
        let always = FaultSpec::parse("brake:weak").unwrap();
        assert!(always.active(0.0, None));
    }
}
