//! Room for a record: its size estimated before the shot, the free space of its directory
//! checked against it, and the space reserved before firing.
//!
//! The estimate is pure ([`SizeModel::estimate_bytes`] over a [`RecordLoad`]: rows of signals
//! and CAN frames per second, for how long). Its constants are measured on a demo record (see
//! docs/performance.md, "Record size"): JSON bytes per message and per value as the writer
//! encodes them, and the fraction zstd level 1 leaves of them. The host refuses a shot when the
//! record's directory has less than [`ROOM_FACTOR`] times the estimate free
//! ([`check_room`]), and the recorder reserves the estimate in the file before the shot
//! ([`reserve`]) so a disk filled by something else cannot cost the record; the reservation is
//! given back when the file is closed ([`release`]). The two file system calls (`statvfs`,
//! `fallocate`) are the only I/O here.

use std::fs::File;
use std::path::{Path, PathBuf};

use crate::error::{RecordError, Result};

/// The free space the record's directory needs, as a multiple of the estimate: room for an
/// estimate that is short, the summary, and a second record.
pub const ROOM_FACTOR: u64 = 3;

/// What a shot records, per second of log time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordLoad {
    /// Signal groups: (rows per second, values per row).
    pub groups: Vec<(f64, usize)>,
    /// Raw CAN frames per second (every frame on the bus, both ways).
    pub can_frames_per_s: f64,
    /// Events, state transitions and other small messages per second.
    pub other_per_s: f64,
    /// From the record's creation to its close, s.
    pub duration_s: f64,
    /// Attachments and metadata written once (config files, the DBC), bytes.
    pub fixed_bytes: u64,
}

/// The encoded size of each kind of message and what compression leaves of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SizeModel {
    /// Bytes of one signal row apart from its values (MCAP message header, time stamp).
    pub row_bytes: f64,
    /// Bytes each value adds to a row (`"name":value,`).
    pub value_bytes: f64,
    /// Bytes of one raw CAN FD frame (header, JSON with the data bytes as numbers).
    pub frame_bytes: f64,
    /// Bytes of an event or state message.
    pub other_bytes: f64,
    /// Compressed size / uncompressed size of the chunks.
    pub compressed_fraction: f64,
    /// Bytes of each message's entry in the message indexes after its chunk (uncompressed:
    /// a log time and an offset).
    pub index_bytes: f64,
}

impl SizeModel {
    /// Measured on a `sledctl demo` record (4.4 s, 82 788 messages, 4.59 MB) with zstd
    /// level 1; how, in docs/performance.md ("Record size").
    pub const MEASURED: SizeModel = SizeModel {
        row_bytes: 60.0,
        value_bytes: 38.0,
        frame_bytes: 310.0,
        other_bytes: 150.0,
        compressed_fraction: 0.19,
        index_bytes: 16.0,
    };

    /// The record's size in bytes: the messages compressed, plus what is written once, plus
    /// the summary (a chunk index per 250 ms chunk, well under a kilobyte each).
    pub fn estimate_bytes(&self, load: &RecordLoad) -> u64 {
        let duration_s = load.duration_s.max(0.0);
        let rows_per_s: f64 = load
            .groups
            .iter()
            .map(|(rate_hz, values)| rate_hz * (self.row_bytes + self.value_bytes * *values as f64))
            .sum();
        let raw_per_s = rows_per_s
            + load.can_frames_per_s * self.frame_bytes
            + load.other_per_s * self.other_bytes;
        let messages_per_s = load.groups.iter().map(|(rate_hz, _)| rate_hz).sum::<f64>()
            + load.can_frames_per_s
            + load.other_per_s;
        let chunks = (duration_s / 0.25).ceil();
        let summary = 64.0 * 1024.0 + chunks * 1024.0;
        let per_s = raw_per_s * self.compressed_fraction + messages_per_s * self.index_bytes;
        (per_s * duration_s + summary) as u64 + load.fixed_bytes
    }
}

impl Default for SizeModel {
    fn default() -> Self {
        SizeModel::MEASURED
    }
}

/// What [`check_room`] found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Room {
    pub free_bytes: u64,
    pub needed_bytes: u64,
    pub estimate_bytes: u64,
}

/// The verdict on the free space, pure: refused (an error naming free and needed space) when
/// `free_bytes` is less than [`ROOM_FACTOR`] times `estimate_bytes`.
pub fn judge_room(dir: &Path, free_bytes: u64, estimate_bytes: u64) -> Result<Room> {
    let needed_bytes = estimate_bytes.saturating_mul(ROOM_FACTOR);
    if free_bytes < needed_bytes {
        return Err(RecordError::NoRoom {
            dir: dir.to_path_buf(),
            free_bytes,
            needed_bytes,
            estimate_bytes,
        });
    }
    Ok(Room {
        free_bytes,
        needed_bytes,
        estimate_bytes,
    })
}

/// Checks the free space where the record will be written (`dir`, or the nearest directory
/// above it that exists, as the recorder creates it).
pub fn check_room(dir: &Path, estimate_bytes: u64) -> Result<Room> {
    let free = free_bytes(dir)?;
    judge_room(dir, free, estimate_bytes)
}

/// Bytes an unprivileged writer may still use on the file system holding `dir` (`statvfs`:
/// available blocks × fragment size).
pub fn free_bytes(dir: &Path) -> Result<u64> {
    let existing: PathBuf = dir
        .ancestors()
        .find(|p| p.is_dir())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    statvfs_available(&existing)
        .map_err(|e| RecordError::io(&existing, "reading its free space", e))
}

#[cfg(unix)]
fn statvfs_available(dir: &Path) -> std::io::Result<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes())
        .map_err(|_| std::io::Error::other("the path holds a NUL byte"))?;
    // SAFETY: `c` is a valid NUL-terminated path and `st` a properly sized out-parameter.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut st) };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
}

#[cfg(not(unix))]
fn statvfs_available(_dir: &Path) -> std::io::Result<u64> {
    Ok(u64::MAX)
}

/// Reserves `bytes` for `file` without changing its length (Linux `fallocate` with
/// `FALLOC_FL_KEEP_SIZE`, so a crash still leaves a file that ends where the data end).
/// `Ok(false)` when the file system cannot reserve (the shot goes on unreserved); an error
/// when it has not the room.
pub fn reserve(file: &File, bytes: u64) -> std::io::Result<bool> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let len = libc::off_t::try_from(bytes).unwrap_or(libc::off_t::MAX);
        // SAFETY: a valid open file descriptor; the call only allocates blocks.
        let rc = unsafe { libc::fallocate(file.as_raw_fd(), libc::FALLOC_FL_KEEP_SIZE, 0, len) };
        if rc == 0 {
            return Ok(true);
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::EOPNOTSUPP) | Some(libc::ENOSYS) => Ok(false),
            _ => Err(e),
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (file, bytes);
        Ok(false)
    }
}

/// Gives back what [`reserve`] held beyond `written` bytes: the file is cut to what was
/// written, which frees the blocks past its end.
pub fn release(file: &File, written: u64) -> std::io::Result<()> {
    file.set_len(written)
}

/// Bytes for a person: `1.5 MB`, `340 kB`, `12 B` (SI, as `df -H` prints).
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["kB", "MB", "GB", "TB", "PB"];
    if bytes < 1000 {
        return format!("{bytes} B");
    }
    let mut v = bytes as f64 / 1000.0;
    let mut unit = 0;
    while v >= 1000.0 && unit + 1 < UNITS.len() {
        v /= 1000.0;
        unit += 1;
    }
    if v < 10.0 {
        format!("{v:.1} {}", UNITS[unit])
    } else {
        format!("{v:.0} {}", UNITS[unit])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_little_room_is_refused_naming_free_and_needed_space() {
        let e = judge_room(Path::new("/data/shots"), 1_500_000, 1_000_000).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("/data/shots"), "{text}");
        assert!(text.contains("1.5 MB free"), "{text}");
        assert!(text.contains("3.0 MB needed"), "{text}");
        assert!(text.contains("1.0 MB"), "{text}");
        let ok = judge_room(Path::new("/d"), 3_000_000, 1_000_000).unwrap();
        assert_eq!(ok.needed_bytes, 3_000_000);
    }

    #[test]
    fn the_estimate_grows_with_channels_rates_and_duration() {
        let m = SizeModel::MEASURED;
        let load = RecordLoad {
            groups: vec![(1000.0, 10)],
            can_frames_per_s: 3000.0,
            other_per_s: 1.0,
            duration_s: 10.0,
            fixed_bytes: 50_000,
        };
        let base = m.estimate_bytes(&load);
        let longer = m.estimate_bytes(&RecordLoad {
            duration_s: 20.0,
            ..load.clone()
        });
        let wider = m.estimate_bytes(&RecordLoad {
            groups: vec![(1000.0, 20)],
            ..load.clone()
        });
        assert!(longer > base && wider > base, "{base} {longer} {wider}");
        assert!(base > 50_000);
    }

    /// The calibration: the load of the demo record the constants were measured on (its
    /// topics' message rates and widths over its 4.417 s) gives its size within 10 %.
    #[test]
    fn the_demo_records_load_gives_its_measured_size() {
        let d = 4.417;
        let rows = [
            (36638.0, 3),
            (18320.0, 4),
            (4414.0, 2),
            (1259.0, 3),
            (1090.0, 1),
            (4209.0, 3),
            (805.0, 9),
            (306.0, 9),
        ];
        let load = RecordLoad {
            groups: rows.iter().map(|(n, k)| (n / d, *k)).collect(),
            can_frames_per_s: 15728.0 / d,
            other_per_s: 19.0 / d,
            duration_s: d,
            fixed_bytes: 51_183,
        };
        let measured = 4_590_695.0;
        let est = SizeModel::MEASURED.estimate_bytes(&load) as f64;
        assert!((est / measured - 1.0).abs() < 0.10, "{est} vs {measured}");
    }

    #[test]
    fn bytes_read_with_their_unit() {
        assert_eq!(human_bytes(12), "12 B");
        assert_eq!(human_bytes(1_500_000), "1.5 MB");
        assert_eq!(human_bytes(340_000), "340 kB");
        assert_eq!(human_bytes(78_000_000_000), "78 GB");
    }
}
