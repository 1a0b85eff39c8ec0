//! Plays recorded frames back onto a bus with their original timing, so a
//! downstream tool (a logger, a dashboard, a second host) sees what the rig
//! sent (`sledctl replay LOG --to-bus BUS`).
//!
//! [`schedule`] is pure: it turns recorded bus timestamps into offsets from
//! the first frame, divided by the speed factor. [`play`] sends each frame
//! at `start + offset` with absolute-deadline sleeps on the injected
//! [`Clock`] (never relative sleeps, which would add up every wake-up's
//! lateness over a test), and measures how late each send was.
//!
//! [`leave_out_host_frames`] (pure) takes out, by default, every frame the
//! DBC says the host sends: arm, fire, abort, reset, state requests, time
//! sync, setpoints, profile upload and heartbeats. A replayed command is
//! never what a rig should act on, and a replayed host heartbeat would feed
//! a live sled's watchdog for a host that is gone. The rig refuses a
//! replayed arm or fire anyway (challenge and key, docs/protocol.md); the
//! others it cannot tell from the live host's, so they stay off the bus
//! unless asked for.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use std::collections::BTreeMap;

use sled_protocol::{Database, Frame};

use crate::clock::{Clock, Timestamp};
use crate::transport::{Error, Transport};

/// One frame and when to send it, from the start of the playback.
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduled {
    pub offset_ns: u64,
    pub frame: Frame,
}

/// Orders `(recorded bus time in ns, frame)` pairs by time and turns them
/// into offsets from the first, scaled by `1 / speed` (`speed` 2 plays twice
/// as fast). A non-positive or non-finite speed is refused.
pub fn schedule(
    frames: impl IntoIterator<Item = (u64, Frame)>,
    speed: f64,
) -> Result<Vec<Scheduled>, Error> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(Error::BadSpec {
            spec: format!("playback speed {speed}"),
            reason: "expected a positive factor (1 = original timing)".into(),
        });
    }
    let mut frames: Vec<(u64, Frame)> = frames.into_iter().collect();
    // Stable: frames with the same timestamp keep their recorded order.
    frames.sort_by_key(|(t, _)| *t);
    let first = frames.first().map_or(0, |(t, _)| *t);
    Ok(frames
        .into_iter()
        .map(|(t, frame)| Scheduled {
            offset_ns: ((t - first) as f64 / speed).round() as u64,
            frame,
        })
        .collect())
}

/// The host's frames a playback left out, by message name.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LeftOut {
    pub total: u64,
    pub by_message: BTreeMap<String, u64>,
}

impl LeftOut {
    /// `12 HOST_Heartbeat, 1 HOST_Arm, …`, most first.
    pub fn describe(&self) -> String {
        let mut v: Vec<(&String, &u64)> = self.by_message.iter().collect();
        v.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        v.iter()
            .map(|(m, n)| format!("{n} {m}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Splits off the frames whose message the database says the host sends
/// (transmitter `HOST`), counting them; the rest keep their order.
pub fn leave_out_host_frames(
    frames: Vec<(u64, Frame)>,
    db: &Database,
) -> (Vec<(u64, Frame)>, LeftOut) {
    let host: Vec<(u32, bool, &str)> = db
        .messages
        .iter()
        .filter(|m| m.sender == "HOST")
        .map(|m| (m.id, m.extended, m.name.as_str()))
        .collect();
    let mut left = LeftOut::default();
    let mut kept = Vec::with_capacity(frames.len());
    for (t, f) in frames {
        let id = f.id();
        match host
            .iter()
            .find(|(raw, ext, _)| *raw == id.raw() && *ext == id.is_extended())
        {
            Some((_, _, name)) => {
                left.total += 1;
                *left.by_message.entry((*name).to_string()).or_default() += 1;
            }
            None => kept.push((t, f)),
        }
    }
    (kept, left)
}

/// What a playback did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlayStats {
    pub sent: u64,
    /// Frames not sent: the bus refused them (an FD frame on a classic bus).
    pub refused: u64,
    /// How late the sends were against their deadlines, ns.
    pub late_p50_ns: u64,
    pub late_p99_ns: u64,
    pub late_max_ns: u64,
    /// Stopped before the last frame (the stop flag was raised).
    pub stopped: bool,
    /// Length of the schedule that was played, s.
    pub duration_s: f64,
}

/// Sends `schedule` on `bus`, starting `lead` from now on `clock` (time for
/// the caller's set-up to settle, so the first frames are not sent late in
/// a pile), until done or `stop` is raised. A full transmit queue is retried until the frame's slot has
/// passed by 100 ms; refusals of single frames are counted, any other bus
/// error ends the playback.
pub fn play(
    schedule: &[Scheduled],
    bus: &dyn Transport,
    clock: &dyn Clock,
    lead: Duration,
    stop: &AtomicBool,
) -> Result<PlayStats, Error> {
    let start = clock.now() + lead;
    let mut late_ns: Vec<u64> = Vec::with_capacity(schedule.len());
    let mut stats = PlayStats::default();
    for s in schedule {
        if stop.load(Ordering::Relaxed) {
            stats.stopped = true;
            break;
        }
        let deadline = start + Duration::from_nanos(s.offset_ns);
        if clock.now() < deadline {
            clock.sleep_until(deadline);
        }
        let give_up = deadline + Duration::from_millis(100);
        loop {
            match bus.send(&s.frame) {
                Ok(()) => {
                    stats.sent += 1;
                    late_ns.push(clock.now().saturating_duration_since(deadline).as_nanos() as u64);
                    break;
                }
                Err(Error::TxQueueFull { .. }) if clock.now() < give_up => {
                    clock.sleep_until(clock.now() + Duration::from_micros(50));
                }
                Err(Error::FrameTooLarge { .. }) => {
                    stats.refused += 1;
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        stats.duration_s = Timestamp::from_nanos(s.offset_ns).as_secs_f64();
    }
    late_ns.sort_unstable();
    let pick = |q: f64| {
        late_ns
            .get(((late_ns.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(0)
    };
    stats.late_p50_ns = pick(0.5);
    stats.late_p99_ns = pick(0.99);
    stats.late_max_ns = late_ns.last().copied().unwrap_or(0);
    Ok(stats)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::clock::ManualClock;
    use crate::vbus::Vbus;
    use crate::{CanId, OpenOptions};

    #[test]
    fn host_frames_are_left_out_and_counted() {
        use sled_protocol::CanMessage;
        use sled_protocol::msg::{HostArm, HostFire, HostHeartbeat, HostState, SledStatus};
        let db = sled_protocol::builtin().unwrap();
        let k = sled_protocol::secoc::RigKey::TEST;
        let arm = HostArm::signed(&k, 1, 2, 30, 3).unwrap();
        let fire = HostFire::signed(&k, 1, 2, 3).unwrap();
        let hb = HostHeartbeat {
            counter: 0,
            host_state: HostState::Armed,
            protocol_version: 2,
        };
        let status = SledStatus::default().to_frame().unwrap();
        let frames = vec![
            (1, hb.to_frame().unwrap()),
            (2, status),
            (3, arm.to_frame().unwrap()),
            (4, hb.to_frame().unwrap()),
            (5, fire.to_frame().unwrap()),
            (6, status),
        ];
        let (kept, left) = leave_out_host_frames(frames, db);
        assert_eq!(kept, vec![(2, status), (6, status)]);
        assert_eq!(left.total, 4);
        assert_eq!(left.describe(), "2 HOST_Heartbeat, 1 HOST_Arm, 1 HOST_Fire");
        // Every message the host sends is covered, and no node's.
        for m in &db.messages {
            assert_eq!(
                m.sender == "HOST",
                m.name.starts_with("HOST_"),
                "{}",
                m.name
            );
        }
    }

    fn frame(id: u16) -> Frame {
        Frame::classic(CanId::standard(id).unwrap(), &[id as u8]).unwrap()
    }

    #[test]
    fn schedule_orders_offsets_from_the_first_and_scales_by_speed() {
        let s = schedule(
            [
                (5_000_000, frame(2)),
                (1_000_000, frame(1)),
                (5_000_000, frame(3)),
            ],
            2.0,
        )
        .unwrap();
        let got: Vec<(u64, u32)> = s
            .iter()
            .map(|s| (s.offset_ns, s.frame.id().raw()))
            .collect();
        assert_eq!(got, vec![(0, 1), (2_000_000, 2), (2_000_000, 3)]);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = schedule([(0, frame(1))], bad).unwrap_err();
            assert!(e.to_string().contains("speed"), "{e}");
        }
    }

    #[test]
    fn play_sends_each_frame_at_its_deadline_on_the_injected_clock() {
        let name = format!("player-unit-{}", std::process::id());
        let bus = Vbus::open(&name, None).unwrap();
        let tx = bus.join(OpenOptions::default()).unwrap();
        let rx = bus.join(OpenOptions::default()).unwrap();
        let clock = ManualClock::auto_advancing(Timestamp::from_nanos(1_000_000_000));
        let sched = schedule(
            (0..5u16).map(|i| (u64::from(i) * 3_000_000, frame(0x100 + i))),
            1.0,
        )
        .unwrap();
        let stats = play(&sched, &tx, &clock, Duration::ZERO, &AtomicBool::new(false)).unwrap();
        assert_eq!(stats.sent, 5);
        assert_eq!(stats.late_max_ns, 0, "a manual clock is never late");
        assert!((stats.duration_s - 0.012).abs() < 1e-12);
        // The clock ends at the last deadline: the sleeps were absolute.
        assert_eq!(clock.now(), Timestamp::from_nanos(1_012_000_000));
        let mut ids = Vec::new();
        // The bus is paced by bit time on the real clock: wait for the wire.
        while ids.len() < 5
            && let Some(r) = rx.recv_timeout(Duration::from_secs(2)).unwrap()
        {
            ids.push(r.frame.id().raw());
        }
        assert_eq!(ids, vec![0x100, 0x101, 0x102, 0x103, 0x104]);
    }

    #[test]
    fn a_raised_stop_flag_ends_the_playback() {
        let name = format!("player-stop-{}", std::process::id());
        let bus = Vbus::open(&name, None).unwrap();
        let tx = bus.join(OpenOptions::default()).unwrap();
        let clock = ManualClock::auto_advancing(Timestamp::ZERO);
        let sched = schedule([(0, frame(1)), (1_000, frame(2))], 1.0).unwrap();
        let stats = play(&sched, &tx, &clock, Duration::ZERO, &AtomicBool::new(true)).unwrap();
        assert!(stats.stopped);
        assert_eq!(stats.sent, 0);
    }
}
