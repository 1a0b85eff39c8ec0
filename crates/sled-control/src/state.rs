//! The shot's state machine: pure, total, and tested exhaustively.
//!
//! ```text
//!   Disconnected ──nodes healthy──► Idle ──arm (no blockers)──► Armed ──fire (token, in window)──► Firing
//!        ▲                           │ ▲                          │                                   │
//!        └──────node lost────────────┘ └──────arm window expired──┘                        pulse complete
//!                                                                                                     ▼
//!                         Safe ◄────────────────────────sled at rest──────────────────────────── Braking
//!
//!   Aborted ◄── abort, from every state (and node lost while Armed, Firing or Braking)
//! ```
//!
//! Nothing here reads a clock or touches the bus: the caller passes the time
//! with every event and carries out the returned [`Action`]s. That keeps the
//! safety logic small enough to check every (state, event) pair, which the
//! tests below do.
//!
//! Safety rules this machine enforces, whatever the caller does:
//! - the sled fires only from `Armed`, with the matching test token, inside
//!   the arm window; arming needs an empty list of blockers;
//! - every entry into `Aborted` commands the sled safe;
//! - after an abort the machine waits for the sled node's confirmation; if it
//!   does not come in time it stops the host heartbeat so that the sled
//!   node's own watchdog takes it safe, and reports that it did.

use std::fmt;

/// Nanoseconds on the host's monotonic clock.
pub type Nanos = u64;

/// The 32-bit token that ties an arm and a fire to one test definition and
/// one uploaded profile (see `docs/protocol.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TestToken(pub u32);

impl fmt::Display for TestToken {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:08x}", self.0)
    }
}

pub use crate::abort::{AbortNames, AbortReason, LimitKind};

/// What keeps the rig from being armed; every blocker is reported.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmBlocker {
    NodeUnhealthy {
        node: String,
        why: String,
    },
    /// The sled node is not ready (not Idle, latched faults, no profile).
    SledNotReady {
        why: String,
    },
    InterlockOpen {
        interlock: String,
    },
    TestInvalid {
        why: String,
    },
    ProfileInfeasible {
        why: String,
    },
    ChannelFailed {
        channel: String,
        why: String,
    },
    /// The host's own control timer missed its deadlines beyond the rig's
    /// tolerance during the pre-shot checks (`timer_check`).
    TimerUnreliable {
        why: String,
    },
    /// A sensor on a channel of the shot is past its calibration due date
    /// (`calibration::check_calibrations`), with no override.
    CalibrationExpired {
        serial: String,
        channel: String,
        why: String,
    },
}

impl fmt::Display for ArmBlocker {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ArmBlocker::NodeUnhealthy { node, why } => write!(f, "node {node} not healthy: {why}"),
            ArmBlocker::SledNotReady { why } => write!(f, "sled not ready: {why}"),
            ArmBlocker::InterlockOpen { interlock } => write!(f, "interlock open: {interlock}"),
            ArmBlocker::TestInvalid { why } => write!(f, "test definition invalid: {why}"),
            ArmBlocker::ProfileInfeasible { why } => write!(f, "profile infeasible: {why}"),
            ArmBlocker::ChannelFailed { channel, why } => {
                write!(f, "pre-shot check failed on {channel}: {why}")
            }
            ArmBlocker::TimerUnreliable { why } => {
                write!(f, "the host cannot keep time: {why}")
            }
            ArmBlocker::CalibrationExpired {
                serial,
                channel,
                why,
            } => write!(f, "sensor {serial} on {channel}: {why}"),
        }
    }
}

/// How the wait for a safe sled after an abort ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafeConfirmation {
    /// Waiting for the sled node to confirm; `deadline` is when we stop
    /// waiting and let its watchdog act.
    Pending { deadline: Nanos },
    /// The host heartbeat is stopped; waiting for the node's own watchdog.
    AwaitingWatchdog { deadline: Nanos },
    /// The sled node confirmed it is safe.
    Confirmed,
    /// No confirmation even after the watchdog time: the operator must check
    /// the rig by hand before touching it.
    Unconfirmed,
}

/// The states of a shot.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// Not every node is heard from.
    Disconnected,
    /// Every node healthy; nothing armed.
    Idle,
    /// Armed for `token` until `expires_at`.
    Armed {
        token: TestToken,
        armed_at: Nanos,
        expires_at: Nanos,
    },
    /// The profile is being flown.
    Firing { token: TestToken, fired_at: Nanos },
    /// The pulse is over; the brake is stopping the sled.
    Braking { since: Nanos },
    /// The shot is over and the sled is at rest and safe.
    Safe,
    /// The shot was aborted; the sled was commanded safe.
    Aborted {
        reason: AbortReason,
        /// The state the abort came from.
        from: StateKind,
        confirmation: SafeConfirmation,
    },
}

/// A state's name without its data, for logs, records and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StateKind {
    Disconnected,
    Idle,
    Armed,
    Firing,
    Braking,
    Safe,
    Aborted,
}

impl StateKind {
    /// The name, for records and the heartbeat's log line.
    pub fn name(self) -> &'static str {
        match self {
            StateKind::Disconnected => "Disconnected",
            StateKind::Idle => "Idle",
            StateKind::Armed => "Armed",
            StateKind::Firing => "Firing",
            StateKind::Braking => "Braking",
            StateKind::Safe => "Safe",
            StateKind::Aborted => "Aborted",
        }
    }
}

impl fmt::Display for StateKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

impl State {
    /// This state's name.
    pub fn kind(&self) -> StateKind {
        match self {
            State::Disconnected => StateKind::Disconnected,
            State::Idle => StateKind::Idle,
            State::Armed { .. } => StateKind::Armed,
            State::Firing { .. } => StateKind::Firing,
            State::Braking { .. } => StateKind::Braking,
            State::Safe => StateKind::Safe,
            State::Aborted { .. } => StateKind::Aborted,
        }
    }

    /// True while the sled may be moving under power or brake.
    pub fn sled_in_motion(&self) -> bool {
        matches!(self, State::Firing { .. } | State::Braking { .. })
    }

    /// True once the shot has ended one way or the other and the machine
    /// waits for nothing more from the sled.
    pub fn is_final(&self) -> bool {
        match self {
            State::Safe => true,
            State::Aborted { confirmation, .. } => matches!(
                confirmation,
                SafeConfirmation::Confirmed | SafeConfirmation::Unconfirmed
            ),
            _ => false,
        }
    }
}

/// What the caller tells the machine.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The watchdog hears every node and none reports a fault.
    NodesHealthy,
    /// The watchdog missed a node's heartbeat for too long.
    NodeLost { node: String },
    /// The operator asks to arm. `blockers` are the results of every pre-arm
    /// check (nodes, interlocks, test, profile, pre-shot channel checks);
    /// arming is refused unless it is empty.
    ArmRequest {
        token: TestToken,
        blockers: Vec<ArmBlocker>,
    },
    /// The operator asks to fire.
    FireRequest { token: TestToken },
    /// Time passes (the caller sends one per control tick or faster).
    Tick,
    /// The profile's pulse has been flown to its end.
    PulseComplete,
    /// The sled node reports the sled at rest with the brake set.
    SledAtRest,
    /// The sled node confirms it is in its safe state.
    SledSafe,
    /// Abort now.
    Abort(AbortReason),
    /// The operator resets the rig for the next shot.
    Reset,
}

/// What the caller must do after a step.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Send the arm command with this token.
    SendArm { token: TestToken },
    /// Send the disarm (the arm window closed without a fire).
    SendDisarm,
    /// Send the fire command and start flying the profile.
    SendFire { token: TestToken },
    /// Command the sled safe (abort frame) — always on entering `Aborted`.
    CommandSafe { reason: AbortReason },
    /// Stop sending the host heartbeat so the sled node's watchdog acts.
    StopHeartbeat,
    /// Send the reset command.
    SendReset,
}

/// Why a request was refused; the state did not change because of it.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// Arming needs `Idle` (the current state is given).
    NotIdle(StateKind),
    /// One or more pre-arm checks failed.
    Blocked(Vec<ArmBlocker>),
    /// Fire needs `Armed`.
    NotArmed(StateKind),
    /// The fire carried another test's token.
    TokenMismatch {
        armed: TestToken,
        requested: TestToken,
    },
    /// The arm window had closed.
    ArmExpired,
    /// Reset needs a finished shot (`Safe`, or `Aborted` with the sled safe).
    NotResettable(StateKind),
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::NotIdle(s) => write!(f, "cannot arm while {s}: arming needs Idle"),
            Refusal::Blocked(bs) => {
                write!(f, "arming blocked:")?;
                for b in bs {
                    write!(f, " [{b}]")?;
                }
                Ok(())
            }
            Refusal::NotArmed(s) => write!(f, "fire refused while {s}: the rig is not armed"),
            Refusal::TokenMismatch { armed, requested } => write!(
                f,
                "fire refused: token {requested} does not match the armed test's token {armed}"
            ),
            Refusal::ArmExpired => write!(f, "fire refused: the arm window has closed"),
            Refusal::NotResettable(s) => write!(f, "cannot reset while {s}"),
        }
    }
}

/// The result of one step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Step {
    /// `(from, to)` when the state changed.
    pub transition: Option<(StateKind, StateKind)>,
    /// What the caller must do, in order.
    pub actions: Vec<Action>,
    /// Set when a request was refused.
    pub refusal: Option<Refusal>,
    /// Set when the arm window closed in this step.
    pub arm_expired: bool,
}

/// Timing the machine enforces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// How long an arm stays valid without a fire (default 30 s).
    pub arm_window: Nanos,
    /// How long to wait for the sled node to confirm safe after an abort
    /// before stopping the heartbeat.
    pub safe_confirm_timeout: Nanos,
    /// The sled node's own watchdog time plus margin: how long to wait after
    /// stopping the heartbeat before reporting the sled unconfirmed.
    pub sled_watchdog_timeout: Nanos,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            arm_window: 30_000_000_000,
            safe_confirm_timeout: 500_000_000,
            sled_watchdog_timeout: 250_000_000,
        }
    }
}

/// The machine: its state and the timing it enforces.
#[derive(Debug, Clone, PartialEq)]
pub struct Machine {
    state: State,
    timing: Timing,
}

impl Machine {
    /// A machine in `Disconnected`.
    pub fn new(timing: Timing) -> Self {
        Machine {
            state: State::Disconnected,
            timing,
        }
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The timing in force.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// Applies one event at time `now`.
    pub fn step(&mut self, now: Nanos, event: Event) -> Step {
        let from = self.state.kind();
        let mut out = Step::default();
        let next = self.next(now, event, &mut out);
        if let Some(next) = next {
            let to = next.kind();
            if let State::Aborted { reason, .. } = &next
                && from != StateKind::Aborted
            {
                out.actions.insert(
                    0,
                    Action::CommandSafe {
                        reason: reason.clone(),
                    },
                );
            }
            if to != from {
                out.transition = Some((from, to));
            }
            self.state = next;
        }
        out
    }

    fn abort(&self, now: Nanos, reason: AbortReason) -> State {
        State::Aborted {
            reason,
            from: self.state.kind(),
            confirmation: SafeConfirmation::Pending {
                deadline: now.saturating_add(self.timing.safe_confirm_timeout),
            },
        }
    }

    /// The next state, or `None` to stay; pushes actions and refusals.
    fn next(&self, now: Nanos, event: Event, out: &mut Step) -> Option<State> {
        use Event as E;
        use State as S;
        // Aborts and the confirmation of a safe sled are handled the same in
        // every live state; the rest depends on where we are.
        match (&self.state, event) {
            (
                S::Aborted {
                    reason,
                    from,
                    confirmation,
                },
                ev,
            ) => Self::aborted(now, reason, *from, *confirmation, ev, out, &self.timing),

            (_, E::Abort(reason)) => Some(self.abort(now, reason)),

            (S::Disconnected, E::NodesHealthy) => Some(S::Idle),
            (S::Disconnected, E::ArmRequest { .. }) => {
                out.refusal = Some(Refusal::NotIdle(StateKind::Disconnected));
                None
            }
            (S::Disconnected | S::Idle, E::FireRequest { .. }) => {
                out.refusal = Some(Refusal::NotArmed(self.state.kind()));
                None
            }

            (S::Idle, E::NodeLost { .. }) => Some(S::Disconnected),
            (S::Idle, E::ArmRequest { token, blockers }) => {
                if blockers.is_empty() {
                    out.actions.push(Action::SendArm { token });
                    Some(S::Armed {
                        token,
                        armed_at: now,
                        expires_at: now.saturating_add(self.timing.arm_window),
                    })
                } else {
                    out.refusal = Some(Refusal::Blocked(blockers));
                    None
                }
            }

            (
                S::Armed {
                    token, expires_at, ..
                },
                ev,
            ) => {
                let (token, expires_at) = (*token, *expires_at);
                if now >= expires_at && !matches!(ev, E::NodeLost { .. }) {
                    // The window closes before anything else is considered: a
                    // late fire must never get through.
                    out.arm_expired = true;
                    out.actions.push(Action::SendDisarm);
                    if matches!(ev, E::FireRequest { .. }) {
                        out.refusal = Some(Refusal::ArmExpired);
                    }
                    return Some(S::Idle);
                }
                match ev {
                    E::FireRequest { token: requested } if requested == token => {
                        out.actions.push(Action::SendFire { token });
                        Some(S::Firing {
                            token,
                            fired_at: now,
                        })
                    }
                    E::FireRequest { token: requested } => {
                        out.refusal = Some(Refusal::TokenMismatch {
                            armed: token,
                            requested,
                        });
                        None
                    }
                    E::NodeLost { node } => {
                        Some(self.abort(now, AbortReason::HeartbeatLost { node }))
                    }
                    E::ArmRequest { .. } => {
                        out.refusal = Some(Refusal::NotIdle(StateKind::Armed));
                        None
                    }
                    E::Reset => {
                        out.refusal = Some(Refusal::NotResettable(StateKind::Armed));
                        None
                    }
                    _ => None,
                }
            }

            (S::Firing { .. }, E::PulseComplete) => Some(S::Braking { since: now }),
            // A sled at rest while firing means the pulse ended early on the
            // node's side (it flies the uploaded profile): go through Braking
            // so the record shows the sequence, and on to Safe.
            (S::Firing { .. } | S::Braking { .. }, E::SledAtRest) => Some(S::Safe),
            (S::Firing { .. } | S::Braking { .. }, E::NodeLost { node }) => {
                Some(self.abort(now, AbortReason::HeartbeatLost { node }))
            }
            (S::Firing { .. } | S::Braking { .. }, E::ArmRequest { .. }) => {
                out.refusal = Some(Refusal::NotIdle(self.state.kind()));
                None
            }
            (S::Firing { .. } | S::Braking { .. } | S::Safe, E::FireRequest { .. }) => {
                out.refusal = Some(Refusal::NotArmed(self.state.kind()));
                None
            }

            (S::Safe, E::ArmRequest { .. }) => {
                out.refusal = Some(Refusal::NotIdle(StateKind::Safe));
                None
            }
            (S::Safe, E::Reset) => {
                out.actions.push(Action::SendReset);
                Some(S::Disconnected)
            }
            (S::Disconnected | S::Idle | S::Firing { .. } | S::Braking { .. }, E::Reset) => {
                out.refusal = Some(Refusal::NotResettable(self.state.kind()));
                None
            }

            // Everything else changes nothing: heartbeats while already
            // connected, ticks, stale completions, a lost node after the shot.
            _ => None,
        }
    }

    fn aborted(
        now: Nanos,
        reason: &AbortReason,
        from: StateKind,
        confirmation: SafeConfirmation,
        event: Event,
        out: &mut Step,
        timing: &Timing,
    ) -> Option<State> {
        let with = |confirmation| State::Aborted {
            reason: reason.clone(),
            from,
            confirmation,
        };
        match (confirmation, event) {
            (
                SafeConfirmation::Pending { .. } | SafeConfirmation::AwaitingWatchdog { .. },
                Event::SledSafe,
            ) => Some(with(SafeConfirmation::Confirmed)),
            (SafeConfirmation::Pending { deadline }, _) if now >= deadline => {
                out.actions.push(Action::StopHeartbeat);
                Some(with(SafeConfirmation::AwaitingWatchdog {
                    deadline: now.saturating_add(timing.sled_watchdog_timeout),
                }))
            }
            (SafeConfirmation::AwaitingWatchdog { deadline }, _) if now >= deadline => {
                Some(with(SafeConfirmation::Unconfirmed))
            }
            (
                SafeConfirmation::Pending { .. } | SafeConfirmation::AwaitingWatchdog { .. },
                Event::Abort(_),
            ) => {
                // Already aborting: repeat the safe command (cheap, and a
                // lost abort frame must not leave the sled powered).
                out.actions.push(Action::CommandSafe {
                    reason: reason.clone(),
                });
                None
            }
            (SafeConfirmation::Confirmed, Event::Reset) => {
                out.actions.push(Action::SendReset);
                Some(State::Disconnected)
            }
            (_, Event::Reset) => {
                out.refusal = Some(Refusal::NotResettable(StateKind::Aborted));
                None
            }
            (_, Event::ArmRequest { .. }) => {
                out.refusal = Some(Refusal::NotIdle(StateKind::Aborted));
                None
            }
            (_, Event::FireRequest { .. }) => {
                out.refusal = Some(Refusal::NotArmed(StateKind::Aborted));
                None
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T0: Nanos = 1_000_000_000;
    const TOKEN: TestToken = TestToken(0xC0FFEE);
    const OTHER: TestToken = TestToken(0xBAD);

    fn timing() -> Timing {
        Timing::default()
    }

    fn reasons() -> Vec<AbortReason> {
        vec![
            AbortReason::Operator,
            AbortReason::HeartbeatLost {
                node: "daq1".into(),
            },
            AbortReason::LimitExceeded {
                kind: LimitKind::OverTravel,
                value: 4.2,
                limit: 4.0,
                unit: "m".into(),
            },
            AbortReason::ChannelSaturated {
                channel: "belt_load".into(),
            },
            AbortReason::ChannelStuck {
                channel: "pelvis_ax".into(),
                duration_ms: 31.0,
            },
            AbortReason::AccelOffCommand {
                error_g: 6.0,
                allowed_g: 5.0,
                duration_ms: 10.0,
            },
            AbortReason::RecorderOverflow {
                channel: "/can/raw".into(),
            },
            AbortReason::OverrunStreak { count: 5 },
            AbortReason::SledFault {
                code: 3,
                text: "valve".into(),
            },
            AbortReason::SledWentSafe {
                text: "watchdog".into(),
            },
        ]
    }

    /// One representative of every event, with good and bad variants.
    fn events() -> Vec<Event> {
        let mut e = vec![
            Event::NodesHealthy,
            Event::NodeLost {
                node: "sled".into(),
            },
            Event::ArmRequest {
                token: TOKEN,
                blockers: vec![],
            },
            Event::ArmRequest {
                token: TOKEN,
                blockers: vec![ArmBlocker::InterlockOpen {
                    interlock: "door".into(),
                }],
            },
            Event::FireRequest { token: TOKEN },
            Event::FireRequest { token: OTHER },
            Event::Tick,
            Event::PulseComplete,
            Event::SledAtRest,
            Event::SledSafe,
            Event::Reset,
        ];
        e.extend(reasons().into_iter().map(Event::Abort));
        e
    }

    /// One representative of every state (and every confirmation phase).
    fn states() -> Vec<State> {
        let mut s = vec![
            State::Disconnected,
            State::Idle,
            State::Armed {
                token: TOKEN,
                armed_at: T0,
                expires_at: T0 + timing().arm_window,
            },
            State::Firing {
                token: TOKEN,
                fired_at: T0,
            },
            State::Braking { since: T0 },
            State::Safe,
        ];
        for confirmation in [
            SafeConfirmation::Pending {
                deadline: T0 + 1_000,
            },
            SafeConfirmation::AwaitingWatchdog {
                deadline: T0 + 1_000,
            },
            SafeConfirmation::Confirmed,
            SafeConfirmation::Unconfirmed,
        ] {
            s.push(State::Aborted {
                reason: AbortReason::Operator,
                from: StateKind::Firing,
                confirmation,
            });
        }
        s
    }

    /// Times at which to apply each event: inside the arm window and after it.
    fn times() -> [Nanos; 3] {
        [
            T0 + 1,
            T0 + timing().arm_window - 1,
            T0 + timing().arm_window,
        ]
    }

    fn machine_in(state: State) -> Machine {
        Machine {
            state,
            timing: timing(),
        }
    }

    #[test]
    fn every_state_event_pair_keeps_the_safety_rules() {
        let mut pairs = 0;
        for state in states() {
            for event in events() {
                for now in times() {
                    pairs += 1;
                    let mut m = machine_in(state.clone());
                    let step = m.step(now, event.clone());
                    let to = m.state().kind();
                    let ctx = format!("{state:?} --{event:?} at {now}--> {:?}", m.state());

                    // Rule 1: Firing is entered only from Armed, by a fire with
                    // the armed token, strictly inside the window.
                    if to == StateKind::Firing && state.kind() != StateKind::Firing {
                        let State::Armed {
                            token, expires_at, ..
                        } = &state
                        else {
                            panic!("entered Firing from a state other than Armed: {ctx}");
                        };
                        assert_eq!(event, Event::FireRequest { token: *token }, "{ctx}");
                        assert!(now < *expires_at, "fired outside the window: {ctx}");
                        assert_eq!(
                            step.actions,
                            vec![Action::SendFire { token: *token }],
                            "{ctx}"
                        );
                    }
                    // Rule 2: SendFire happens only on that transition.
                    if step
                        .actions
                        .iter()
                        .any(|a| matches!(a, Action::SendFire { .. }))
                    {
                        assert_eq!(
                            step.transition,
                            Some((StateKind::Armed, StateKind::Firing)),
                            "{ctx}"
                        );
                    }
                    // Rule 3: Armed is entered only from Idle with no blockers.
                    if to == StateKind::Armed && state.kind() != StateKind::Armed {
                        assert_eq!(state.kind(), StateKind::Idle, "{ctx}");
                        assert!(
                            matches!(&event, Event::ArmRequest { blockers, .. } if blockers.is_empty()),
                            "{ctx}"
                        );
                    }
                    // Rule 4: entering Aborted always commands the sled safe, first.
                    if to == StateKind::Aborted && state.kind() != StateKind::Aborted {
                        assert!(
                            matches!(step.actions.first(), Some(Action::CommandSafe { .. })),
                            "abort without a safe command: {ctx}"
                        );
                    }
                    // Rule 5: an abort event always ends in Aborted.
                    if matches!(event, Event::Abort(_)) {
                        assert_eq!(to, StateKind::Aborted, "{ctx}");
                    }
                    // Rule 6: losing a node while armed or moving aborts.
                    if matches!(event, Event::NodeLost { .. })
                        && matches!(
                            state.kind(),
                            StateKind::Armed | StateKind::Firing | StateKind::Braking
                        )
                    {
                        assert_eq!(to, StateKind::Aborted, "{ctx}");
                    }
                    // Rule 7: a refusal never changes the state, except that a
                    // late fire also closes the expired arm window.
                    if step.refusal.is_some() && step.refusal != Some(Refusal::ArmExpired) {
                        assert_eq!(to, state.kind(), "{ctx}");
                        assert!(step.transition.is_none(), "{ctx}");
                    }
                    // Rule 8: leaving Armed other than by firing or aborting
                    // always disarms the sled.
                    if state.kind() == StateKind::Armed
                        && !matches!(
                            to,
                            StateKind::Armed | StateKind::Firing | StateKind::Aborted
                        )
                    {
                        assert!(step.actions.contains(&Action::SendDisarm), "{ctx}");
                    }
                    // Rule 9: the sled is never commanded to move from Aborted.
                    if state.kind() == StateKind::Aborted {
                        assert!(
                            !step.actions.iter().any(|a| matches!(
                                a,
                                Action::SendArm { .. } | Action::SendFire { .. }
                            )),
                            "{ctx}"
                        );
                    }
                    // Transitions are reported exactly when the kind changes.
                    assert_eq!(step.transition.is_some(), to != state.kind(), "{ctx}");
                }
            }
        }
        assert_eq!(pairs, states().len() * events().len() * times().len());
    }

    #[test]
    fn a_whole_shot() {
        let mut m = Machine::new(timing());
        let mut t = T0;
        let mut go = |m: &mut Machine, ev: Event| {
            t += 1_000_000;
            m.step(t, ev)
        };
        assert_eq!(
            go(&mut m, Event::NodesHealthy).transition,
            Some((StateKind::Disconnected, StateKind::Idle))
        );
        let s = go(
            &mut m,
            Event::ArmRequest {
                token: TOKEN,
                blockers: vec![],
            },
        );
        assert_eq!(s.actions, vec![Action::SendArm { token: TOKEN }]);
        let s = go(&mut m, Event::FireRequest { token: TOKEN });
        assert_eq!(s.actions, vec![Action::SendFire { token: TOKEN }]);
        assert!(m.state().sled_in_motion());
        go(&mut m, Event::Tick);
        assert_eq!(
            go(&mut m, Event::PulseComplete).transition,
            Some((StateKind::Firing, StateKind::Braking))
        );
        assert_eq!(
            go(&mut m, Event::SledAtRest).transition,
            Some((StateKind::Braking, StateKind::Safe))
        );
        assert!(m.state().is_final());
        let s = go(&mut m, Event::Reset);
        assert_eq!(s.actions, vec![Action::SendReset]);
        assert_eq!(m.state().kind(), StateKind::Disconnected);
    }

    #[test]
    fn fire_without_arm_is_refused_and_nothing_is_sent() {
        let mut m = Machine::new(timing());
        m.step(T0, Event::NodesHealthy);
        let s = m.step(T0 + 1, Event::FireRequest { token: TOKEN });
        assert_eq!(s.refusal, Some(Refusal::NotArmed(StateKind::Idle)));
        assert!(s.actions.is_empty());
        assert_eq!(m.state().kind(), StateKind::Idle);
    }

    #[test]
    fn arm_with_blockers_reports_every_one() {
        let mut m = machine_in(State::Idle);
        let blockers = vec![
            ArmBlocker::InterlockOpen {
                interlock: "door".into(),
            },
            ArmBlocker::ChannelFailed {
                channel: "belt_load".into(),
                why: "offset 310 N beyond 50 N".into(),
            },
        ];
        let s = m.step(
            T0,
            Event::ArmRequest {
                token: TOKEN,
                blockers: blockers.clone(),
            },
        );
        assert_eq!(s.refusal, Some(Refusal::Blocked(blockers)));
        let text = s
            .refusal
            .as_ref()
            .map(ToString::to_string)
            .unwrap_or_default();
        assert!(
            text.contains("door") && text.contains("belt_load"),
            "{text}"
        );
        assert_eq!(m.state().kind(), StateKind::Idle);
    }

    #[test]
    fn the_arm_window_expires_and_a_late_fire_is_refused() {
        let mut m = machine_in(State::Idle);
        m.step(
            T0,
            Event::ArmRequest {
                token: TOKEN,
                blockers: vec![],
            },
        );
        let late = T0 + timing().arm_window;
        let s = m.step(late, Event::FireRequest { token: TOKEN });
        assert_eq!(s.refusal, Some(Refusal::ArmExpired));
        assert!(s.arm_expired);
        assert_eq!(s.actions, vec![Action::SendDisarm]);
        assert_eq!(m.state().kind(), StateKind::Idle);

        // The same by a tick: the window closes on its own.
        let mut m = machine_in(State::Idle);
        m.step(
            T0,
            Event::ArmRequest {
                token: TOKEN,
                blockers: vec![],
            },
        );
        assert!(m.step(late - 1, Event::Tick).transition.is_none());
        let s = m.step(late, Event::Tick);
        assert!(s.arm_expired);
        assert_eq!(s.transition, Some((StateKind::Armed, StateKind::Idle)));
    }

    #[test]
    fn a_stale_token_cannot_fire() {
        let mut m = machine_in(State::Idle);
        m.step(
            T0,
            Event::ArmRequest {
                token: TOKEN,
                blockers: vec![],
            },
        );
        let s = m.step(T0 + 1, Event::FireRequest { token: OTHER });
        assert_eq!(
            s.refusal,
            Some(Refusal::TokenMismatch {
                armed: TOKEN,
                requested: OTHER
            })
        );
        assert!(s.actions.is_empty());
        assert_eq!(m.state().kind(), StateKind::Armed);
    }

    #[test]
    fn abort_waits_for_confirmation_then_falls_back_on_the_watchdog() {
        let t = timing();
        let mut m = machine_in(State::Firing {
            token: TOKEN,
            fired_at: T0,
        });
        let s = m.step(T0 + 10, Event::Abort(AbortReason::Operator));
        assert!(matches!(
            s.actions.as_slice(),
            [Action::CommandSafe {
                reason: AbortReason::Operator
            }]
        ));
        assert!(!m.state().is_final());
        // No confirmation: at the deadline the heartbeat stops.
        let s = m.step(T0 + 10 + t.safe_confirm_timeout, Event::Tick);
        assert_eq!(s.actions, vec![Action::StopHeartbeat]);
        // Still none after the watchdog time: unconfirmed, final.
        m.step(
            T0 + 10 + t.safe_confirm_timeout + t.sled_watchdog_timeout,
            Event::Tick,
        );
        assert!(matches!(
            m.state(),
            State::Aborted {
                confirmation: SafeConfirmation::Unconfirmed,
                from: StateKind::Firing,
                ..
            }
        ));
        assert!(m.state().is_final());
        // An unconfirmed sled cannot be reset from software.
        assert!(m.step(T0 + 5_000_000_000, Event::Reset).refusal.is_some());

        // With a confirmation, the abort is final and resettable.
        let mut m = machine_in(State::Braking { since: T0 });
        m.step(
            T0,
            Event::NodeLost {
                node: "sled".into(),
            },
        );
        m.step(T0 + 1, Event::SledSafe);
        assert!(matches!(
            m.state(),
            State::Aborted {
                confirmation: SafeConfirmation::Confirmed,
                ..
            }
        ));
        assert_eq!(
            m.step(T0 + 2, Event::Reset).actions,
            vec![Action::SendReset]
        );
    }

    /// Random walks over the event alphabet: the invariants hold along every
    /// history, not only for single steps (e.g. a fire after an expired arm
    /// and a re-arm needs the new window).
    #[test]
    fn random_histories_keep_the_invariants() {
        use proptest::prelude::*;
        let evs = events();
        let n = evs.len();
        proptest!(ProptestConfig::with_cases(512), |(script in proptest::collection::vec((0..n, 0u64..40_000_000_000), 1..60))| {
            let mut m = Machine::new(timing());
            let mut now = T0;
            let mut last_arm: Option<(TestToken, Nanos)> = None;
            for (i, dt) in script {
                now += dt / 8;
                let ev = evs[i].clone();
                let before = m.state().clone();
                let step = m.step(now, ev.clone());
                if step.actions.iter().any(|a| matches!(a, Action::SendArm { .. })) {
                    last_arm = Some((TOKEN, now));
                }
                if step.transition == Some((StateKind::Armed, StateKind::Firing)) {
                    let (tok, at) = last_arm.expect("fired without ever arming");
                    prop_assert_eq!(ev, Event::FireRequest { token: tok });
                    prop_assert!(now < at + timing().arm_window, "fired {} ns after arming", now - at);
                    prop_assert_eq!(before.kind(), StateKind::Armed);
                }
                if m.state().kind() == StateKind::Aborted && before.kind() != StateKind::Aborted {
                    let commands_safe = matches!(step.actions.first(), Some(Action::CommandSafe { .. }));
                    prop_assert!(commands_safe);
                }
            }
        });
    }
}
