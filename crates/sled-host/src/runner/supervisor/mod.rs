//! The shot supervisor as a step engine: `step(now, inputs) → commands`.
//!
//! [`Supervisor`] owns the shot's state machine ([`crate::state::Machine`])
//! and the sequence around it (connect, the sled to Idle, node clocks, the
//! profile upload, the DAQ streams and the pre-shot window, arm, countdown,
//! fire, the shot, the wait for a safe sled). It reads no clock, sleeps
//! never and touches no bus, recorder or terminal: the driver
//! (`runner::Shot`) hands it the time and what the engines reported
//! ([`Input`]), and carries out what it returns ([`Command`]), on real time
//! or on the co-simulation's clock alike. A command the driver could not
//! carry out comes back as [`Input::Failed`] on the next step, so every
//! failure is handled here, once.
//!
//! Files: this one holds the engine (its inputs, its commands, the
//! machine's actions, what the engines report); `sequence` the phases of
//! the sequence; `checks` the pre-shot window's judgement, the arm
//! blockers and the abort causes' names.

mod checks;
mod sequence;

use sled_protocol::CanMessage;
use sled_protocol::msg::{
    HostReset, HostState, HostStateRequest, NodeTarget, RejectReason, ResetScope,
    SledProfileStatus, SledStatus, StateRequestKind,
};
use sled_protocol::secoc::RigKey;
use sled_record::Level;

use crate::msg::{CtlAbort, CtlCommand, CtlEvent, MAX_INPUTS};
use crate::plan::Plan;
use crate::preshot::ChannelZero;
use crate::rx::{DaqBeat, RxCommand, RxReport};
use crate::state::{AbortReason, Action, Event, Machine, Nanos, StateKind};
use crate::timer_check::{TimerSample, Tolerance};

use super::RunOptions;
pub(super) use sequence::Phase;

const MS: u64 = 1_000_000;

/// One pre-shot sample set as the receive engine reported it: DAQ node,
/// host time (ns) and the raw values per input.
pub(crate) type DaqSet = (usize, u64, [f64; MAX_INPUTS]);

/// What the driver hands the supervisor at a step.
#[derive(Debug)]
pub(crate) enum Input {
    /// A report of the receive engine.
    Rx(RxReport),
    /// An event of the control engine.
    Ctl(CtlEvent),
    /// The operator asked to abort (Ctrl-C, `abort` on stdin).
    OperatorAbort,
    /// A command the sequence depends on could not be carried out: why.
    Failed(String),
    /// The control timer's figures so far.
    Timer(TimerSample),
}

/// What the supervisor asks the driver to do, in order.
#[derive(Debug)]
pub(crate) enum Command {
    /// A frame on the supervisor's bus member. `required`: a failure ends
    /// the sequence (it comes back as [`Input::Failed`]); otherwise it is
    /// said as an error event with `what`.
    Send {
        what: &'static str,
        frame: sled_protocol::Frame,
        required: bool,
    },
    /// A command for the control engine; `required` as for `Send`.
    Ctl { command: CtlCommand, required: bool },
    /// A command for the receive engine.
    Rx(RxCommand),
    /// An event for the record and the operator.
    Event {
        at_ns: Nanos,
        level: Level,
        text: String,
    },
    /// A step of the sequence, for the operator.
    Say(String),
    /// The machine changed state.
    Transition {
        at_ns: Nanos,
        from: StateKind,
        to: StateKind,
    },
    /// The pre-shot window's results, for the operator.
    Preshot(Vec<ChannelZero>),
    /// Open the DAQ groups with these zero offsets (per channel, in the
    /// channel's unit), write the pre-shot metadata, and have the receive
    /// engine zero and record the DAQ sets from now on.
    RecordDaq {
        zeros: Vec<f64>,
        results: Vec<ChannelZero>,
        window_ns: (Nanos, Nanos),
    },
    /// Write the sets collected before the DAQ groups recorded, zeroed.
    RecordCollected { sets: Vec<DaqSet>, zeros: Vec<f64> },
}

/// How the sequence ended before the post-shot work.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SeqEnd {
    /// The machine reached a final state (Safe, or Aborted confirmed or not).
    Final,
    /// The sequence stopped before arming, or could not go on: the reason.
    Stopped(String),
}

/// How the control timer is judged before arming.
#[derive(Debug, Clone, Copy)]
pub(crate) enum TimerRule {
    /// Not judged: the shot runs in virtual time.
    Virtual,
    /// Judged against the rig's tolerance; `enforce` on a real interface.
    Judge { tolerance: Tolerance, enforce: bool },
}

/// The supervisor: the shot's state machine, the sequence's phase and what
/// it has heard from the rig.
pub(crate) struct Supervisor<'p> {
    plan: &'p Plan,
    opts: &'p RunOptions,
    key: RigKey,
    timer_rule: TimerRule,
    t0_ns: Nanos,
    /// The time of the step being taken.
    now: Nanos,
    /// A failure the sequence has not handled yet (it stops on it).
    failure: Option<String>,
    machine: Machine,
    phase: Phase,
    out: Vec<Command>,
    /// When the sequence wants its next step at the latest.
    wake_ns: Option<Nanos>,
    base_sent: Option<HostState>,
    status: Option<(u64, SledStatus)>,
    profile_status: Option<SledProfileStatus>,
    daq_beats: Vec<Option<(u64, DaqBeat)>>,
    collected: Vec<DaqSet>,
    daq_recording: bool,
    locked: Vec<bool>,
    last_reject: Option<RejectReason>,
    reject_events: u64,
    operator_abort_seen: bool,
    timer: TimerSample,
    preshot: Vec<ChannelZero>,
    fired_at: Option<Nanos>,
}

impl<'p> Supervisor<'p> {
    /// A supervisor for `plan` with t = 0 at `t0_ns`, signing with `key`.
    pub fn new(
        plan: &'p Plan,
        opts: &'p RunOptions,
        machine: Machine,
        key: RigKey,
        timer_rule: TimerRule,
        t0_ns: Nanos,
    ) -> Self {
        let n_daq = plan.channels.daq.len();
        Supervisor {
            plan,
            opts,
            key,
            timer_rule,
            t0_ns,
            now: 0,
            failure: None,
            machine,
            phase: Phase::Start,
            out: Vec::new(),
            wake_ns: None,
            base_sent: None,
            status: None,
            profile_status: None,
            daq_beats: vec![None; n_daq],
            collected: Vec::new(),
            daq_recording: false,
            locked: vec![false; 1 + n_daq],
            last_reject: None,
            reject_events: 0,
            operator_abort_seen: false,
            timer: TimerSample::default(),
            preshot: Vec::new(),
            fired_at: None,
        }
    }

    /// One step at `now`: takes `inputs`, steps the machine and the
    /// sequence, and returns what the driver must do, in order.
    pub fn step(&mut self, now: Nanos, inputs: impl IntoIterator<Item = Input>) -> Vec<Command> {
        self.wake_ns = None;
        self.now = now;
        for input in inputs {
            self.take(now, input);
        }
        self.machine_step(now, Event::Tick);
        self.sequence(now);
        std::mem::take(&mut self.out)
    }

    /// When the sequence needs its next step at the latest (the driver
    /// steps at least every 2 ms anyway).
    pub fn wake_ns(&self) -> Option<Nanos> {
        self.wake_ns
    }

    /// How the sequence ended, once it has.
    pub fn end(&self) -> Option<&SeqEnd> {
        match &self.phase {
            Phase::Done(end) => Some(end),
            _ => None,
        }
    }

    pub fn machine(&self) -> &Machine {
        &self.machine
    }

    /// When `HOST_Fire` went out, if it did.
    pub fn fired_at(&self) -> Option<Nanos> {
        self.fired_at
    }

    /// The pre-shot window's results (once).
    pub fn take_preshot(&mut self) -> Vec<ChannelZero> {
        std::mem::take(&mut self.preshot)
    }

    fn event(&mut self, at_ns: Nanos, level: Level, text: impl Into<String>) {
        self.out.push(Command::Event {
            at_ns,
            level,
            text: text.into(),
        });
    }

    fn say(&mut self, text: impl Into<String>) {
        self.out.push(Command::Say(text.into()));
    }

    /// A frame the sequence depends on: its failure ends the sequence.
    fn send(&mut self, what: &'static str, m: &impl CanMessage) {
        self.send_as(what, m, true);
    }

    fn send_as(&mut self, what: &'static str, m: &impl CanMessage, required: bool) {
        match m.to_frame() {
            Ok(frame) => self.out.push(Command::Send {
                what,
                frame,
                required,
            }),
            Err(e) => self.fail(crate::error::HostError::from(e).to_string()),
        }
    }

    fn ctl(&mut self, command: CtlCommand, required: bool) {
        self.out.push(Command::Ctl { command, required });
    }

    /// A failure the sequence cannot go on after: handled by the sequence
    /// at this step (it stops, commanding an armed or moving sled safe). A
    /// second one before that is said.
    fn fail(&mut self, why: String) {
        if self.failure.is_none() {
            self.failure = Some(why);
        } else {
            self.event(self.now, Level::Error, why);
        }
    }

    fn node_name(&self, watch_index: usize) -> String {
        if watch_index == 0 {
            "sled".into()
        } else {
            self.plan
                .channels
                .daq
                .get(watch_index - 1)
                .map_or_else(|| format!("node #{watch_index}"), |d| d.name.clone())
        }
    }

    /// Takes one input.
    fn take(&mut self, now: Nanos, input: Input) {
        match input {
            Input::Rx(r) => self.take_rx(r),
            Input::Ctl(e) => self.take_ctl(now, e),
            Input::OperatorAbort => {
                if !self.operator_abort_seen {
                    self.operator_abort_seen = true;
                    self.event(now, Level::Error, "operator abort");
                    self.machine_step(now, Event::Abort(AbortReason::Operator));
                }
            }
            Input::Failed(why) => self.fail(why),
            Input::Timer(t) => self.timer = t,
        }
    }

    fn take_rx(&mut self, r: RxReport) {
        match r {
            RxReport::Status { rx_ns, status } => self.status = Some((rx_ns, status)),
            RxReport::Profile { status, .. } => self.profile_status = Some(status),
            RxReport::DaqBeat { rx_ns, beat } => {
                if let Some(slot) = self.daq_beats.get_mut(beat.node) {
                    *slot = Some((rx_ns, beat));
                }
            }
            RxReport::DaqSet { node, t_ns, values } => {
                if !self.daq_recording {
                    self.collected.push((node, t_ns, values));
                }
            }
            RxReport::DaqRecording => self.daq_recording = true,
            RxReport::ClockLocked { node } => {
                if let Some(l) = self.locked.get_mut(node) {
                    *l = true;
                }
            }
        }
    }

    fn take_ctl(&mut self, now: Nanos, e: CtlEvent) {
        match e {
            CtlEvent::NodesHealthy { at_ns } => {
                self.machine_step(at_ns, Event::NodesHealthy);
            }
            CtlEvent::NodeLost {
                at_ns,
                node,
                silent_ns,
            } => {
                let name = self.node_name(node);
                let text = format!("node {name} silent for {:.0} ms", silent_ns as f64 * 1e-6);
                self.event(now, Level::Warning, text);
                self.machine_step(at_ns, Event::NodeLost { node: name });
            }
            CtlEvent::Fired { t0_ns } => {
                self.fired_at = Some(t0_ns);
                if t0_ns != self.t0_ns {
                    let text = format!(
                        "HOST_Fire went out {:.3} ms after the planned t = 0",
                        (t0_ns as f64 - self.t0_ns as f64) * 1e-6
                    );
                    self.event(now, Level::Warning, text);
                }
                self.say("fired");
            }
            CtlEvent::FireConfirmed { .. } => self.say("the sled is firing"),
            CtlEvent::PulseComplete { at_ns } => {
                self.machine_step(at_ns, Event::PulseComplete);
            }
            CtlEvent::SledAtRest { at_ns } => {
                self.machine_step(at_ns, Event::SledAtRest);
            }
            CtlEvent::SledSafe { at_ns, reason } => {
                let text = format!("the sled confirms Safe (its reason: {reason})");
                self.event(now, Level::Info, text);
                self.machine_step(at_ns, Event::SledSafe);
            }
            CtlEvent::Aborted { why, .. } => {
                let reason = self.abort_reason(why);
                self.machine_step(now, Event::Abort(reason));
            }
            CtlEvent::SledRejected { reason, .. } => {
                self.last_reject = Some(reason);
                self.reject_events += 1;
                let text = format!("the sled refused a command: {reason}");
                self.event(now, Level::Warning, text);
            }
            CtlEvent::SendFailed { id, .. } => {
                let text = format!("the control loop could not send frame 0x{id:03x}");
                self.event(now, Level::Warning, text);
            }
        }
    }

    /// Steps the machine and turns its actions into commands.
    fn machine_step(&mut self, now: Nanos, ev: Event) -> crate::state::Step {
        let step = self.machine.step(now, ev);
        if let Some((from, to)) = step.transition {
            self.out.push(Command::Transition {
                at_ns: now,
                from,
                to,
            });
        }
        for a in &step.actions {
            match a {
                Action::CommandSafe { reason } => {
                    tracing::info!(%reason, "abort: commanding the sled safe");
                    self.ctl(
                        CtlCommand::Abort {
                            reason: reason.wire(),
                        },
                        false,
                    );
                    let text = format!("abort: {reason}: commanding the sled safe");
                    self.event(now, Level::Error, text);
                }
                Action::StopHeartbeat => {
                    self.ctl(CtlCommand::StopHeartbeat, false);
                    self.event(
                        now,
                        Level::Error,
                        "no safe confirmation from the sled: host heartbeat stopped so its own watchdog acts",
                    );
                }
                Action::SendDisarm => {
                    // If it cannot go out the sled stays armed but cannot
                    // fire: the host's heartbeat no longer says Armed, and
                    // the arm window runs out.
                    let m = HostStateRequest {
                        target: NodeTarget::Sled,
                        request: StateRequestKind::Idle,
                    };
                    self.send_as("the disarm request", &m, false);
                }
                Action::SendReset => {
                    let m = HostReset {
                        scope: ResetScope::ClearFaults,
                        counter: 0,
                    };
                    self.send_as("the reset", &m, false);
                }
                // Arm and fire are sent by the sequence itself.
                Action::SendArm { .. } | Action::SendFire { .. } => {}
            }
        }
        let base = match self.machine.state().kind() {
            StateKind::Disconnected => HostState::Disconnected,
            StateKind::Idle => HostState::Idle,
            StateKind::Armed => HostState::Armed,
            StateKind::Firing => HostState::Firing,
            StateKind::Braking => HostState::Braking,
            StateKind::Safe => HostState::Safe,
            StateKind::Aborted => HostState::Aborted,
        };
        if self.base_sent != Some(base) {
            self.base_sent = Some(base);
            self.ctl(CtlCommand::SetBaseState(base), false);
        }
        step
    }

    fn abort_reason(&self, why: CtlAbort) -> AbortReason {
        why.reason(self)
    }
}

#[cfg(test)]
mod tests;
