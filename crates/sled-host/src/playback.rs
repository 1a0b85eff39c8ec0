//! A record's raw CAN frames made ready to play back onto a bus
//! (`sledctl replay --to-bus`): each recorded frame as the transport sends
//! it (error frames are not replayed), the host's own frames left out unless
//! asked for, and what the playback did, as text and as one JSON object.
//!
//! A replayed command is never meant for a live rig, and a replayed
//! heartbeat would feed a live sled's watchdog for a host that is not
//! there: that is why the host's frames are left out by default. A live rig
//! refuses a replayed arm or fire even then (docs/protocol.md). The timing
//! and the sending are `sled_can::player`'s.

use std::fmt::Write as _;
use std::path::Path;

use sled_can::player::{LeftOut, PlayStats};
use sled_can::{CanId, Frame};
use sled_record::{CanFrame, Ending, FrameFlags, Record};

use crate::error::{HostError, Result};

/// A recorded frame as the transport sends it; `None` for an error frame
/// (a controller reports them, nobody sends them).
pub fn wire_frame(f: &CanFrame) -> std::result::Result<Option<Frame>, String> {
    let bad = |e: sled_protocol::Error| e.to_string();
    if f.flags.contains(FrameFlags::ERROR) {
        return Ok(None);
    }
    let id = if f.flags.contains(FrameFlags::EXTENDED) {
        CanId::extended(f.id).map_err(bad)?
    } else {
        let short = u16::try_from(f.id).map_err(|e| format!("11-bit id out of range: {e}"))?;
        CanId::standard(short).map_err(bad)?
    };
    let data = &f.data[..usize::from(f.len).min(f.data.len())];
    let frame = if f.flags.contains(FrameFlags::RTR) {
        Frame::remote(id, f.len.min(8)).map_err(bad)?
    } else if f.flags.contains(FrameFlags::FD) {
        Frame::fd_padded(id, data, f.flags.contains(FrameFlags::BRS))
            .map_err(bad)?
            .with_esi(f.flags.contains(FrameFlags::ESI))
    } else {
        Frame::classic(id, data).map_err(bad)?
    };
    Ok(Some(frame))
}

/// The frames of a record to play, in recorded order with their bus times.
#[derive(Debug, Clone)]
pub struct Frames {
    /// (recorded bus time ns, frame).
    pub frames: Vec<(u64, Frame)>,
    /// Recorded error frames, not replayed.
    pub skipped_error_frames: u64,
    /// The host's frames left out.
    pub left_out: LeftOut,
}

/// The raw frames of `rec` (those of bus `from_bus` only, when given), the
/// host's left out unless `include_host_commands`. `log` names the record in
/// errors.
pub fn frames(
    rec: &Record,
    log: &Path,
    from_bus: Option<&str>,
    include_host_commands: bool,
) -> Result<Frames> {
    let recorded = rec.can_frames(from_bus);
    if recorded.is_empty() {
        let buses: Vec<&str> = rec
            .topics()
            .iter()
            .filter(|t| t.kind == "can")
            .map(|t| t.topic.as_str())
            .collect();
        return Err(HostError::config(
            log.display().to_string(),
            format!(
                "no raw CAN frames to play{} (recorded CAN topics: {})",
                from_bus.map_or(String::new(), |b| format!(" on bus {b}")),
                if buses.is_empty() {
                    "none".to_string()
                } else {
                    buses.join(", ")
                }
            ),
        ));
    }
    let mut skipped_error_frames = 0u64;
    let mut pairs = Vec::with_capacity(recorded.len());
    for r in &recorded {
        let frame = wire_frame(&r.frame).map_err(|why| {
            HostError::config(
                format!(
                    "{}: recorded frame id 0x{:X} on {}",
                    log.display(),
                    r.frame.id,
                    r.bus
                ),
                why,
            )
        })?;
        match frame {
            Some(f) => pairs.push((r.frame.bus_time_ns, f)),
            None => skipped_error_frames += 1,
        }
    }
    let (frames, left_out) = if include_host_commands {
        (pairs, LeftOut::default())
    } else {
        let db = sled_protocol::builtin()
            .map_err(|e| HostError::config("the built-in DBC", e.to_string()))?;
        sled_can::player::leave_out_host_frames(pairs, db)
    };
    Ok(Frames {
        frames,
        skipped_error_frames,
        left_out,
    })
}

/// What a playback did, with what it needs to say so.
#[derive(Debug, Clone)]
pub struct Played<'a> {
    /// The record played.
    pub log: &'a Path,
    /// The bus, as the log names it (`vcan0`, `vbus:NAME`).
    pub bus: &'a str,
    /// The speed factor.
    pub speed: f64,
    /// How the record ended.
    pub ending: &'a Ending,
    /// The record's integrity, for people.
    pub integrity: &'a str,
    /// The player's counts and lateness.
    pub stats: &'a PlayStats,
    /// Recorded error frames, not replayed.
    pub skipped_error_frames: u64,
    /// The host's frames left out.
    pub left_out: &'a LeftOut,
    /// What the OS granted the player (SCHED_FIFO or not).
    pub realtime: String,
}

impl Played<'_> {
    /// The JSON object of `--json`.
    pub fn json(&self) -> serde_json::Value {
        let s = self.stats;
        serde_json::json!({
            "log": self.log,
            "bus": self.bus,
            "speed": self.speed,
            "ending": self.ending.word(),
            "integrity": self.integrity,
            "frames_sent": s.sent,
            "frames_refused": s.refused,
            "error_frames_skipped": self.skipped_error_frames,
            "host_frames_left_out": self.left_out.total,
            "host_frames_left_out_by_message": self.left_out.by_message,
            "duration_s": s.duration_s,
            "late_p50_us": s.late_p50_ns as f64 * 1e-3,
            "late_p99_us": s.late_p99_ns as f64 * 1e-3,
            "late_max_us": s.late_max_ns as f64 * 1e-3,
            "realtime": self.realtime,
        })
    }

    /// The lines for people: what was played, how late, what was not.
    pub fn text(&self) -> String {
        let s = self.stats;
        let mut out = String::new();
        _ = writeln!(
            out,
            "played {} frames in {:.3} s onto {}; late p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
            s.sent,
            s.duration_s,
            self.bus,
            s.late_p50_ns as f64 * 1e-3,
            s.late_p99_ns as f64 * 1e-3,
            s.late_max_ns as f64 * 1e-3
        );
        if s.refused > 0 {
            _ = writeln!(
                out,
                "note: {} frames refused by the bus (CAN FD frames on a classic bus)",
                s.refused
            );
        }
        if self.left_out.total > 0 {
            _ = writeln!(
                out,
                "left out {} frames the host sent ({}); --include-host-commands plays them",
                self.left_out.total,
                self.left_out.describe()
            );
        }
        if self.skipped_error_frames > 0 {
            _ = writeln!(
                out,
                "note: {} recorded error frames not replayed",
                self.skipped_error_frames
            );
        }
        if !matches!(self.ending, Ending::Completed) {
            _ = writeln!(
                out,
                "note: the record ended {}: {}",
                self.ending.word(),
                self.integrity
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorded_frames_go_back_on_the_wire_as_they_were() {
        let fd = CanFrame::new(0x120, FrameFlags::FD | FrameFlags::BRS, &[0x5a; 48], 7);
        let f = wire_frame(&fd).unwrap().unwrap();
        assert!(f.is_fd() && f.brs());
        assert_eq!(f.data(), &[0x5a; 48][..]);
        let ext = CanFrame::new(0x1234_5678, FrameFlags::EXTENDED, &[1, 2, 3], 7);
        assert!(wire_frame(&ext).unwrap().unwrap().id().is_extended());
        let classic = CanFrame::new(0x7ff, FrameFlags::empty(), &[9], 7);
        assert_eq!(wire_frame(&classic).unwrap().unwrap().data(), &[9][..]);
    }

    #[test]
    fn error_frames_are_not_replayed_and_bad_ids_are_refused() {
        let err = CanFrame::new(0x20, FrameFlags::ERROR, &[0; 8], 7);
        assert!(wire_frame(&err).unwrap().is_none());
        let wide = CanFrame::new(0x1_0000, FrameFlags::empty(), &[0], 7);
        assert_eq!(
            wire_frame(&wide).unwrap_err(),
            "11-bit id out of range: out of range integral type conversion attempted"
        );
    }

    #[test]
    fn the_text_says_what_was_left_out() {
        let stats = PlayStats {
            sent: 10,
            refused: 1,
            ..PlayStats::default()
        };
        let left_out = LeftOut {
            total: 2,
            by_message: [("HOST_Heartbeat".to_string(), 2)].into(),
        };
        let played = Played {
            log: Path::new("x.mcap"),
            bus: "vbus:t",
            speed: 1.0,
            ending: &Ending::Truncated,
            integrity: "cut short",
            stats: &stats,
            skipped_error_frames: 3,
            left_out: &left_out,
            realtime: String::new(),
        };
        let text = played.text();
        assert!(
            text.starts_with("played 10 frames in 0.000 s onto vbus:t;"),
            "{text}"
        );
        assert!(text.contains("note: 1 frames refused by the bus"), "{text}");
        assert!(
            text.contains("left out 2 frames the host sent (2 HOST_Heartbeat)"),
            "{text}"
        );
        assert!(
            text.contains("note: 3 recorded error frames not replayed"),
            "{text}"
        );
        assert!(
            text.ends_with("note: the record ended truncated: cut short\n"),
            "{text}"
        );
        assert_eq!(played.json()["frames_sent"], 10);
    }
}
