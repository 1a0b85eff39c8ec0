//! The phases of a shot's sequence, each a state of the supervisor with
//! the deadline it waits for:
//!
//! ```text
//!  Start ─► Connect ─► ToIdle ─► ClockSync ─► Upload ⇄ UploadWait
//!        ─► Streams ─► Settle ─► Window ─► WaitRecording ─► (arm) ─► Arming
//!        ─► Countdown ─► (fire) ─► Flying ─► Done
//!  any phase before Done: an abort ─► WaitFinal ─► Done
//! ```
//!
//! A phase moves on when what it waits for has been heard or its deadline
//! has passed; several phases may pass in one step. A sequence that stops
//! (no answer, a refusal, a failed command) with the sled armed or moving
//! commands it safe and waits for the confirmation first.

use sled_protocol::msg::{
    DaqState, HostArm, HostFire, HostReset, HostStateRequest, NodeTarget, ProfileState, ResetScope,
    SledState, StateRequestKind,
};
use sled_record::Level;

use super::{Command, MS, SeqEnd, Supervisor};
use crate::error::HostError;
use crate::rx::RxCommand;
use crate::state::{AbortReason, Action, ArmBlocker, Event, Nanos, State, StateKind, TestToken};

/// How far ahead of t = 0 the fire command must be armed.
const FIRE_LEAD_NS: u64 = 30 * MS;

/// Where the sequence is.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Phase {
    /// Not stepped yet.
    Start,
    /// Waiting for every node's heartbeat.
    Connect { until: Nanos },
    /// Waiting for the sled to be Idle (after a reset, or its start).
    ToIdle { until: Nanos },
    /// Waiting for the node clocks' drift estimates.
    ClockSync { until: Nanos },
    /// Sending the profile's segments, one per millisecond.
    Upload {
        attempt: u32,
        next: usize,
        next_at: Nanos,
    },
    /// Waiting for the sled's verdict on an upload.
    UploadWait { attempt: u32, until: Nanos },
    /// Asking the DAQ nodes to stream until they do.
    Streams { until: Nanos, next_request: Nanos },
    /// Letting the streams settle.
    Settle { until: Nanos },
    /// The pre-shot window: collecting every DAQ set.
    Window { start: Nanos, until: Nanos },
    /// Waiting for the receive engine to record the DAQ groups.
    WaitRecording {
        until: Nanos,
        zeros: Vec<f64>,
        blockers: Vec<ArmBlocker>,
    },
    /// `HOST_Arm` sent: waiting for the sled's new arm session.
    Arming {
        until: Nanos,
        session_before: Option<u16>,
        rejects_before: u64,
    },
    /// Armed: waiting for the fire tick.
    Countdown {
        until: Nanos,
        session: u16,
        fire_nonce: u32,
    },
    /// Fired: waiting for the machine's final state.
    Flying { until: Nanos },
    /// Aborted: waiting for the sled's confirmation (or the fallback).
    WaitFinal { until: Nanos },
    /// The sequence is over.
    Done(SeqEnd),
}

impl Supervisor<'_> {
    /// Moves the sequence on at `now`, through as many phases as are due.
    pub(super) fn sequence(&mut self, now: Nanos) {
        // A bound on the phases one step can pass (there are 15).
        for _ in 0..32 {
            if let Some(why) = self.failure.take() {
                self.stop_or_say(now, why);
                continue;
            }
            let aborted = self.machine.state().kind() == StateKind::Aborted;
            if aborted && !matches!(self.phase, Phase::WaitFinal { .. } | Phase::Done(_)) {
                self.wait_final(now);
                continue;
            }
            let before = std::mem::discriminant(&self.phase);
            self.poll(now);
            let moved = std::mem::discriminant(&self.phase) != before;
            if !moved && self.failure.is_none() {
                return;
            }
        }
    }

    /// Wakes the driver by `at` at the latest.
    fn wake_by(&mut self, at: Nanos) {
        self.wake_ns = Some(self.wake_ns.map_or(at, |w| w.min(at)));
    }

    /// The sequence cannot go on: `why`. An armed or moving sled is
    /// commanded safe first; a failure after the sequence ended is said.
    pub(super) fn stop_or_say(&mut self, now: Nanos, why: String) {
        match self.phase {
            Phase::WaitFinal { .. } | Phase::Done(_) => self.event(now, Level::Error, why),
            _ => self.stop(now, why),
        }
    }

    fn stop(&mut self, now: Nanos, why: String) {
        if matches!(
            self.machine.state().kind(),
            StateKind::Armed | StateKind::Firing | StateKind::Braking
        ) {
            self.machine_step(now, Event::Abort(AbortReason::Sequence { text: why }));
            self.wait_final(now);
        } else {
            self.phase = Phase::Done(SeqEnd::Stopped(why));
        }
    }

    /// Aborts with `text` and waits for the sled's confirmation.
    fn abort(&mut self, now: Nanos, text: String) {
        self.machine_step(now, Event::Abort(AbortReason::Sequence { text }));
        self.wait_final(now);
    }

    fn wait_final(&mut self, now: Nanos) {
        let t = self.machine.timing();
        let budget = t.safe_confirm_timeout + t.sled_watchdog_timeout + 500 * MS;
        self.phase = Phase::WaitFinal {
            until: now + budget,
        };
    }

    fn poll(&mut self, now: Nanos) {
        match self.phase.clone() {
            Phase::Start => {
                self.say("connecting: waiting for every node's heartbeat");
                let timeout = (self.opts.connect_timeout_s * 1e9) as u64;
                self.phase = Phase::Connect {
                    until: now + timeout,
                };
            }
            Phase::Connect { until } => {
                if self.machine.state().kind() != StateKind::Disconnected {
                    self.sled_to_idle(now);
                } else if now >= until {
                    let why = format!(
                        "no answer from {} within {:.1} s",
                        self.silent_nodes().join(", "),
                        self.opts.connect_timeout_s
                    );
                    self.stop(now, why);
                }
            }
            Phase::ToIdle { until } => {
                let state = self.status.as_ref().map(|(_, s)| s.state);
                if state == Some(SledState::Idle) {
                    self.clock_sync(now);
                } else if now >= until {
                    let why = format!(
                        "the sled did not become Idle (it is {}; last refusal: {})",
                        state.map_or("unknown".into(), |s| s.to_string()),
                        self.last_reject.map_or("none".into(), |r| r.to_string())
                    );
                    self.stop(now, why);
                }
            }
            Phase::ClockSync { until } => {
                if self.locked.iter().all(|l| *l) {
                    self.upload(now, 0);
                } else if now >= until {
                    let names: Vec<String> = (0..self.locked.len())
                        .filter(|i| !self.locked[*i])
                        .map(|i| self.node_name(i))
                        .collect();
                    let text = format!(
                        "time sync has no drift estimate yet for {}: its stamps are mapped on the offset alone",
                        names.join(", ")
                    );
                    self.event(now, Level::Warning, text);
                    self.upload(now, 0);
                }
            }
            Phase::Upload {
                attempt,
                mut next,
                next_at,
            } => self.upload_segments(now, attempt, &mut next, next_at),
            Phase::UploadWait { attempt, until } => self.upload_verdict(now, attempt, until),
            Phase::Streams {
                until,
                next_request,
            } => self.streams(now, until, next_request),
            Phase::Settle { until } => {
                if now >= until {
                    self.window(now);
                } else {
                    self.wake_by(until);
                }
            }
            Phase::Window { start, until } => {
                if now >= until {
                    self.judge_window(now, start);
                } else {
                    self.wake_by(until);
                }
            }
            Phase::WaitRecording {
                until,
                zeros,
                blockers,
            } => {
                if self.daq_recording || now >= until {
                    // Every set collected so far goes into the record, zeroed.
                    let sets = std::mem::take(&mut self.collected);
                    self.out.push(Command::RecordCollected { sets, zeros });
                    let failures: Vec<String> = self
                        .preshot
                        .iter()
                        .filter_map(|r| {
                            r.failure
                                .as_ref()
                                .map(|f| format!("pre-shot check failed on {}: {f}", r.channel))
                        })
                        .collect();
                    for text in failures {
                        self.event(now, Level::Error, text);
                    }
                    self.arm(now, blockers);
                }
            }
            Phase::Arming {
                until,
                session_before,
                rejects_before,
            } => self.arming(now, until, session_before, rejects_before),
            Phase::Countdown {
                until,
                session,
                fire_nonce,
            } => self.countdown(now, until, session, fire_nonce),
            Phase::Flying { until } => {
                if self.machine.state().is_final() {
                    self.phase = Phase::Done(SeqEnd::Final);
                } else if now >= until {
                    self.abort(now, "the shot did not end in time".into());
                }
            }
            Phase::WaitFinal { until } => {
                if self.machine.state().is_final() || now >= until {
                    self.phase = Phase::Done(SeqEnd::Final);
                }
            }
            Phase::Done(_) => {}
        }
    }

    /// The sled must be Idle; a Safe sled from an earlier shot is reset.
    fn sled_to_idle(&mut self, now: Nanos) {
        let Some((_, st)) = self.status else {
            self.clock_sync(now);
            return;
        };
        let latched = crate::msg::SledStatusLite::from_status(&st).faults;
        match st.state {
            SledState::Idle => {
                self.clock_sync(now);
                return;
            }
            SledState::Armed | SledState::Firing | SledState::Braking => {
                let why = format!(
                    "the sled is {} already: another host is driving it",
                    st.state
                );
                self.stop(now, why);
                return;
            }
            SledState::Fault | SledState::Safe if latched != 0 && !self.opts.reset_faults => {
                let why = format!(
                    "the sled has latched faults ({}): check the rig, then run with --reset-faults",
                    crate::msg::sled_fault_text(latched)
                );
                self.stop(now, why);
                return;
            }
            SledState::Init => self.say("waiting for the sled to finish starting"),
            SledState::Safe | SledState::Fault => {
                self.say("resetting the sled (Safe after an earlier shot) to Idle");
                let m = HostReset {
                    scope: ResetScope::ClearFaults,
                    counter: 1,
                };
                self.send("the reset", &m);
            }
        }
        self.phase = Phase::ToIdle {
            until: now + 2_000 * MS,
        };
    }

    fn clock_sync(&mut self, now: Nanos) {
        self.phase = Phase::ClockSync {
            until: now + 1_500 * MS,
        };
    }

    /// Starts upload attempt `attempt` (0, 1, 2): the begin frame, then the
    /// segments.
    fn upload(&mut self, now: Nanos, attempt: u32) {
        let up = &self.plan.upload;
        if attempt == 0 {
            let text = format!(
                "uploading the profile: {} samples in {} segments, CRC {:08x}",
                self.plan.command_mps2.len(),
                up.segments().len(),
                up.crc()
            );
            self.say(text);
        }
        self.profile_status = None;
        let begin = up.begin();
        self.send("the profile's begin frame", &begin);
        self.phase = Phase::Upload {
            attempt,
            next: 0,
            next_at: now,
        };
    }

    fn upload_segments(&mut self, now: Nanos, attempt: u32, next: &mut usize, next_at: Nanos) {
        let n = self.plan.upload.segments().len();
        if let Some(ps) = self.profile_status
            && ps.status == ProfileState::SequenceError
        {
            // The sled says where it lost the sequence: go on from there.
            *next = usize::from(ps.next_segment).min(n);
            self.profile_status = None;
        }
        if now < next_at {
            self.wake_by(next_at);
            self.phase = Phase::Upload {
                attempt,
                next: *next,
                next_at,
            };
            return;
        }
        if *next >= n {
            self.phase = Phase::UploadWait {
                attempt,
                until: now + 1_500 * MS,
            };
            return;
        }
        // At most one segment per millisecond (docs/protocol.md).
        let segment = self.plan.upload.segments()[*next];
        self.send("a profile segment", &segment);
        let next_at = now + MS;
        self.wake_by(next_at);
        self.phase = Phase::Upload {
            attempt,
            next: *next + 1,
            next_at,
        };
    }

    fn upload_verdict(&mut self, now: Nanos, attempt: u32, until: Nanos) {
        let crc = self.plan.upload.crc();
        let done = self.profile_status.is_some_and(|p| {
            matches!(
                p.status,
                ProfileState::Complete
                    | ProfileState::CrcMismatch
                    | ProfileState::TooLong
                    | ProfileState::Timeout
                    | ProfileState::Busy
            )
        });
        if !done && now < until {
            return;
        }
        match self.profile_status {
            Some(p) if done && p.status == ProfileState::Complete && p.profile_crc == crc => {
                let text = format!("profile uploaded and confirmed: CRC {crc:08x}");
                self.event(now, Level::Info, text);
                self.streams_start(now);
                return;
            }
            Some(p) => {
                let text = format!(
                    "profile upload attempt {}: the sled reports {} (CRC {:08x}, expected {crc:08x})",
                    attempt + 1,
                    p.status,
                    p.profile_crc
                );
                self.event(now, Level::Warning, text);
            }
            None => {
                let text = format!(
                    "profile upload attempt {}: no status from the sled",
                    attempt + 1
                );
                self.event(now, Level::Warning, text);
            }
        }
        if attempt + 1 < 3 {
            self.upload(now, attempt + 1);
        } else {
            self.stop(
                now,
                "the profile upload failed three times: the sled does not hold the profile".into(),
            );
        }
    }

    /// The DAQ streams: a rig without DAQ nodes arms without a window.
    fn streams_start(&mut self, now: Nanos) {
        if self.plan.channels.daq.is_empty() {
            self.arm(now, Vec::new());
            return;
        }
        self.say("starting the DAQ streams");
        let settle = (self.opts.preshot_settle_s * 1e9) as u64;
        self.phase = Phase::Streams {
            until: now + settle.max(500 * MS),
            next_request: now,
        };
    }

    /// The request is repeated, every 100 ms, to each node not yet
    /// streaming: a request frame lost on the bus (CAN has no delivery
    /// guarantee to one receiver) would otherwise block the arm.
    fn streams(&mut self, now: Nanos, until: Nanos, next_request: Nanos) {
        let idle: Vec<NodeTarget> = self
            .plan
            .channels
            .daq
            .iter()
            .enumerate()
            .filter(|(i, _)| self.daq_beats[*i].is_none_or(|(_, b)| b.state != DaqState::Streaming))
            .map(|(_, d)| d.kind.target())
            .collect();
        if idle.is_empty() || now >= until {
            let settle = (self.opts.preshot_settle_s * 1e9) as u64;
            self.phase = Phase::Settle {
                until: now + settle,
            };
            return;
        }
        if now >= next_request {
            for target in idle {
                let m = HostStateRequest {
                    target,
                    request: StateRequestKind::Stream,
                };
                self.send("a stream request", &m);
            }
            let next_request = (now + 100 * MS).min(until);
            self.phase = Phase::Streams {
                until,
                next_request,
            };
            self.wake_by(next_request);
        }
    }

    fn window(&mut self, now: Nanos) {
        self.say(format!(
            "pre-shot checks: zeroing on a quiet window of {:.0} ms",
            self.opts.preshot_window_s * 1e3
        ));
        self.collected.clear();
        self.out.push(Command::Rx(RxCommand::Collect(true)));
        let window = (self.opts.preshot_window_s * 1e9) as u64;
        self.phase = Phase::Window {
            start: now,
            until: now + window,
        };
    }

    fn judge_window(&mut self, now: Nanos, start: Nanos) {
        let (results, blockers) = self.preshot_results(start, now);
        self.out.push(Command::Preshot(results.clone()));
        let zeros: Vec<f64> = results
            .iter()
            .map(|r| if r.failure.is_none() { r.offset } else { 0.0 })
            .collect();
        self.out.push(Command::RecordDaq {
            zeros: zeros.clone(),
            results: results.clone(),
            window_ns: (start, now),
        });
        self.preshot = results;
        self.phase = Phase::WaitRecording {
            until: now + 500 * MS,
            zeros,
            blockers,
        };
    }

    /// Arms, if nothing blocks it: the machine's request, then `HOST_Arm`.
    fn arm(&mut self, now: Nanos, preshot_blockers: Vec<ArmBlocker>) {
        let mut blockers = self.arm_blockers();
        blockers.extend(preshot_blockers);
        if let Some(b) = self.timer_blocker(now) {
            blockers.push(b);
        }
        let token = TestToken(self.plan.token);
        let step = self.machine_step(now, Event::ArmRequest { token, blockers });
        if let Some(refusal) = step.refusal {
            self.stop(now, refusal.to_string());
            return;
        }
        self.say("arming");
        let session_before = self.status.as_ref().map(|(_, s)| s.arm_session);
        let rejects_before = self.reject_events;
        // Echo the challenge the sled announces now (docs/protocol.md).
        let challenge = self.status.as_ref().map_or(0, |(_, s)| s.challenge);
        let arm = match HostArm::signed(
            &self.key,
            self.plan.token,
            self.plan.upload.crc(),
            self.plan.arm_window_s,
            challenge,
        ) {
            Ok(arm) => arm,
            Err(e) => {
                self.stop(now, HostError::from(e).to_string());
                return;
            }
        };
        // The heartbeat says Armed before the sled needs it (at fire).
        self.send("HOST_Arm", &arm);
        self.phase = Phase::Arming {
            until: now + 1_000 * MS,
            session_before,
            rejects_before,
        };
    }

    fn arming(
        &mut self,
        now: Nanos,
        until: Nanos,
        session_before: Option<u16>,
        rejects_before: u64,
    ) {
        let rejected = self.reject_events > rejects_before;
        let heard = rejected
            || self.status.as_ref().is_some_and(|(_, st)| {
                st.state == SledState::Armed && Some(st.arm_session) != session_before
            });
        if !heard && now < until {
            return;
        }
        let (session, fire_nonce) = match &self.status {
            Some((_, st)) if heard && st.state == SledState::Armed => {
                (st.arm_session, st.challenge)
            }
            _ => {
                let why = if rejected {
                    format!(
                        "the sled refused HOST_Arm: {}",
                        self.last_reject.map_or("?".into(), |r| r.to_string())
                    )
                } else {
                    "the sled did not confirm the arm within 1 s".into()
                };
                self.abort(now, why);
                return;
            }
        };
        let text = format!("armed: session {session}, token {:08x}", self.plan.token);
        self.event(now, Level::Info, text);
        let t0 = self.t0_ns;
        if now + FIRE_LEAD_NS > t0 {
            let text = format!(
                "the rig was not armed before t = 0: the countdown ({:.1} s) is too short for this rig",
                self.opts.countdown_s
            );
            self.abort(now, text);
            return;
        }
        self.say(format!(
            "armed: firing at t = 0, in {:.1} s",
            (t0 - now) as f64 * 1e-9
        ));
        self.phase = Phase::Countdown {
            until: t0 - FIRE_LEAD_NS,
            session,
            fire_nonce,
        };
    }

    fn countdown(&mut self, now: Nanos, until: Nanos, session: u16, fire_nonce: u32) {
        const EXPIRED: &str = "the arm window expired before the fire: the sled was disarmed";
        if self.machine.state().kind() != StateKind::Armed {
            if let State::Idle = self.machine.state() {
                self.stop(now, EXPIRED.into());
            } else {
                self.wait_final(now);
            }
            return;
        }
        if now < until {
            self.wake_by(until);
            return;
        }
        let t0 = self.t0_ns;
        let token = TestToken(self.plan.token);
        let step = self.machine_step(t0, Event::FireRequest { token });
        if step.arm_expired {
            self.stop(now, EXPIRED.into());
            return;
        }
        if let Some(r) = step.refusal {
            self.stop(now, r.to_string());
            return;
        }
        if step
            .actions
            .iter()
            .any(|a| matches!(a, Action::SendFire { .. }))
        {
            match HostFire::signed(&self.key, self.plan.token, session, fire_nonce) {
                Ok(fire) => self.ctl(crate::msg::CtlCommand::Fire { fire, at_ns: t0 }, true),
                Err(e) => {
                    self.stop(now, HostError::from(e).to_string());
                    return;
                }
            }
        }
        let profile_s = self.plan.command_mps2.len() as f64 * self.plan.period_ns as f64 * 1e-9;
        let budget = ((profile_s + 8.0) * 1e9) as u64 + t0.saturating_sub(now);
        self.phase = Phase::Flying {
            until: now + budget,
        };
    }
}
