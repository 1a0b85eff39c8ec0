//! The supervisor stepped by hand: scripted inputs at chosen times, the
//! commands it returns checked one by one. (Whole shots, with the real
//! engines and the mock rig, are `tests/cosim.rs` and `tests/fault_matrix.rs`.)
#![allow(clippy::unwrap_used)]

use sled_protocol::msg::{ProfileState, SledProfileStatus, SledState, SledStatus};

use super::*;
use crate::plan::Plan;
use crate::state::{Machine, Timing};

const T: Nanos = 1_000_000_000_000;

fn plan() -> Plan {
    Plan::build(crate::plan::tests::standard_request()).unwrap()
}

fn supervisor<'p>(plan: &'p Plan, opts: &'p RunOptions) -> Supervisor<'p> {
    let machine = Machine::new(Timing::default());
    let key = sled_protocol::secoc::RigKey::from_bytes([7; 16]);
    Supervisor::new(
        plan,
        opts,
        machine,
        key,
        TimerRule::Virtual,
        T + 10_000 * MS,
    )
}

/// The frames among `cmds`, in order.
fn frames(cmds: &[Command]) -> Vec<sled_protocol::Frame> {
    cmds.iter()
        .filter_map(|c| match c {
            Command::Send { frame, .. } => Some(*frame),
            _ => None,
        })
        .collect()
}

fn sends(cmds: &[Command]) -> Vec<sled_protocol::CanId> {
    frames(cmds).iter().map(|f| f.id()).collect()
}

fn idle_sled(at: Nanos) -> Input {
    Input::Rx(RxReport::Status {
        rx_ns: at,
        status: SledStatus {
            state: SledState::Idle,
            ..SledStatus::default()
        },
    })
}

fn healthy(at: Nanos) -> Input {
    Input::Ctl(CtlEvent::NodesHealthy { at_ns: at })
}

/// Steps from `Start` to the upload: connected, the sled Idle, every
/// clock locked.
fn to_upload(s: &mut Supervisor<'_>) -> Vec<Command> {
    s.step(T, []);
    let n = s.locked.len();
    let mut inputs = vec![idle_sled(T + MS), healthy(T + MS)];
    inputs.extend((0..n).map(|node| Input::Rx(RxReport::ClockLocked { node })));
    s.step(T + 2 * MS, inputs)
}

#[test]
fn a_rig_that_never_answers_stops_the_sequence_naming_every_silent_node_and_sends_nothing() {
    let plan = plan();
    let opts = RunOptions::default();
    let mut s = supervisor(&plan, &opts);
    let first = s.step(T, []);
    assert!(
        first
            .iter()
            .any(|c| matches!(c, Command::Say(t) if t.starts_with("connecting"))),
        "{first:?}"
    );
    let timeout = (opts.connect_timeout_s * 1e9) as u64;
    let before = s.step(T + timeout - 1, []);
    assert_eq!(s.end(), None);
    let after = s.step(T + timeout, []);
    let Some(SeqEnd::Stopped(why)) = s.end() else {
        panic!("not stopped: {:?}", s.end())
    };
    assert!(why.starts_with("no answer from sled, "), "{why}");
    assert!(
        why.ends_with(&format!("within {:.1} s", opts.connect_timeout_s)),
        "{why}"
    );
    for cmds in [&first, &before, &after] {
        assert!(
            sends(cmds).is_empty(),
            "sent before any node answered: {cmds:?}"
        );
    }
}

#[test]
fn a_sled_armed_by_someone_else_stops_the_sequence_before_anything_is_sent() {
    let plan = plan();
    let opts = RunOptions::default();
    let mut s = supervisor(&plan, &opts);
    s.step(T, []);
    let armed = Input::Rx(RxReport::Status {
        rx_ns: T,
        status: SledStatus {
            state: SledState::Armed,
            ..SledStatus::default()
        },
    });
    let cmds = s.step(T + MS, [armed, healthy(T + MS)]);
    assert_eq!(
        s.end(),
        Some(&SeqEnd::Stopped(
            "the sled is Armed already: another host is driving it".into()
        ))
    );
    assert!(sends(&cmds).is_empty(), "{cmds:?}");
}

#[test]
fn the_upload_sends_one_segment_per_millisecond_and_resumes_where_the_sled_lost_it() {
    let plan = plan();
    let opts = RunOptions::default();
    let mut s = supervisor(&plan, &opts);
    let begin_id = plan.upload.begin().to_frame().unwrap().id();
    let segment_id = plan.upload.segments()[0].to_frame().unwrap().id();
    let cmds = to_upload(&mut s);
    // The begin frame and the first segment at once.
    assert_eq!(sends(&cmds), vec![begin_id, segment_id]);
    let t = T + 2 * MS;
    assert_eq!(s.wake_ns(), Some(t + MS));
    // Not before its millisecond: nothing.
    assert!(sends(&s.step(t + MS - 1, [])).is_empty());
    // Segments 1 and 2, a millisecond apart.
    let seg = |k: usize| plan.upload.segments()[k].to_frame().unwrap();
    for (k, at) in [(1, t + MS), (2, t + 2 * MS)] {
        assert_eq!(frames(&s.step(at, [])), vec![seg(k)]);
    }
    // The sled lost the sequence at segment 1: it comes again.
    let lost = Input::Rx(RxReport::Profile {
        rx_ns: t + 2 * MS,
        status: SledProfileStatus {
            status: ProfileState::SequenceError,
            next_segment: 1,
            profile_crc: 0,
        },
    });
    assert_eq!(frames(&s.step(t + 3 * MS, [lost])), vec![seg(1)]);
}

#[test]
fn a_failed_required_send_ends_the_sequence_with_its_cause_and_no_more_frames_go_out() {
    let plan = plan();
    let opts = RunOptions::default();
    let mut s = supervisor(&plan, &opts);
    to_upload(&mut s);
    let cmds = s.step(
        T + 3 * MS,
        [Input::Failed("the CAN bus: vbus:x: bus off".into())],
    );
    assert_eq!(
        s.end(),
        Some(&SeqEnd::Stopped("the CAN bus: vbus:x: bus off".into()))
    );
    assert!(sends(&cmds).is_empty(), "{cmds:?}");
    assert!(sends(&s.step(T + 10 * MS, [])).is_empty());
}

#[test]
fn an_operator_abort_is_said_once_and_commands_the_sled_safe() {
    let plan = plan();
    let opts = RunOptions::default();
    let mut s = supervisor(&plan, &opts);
    to_upload(&mut s);
    let cmds = s.step(T + 3 * MS, [Input::OperatorAbort]);
    let safe: Vec<_> = cmds
        .iter()
        .filter(|c| {
            matches!(
                c,
                Command::Ctl {
                    command: CtlCommand::Abort { .. },
                    ..
                }
            )
        })
        .collect();
    assert_eq!(safe.len(), 1, "{cmds:?}");
    let said = |cmds: &[Command]| {
        cmds.iter()
            .filter(|c| matches!(c, Command::Event { text, .. } if text == "operator abort"))
            .count()
    };
    assert_eq!(said(&cmds), 1);
    // The flag stays set: it is not said again.
    assert_eq!(said(&s.step(T + 4 * MS, [Input::OperatorAbort])), 0);
    assert_eq!(s.machine().state().kind(), StateKind::Aborted);
}
