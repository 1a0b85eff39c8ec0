//! What the supervisor judges from what it has heard: the silent nodes,
//! the pre-shot window's channels, the arm blockers, the control timer,
//! and the names an abort cause of the control engine is said with.

use sled_protocol::msg::{DaqState, ProfileState, SledState};
use sled_record::Level;

use super::{Supervisor, TimerRule};
use crate::msg::{daq_fault_text, sled_fault_text};
use crate::preshot::{self, ChannelSpec, ChannelZero};
use crate::state::{AbortNames, ArmBlocker, Nanos, StateKind};
use crate::timer_check;

impl Supervisor<'_> {
    /// The nodes not heard from yet, for "no answer from …".
    pub(super) fn silent_nodes(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.status.is_none() {
            out.push("sled".to_string());
        }
        for (i, b) in self.daq_beats.iter().enumerate() {
            if b.is_none() {
                out.push(self.node_name(i + 1));
            }
        }
        if out.is_empty() {
            out.push("a node (heard once, then silent)".into());
        }
        out
    }

    /// Judges each channel on the sets collected inside `[start, end]`.
    pub(super) fn preshot_results(
        &self,
        start: Nanos,
        end: Nanos,
    ) -> (Vec<ChannelZero>, Vec<ArmBlocker>) {
        let map = &self.plan.channels;
        let mut windows: Vec<Vec<f64>> = vec![Vec::new(); map.channels.len()];
        for (node, t, values) in &self.collected {
            if *t < start || *t > end {
                continue;
            }
            for (input, ch) in map.daq[*node].input_channel.iter().enumerate() {
                if let Some(ch) = ch {
                    windows[*ch].push(values[input]);
                }
            }
        }
        let specs: Vec<ChannelSpec> = map
            .channels
            .iter()
            .map(|c| {
                let rate = self.daq_beats[c.node]
                    .map(|(_, b)| f64::from(b.sample_rate_hz))
                    .filter(|r| *r > 0.0)
                    .unwrap_or(map.daq[c.node].config_rate_hz);
                let mut s =
                    ChannelSpec::with_defaults(&c.config.name, &c.config.unit, c.config.full_scale);
                s.min_samples = ((rate * self.opts.preshot_window_s * 0.5) as usize).max(10);
                s
            })
            .collect();
        preshot::check_all(specs.iter().zip(windows.iter().map(|w| w.as_slice())))
    }

    /// Judges the control timer on the ticks it has run so far (connect,
    /// upload and the pre-shot window): a blocker on a real interface, a
    /// warning on the virtual bus. The figures go to the record either way.
    pub(super) fn timer_blocker(&mut self, now: Nanos) -> Option<ArmBlocker> {
        let (tolerance, enforce) = match self.timer_rule {
            TimerRule::Virtual => {
                let text = "control timer: not judged (the shot runs in virtual time on the co-simulation, where every tick is on time)";
                self.event(now, Level::Info, text);
                return None;
            }
            TimerRule::Judge { tolerance, enforce } => (tolerance, enforce),
        };
        match timer_check::judge(&self.timer, &tolerance, enforce) {
            timer_check::Verdict::Ok(text) => {
                self.event(now, Level::Info, text);
                None
            }
            timer_check::Verdict::Warn(text) => {
                self.event(now, Level::Warning, text);
                None
            }
            timer_check::Verdict::Refuse(why) => Some(ArmBlocker::TimerUnreliable { why }),
        }
    }

    /// What keeps the rig from arming, from what the nodes last said.
    pub(super) fn arm_blockers(&self) -> Vec<ArmBlocker> {
        let mut b = Vec::new();
        if self.machine.state().kind() != StateKind::Idle {
            b.push(ArmBlocker::NodeUnhealthy {
                node: "rig".into(),
                why: format!("the host is {}, not Idle", self.machine.state().kind()),
            });
        }
        match &self.status {
            None => b.push(ArmBlocker::NodeUnhealthy {
                node: "sled".into(),
                why: "no status received".into(),
            }),
            Some((_, st)) => {
                let open = [
                    ("estop", st.ilk_estop),
                    ("door", st.ilk_door),
                    ("hydraulic", st.ilk_hydraulic),
                    ("brake", st.ilk_brake),
                    ("home", st.ilk_home),
                    ("track clear", st.ilk_track_clear),
                ];
                for (name, closed) in open {
                    if !closed {
                        b.push(ArmBlocker::InterlockOpen {
                            interlock: name.into(),
                        });
                    }
                }
                if st.state != SledState::Idle {
                    b.push(ArmBlocker::SledNotReady {
                        why: format!("it is {}, not Idle", st.state),
                    });
                }
                let faults = crate::msg::SledStatusLite::from_status(st).faults;
                if faults != 0 {
                    b.push(ArmBlocker::SledNotReady {
                        why: format!("latched faults: {}", sled_fault_text(faults)),
                    });
                }
                if !st.profile_loaded {
                    b.push(ArmBlocker::SledNotReady {
                        why: "it holds no complete profile".into(),
                    });
                }
            }
        }
        if self.profile_status.is_none_or(|p| {
            p.status != ProfileState::Complete || p.profile_crc != self.plan.upload.crc()
        }) {
            b.push(ArmBlocker::SledNotReady {
                why: format!(
                    "its profile is not the planned one (CRC {:08x})",
                    self.plan.upload.crc()
                ),
            });
        }
        for (i, d) in self.plan.channels.daq.iter().enumerate() {
            match self.daq_beats[i] {
                None => b.push(ArmBlocker::NodeUnhealthy {
                    node: d.name.clone(),
                    why: "no heartbeat".into(),
                }),
                Some((_, beat)) => {
                    if beat.state != DaqState::Streaming {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!("it is {}, not streaming", beat.state),
                        });
                    }
                    if beat.faults != 0 {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!("faults: {}", daq_fault_text(beat.faults)),
                        });
                    }
                    let rate = f64::from(beat.sample_rate_hz);
                    if (rate - d.config_rate_hz).abs() > 0.005 * d.config_rate_hz {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!(
                                "it samples at {rate} Hz, the rig file says {} Hz",
                                d.config_rate_hz
                            ),
                        });
                    }
                    if usize::from(beat.inputs) < d.kind.inputs() {
                        b.push(ArmBlocker::NodeUnhealthy {
                            node: d.name.clone(),
                            why: format!(
                                "it reports {} inputs, the database's {} has {}",
                                beat.inputs,
                                d.kind.dbc_name(),
                                d.kind.inputs()
                            ),
                        });
                    }
                }
            }
        }
        // Sensors past their calibration due date (sled_control::calibration).
        b.extend(
            crate::setup::calibrations(
                &self.plan.req.rig,
                self.opts.today,
                self.opts.calibration_override.as_deref(),
            )
            .blockers(),
        );
        b
    }
}

/// The names the control engine's abort causes are said with: its nodes,
/// its DAQ inputs and monitored channels, the sled's last refusal.
impl AbortNames for Supervisor<'_> {
    fn node(&self, watch_index: usize) -> String {
        self.node_name(watch_index)
    }

    fn daq_input(&self, node: usize, input: usize) -> String {
        let map = &self.plan.channels;
        map.daq
            .get(node)
            .and_then(|n| n.input_channel.get(input).copied().flatten())
            .map_or_else(
                || format!("input {input} of {}", self.node_name(node + 1)),
                |c| map.channels[c].config.name.clone(),
            )
    }

    fn monitor_channel(&self, index: usize) -> String {
        self.plan
            .monitor_channels()
            .get(index)
            .map_or_else(|| format!("channel #{index}"), |c| c.name.clone())
    }

    fn last_refusal(&self) -> String {
        self.last_reject.map_or("none".into(), |r| r.to_string())
    }
}
