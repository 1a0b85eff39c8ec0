//! A full disk loses no shot: the writer keeps the record in memory once its file fails and
//! writes it whole to the fallback directory; the space is reserved before the shot; too little
//! room is refused naming free and needed space. The disk is simulated by a sink that fails
//! after N bytes; a real 2 MB tmpfs is used too when the test runs as root.
#![allow(clippy::unwrap_used)]

mod common;

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;
use sled_record::*;

/// A file that takes `left` more bytes, then fails as a full disk does (ENOSPC).
struct FailAfter {
    inner: File,
    left: u64,
}

impl Write for FailAfter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.left == 0 {
            return Err(std::io::Error::from_raw_os_error(28));
        }
        let n = buf.len().min(self.left as usize);
        let n = self.inner.write(&buf[..n])?;
        self.left -= n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

const ROWS: u64 = 6000;

/// Writes 6 s of a 1 kHz group of four channels and a CAN bus; returns the recorder's
/// status after the data were flushed, and what finish said.
fn record(
    dir: &Path,
    options: RecordOptions,
    fail_after: Option<u64>,
) -> (Status, sled_record::Result<FinishedRecord>) {
    let mut rec = match fail_after {
        Some(n) => Recorder::create_with_sink(dir, &spec("full"), options, move |f| {
            Box::new(FailAfter { inner: f, left: n })
        })
        .unwrap(),
        None => Recorder::create(dir, &spec("full"), options).unwrap(),
    };
    let g = rec
        .add_group(
            SignalKind::Measured,
            "sled",
            &[
                Signal::new("a", "g"),
                Signal::new("b", "g"),
                Signal::new("c", "lbf"),
                Signal::new("d", "m/s"),
            ],
        )
        .unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    rec.attach("rig.toml", "text/plain", b"x = 1\n".repeat(100))
        .unwrap();
    let mut p = rec
        .producer_with("daq", 1 << 15, Backpressure::Wait)
        .unwrap();
    for k in 0..ROWS {
        let t = ORIGIN_NS + k * 1_000_000;
        let x = k as f64 * 1e-3;
        p.push_row(g, t, &[x.sin(), x.cos(), 1000.0 * x, x * x])
            .unwrap();
        p.push_frame(
            bus,
            t,
            &CanFrame::new(0x123, FrameFlags::FD, &[k as u8; 16], t),
        )
        .unwrap();
    }
    rec.flush().unwrap();
    let status = rec.status();
    (status, rec.finish(Outcome::Completed))
}

fn pushed() -> u64 {
    // Rows and frames, plus the outcome message and its log line.
    2 * ROWS + 2
}

#[test]
fn a_disk_that_fills_mid_shot_loses_nothing_the_record_goes_to_the_fallback() {
    let dir = tempfile::tempdir().unwrap();
    let fallback = tempfile::tempdir().unwrap();
    let options = RecordOptions {
        fallback_dir: Some(fallback.path().join("state")),
        ..fast_options()
    };
    let (status, finished) = record(dir.path(), options, Some(60_000));
    let why = status
        .in_memory
        .expect("the status says the record is in memory");
    assert!(why.contains("No space left on device"), "{why}");
    assert!(
        why.contains(&fallback.path().join("state").display().to_string()),
        "{why}"
    );
    assert!(status.failed.is_none(), "{:?}", status.failed);
    let finished = finished.unwrap();
    assert_eq!(
        finished.path,
        fallback.path().join("state").join("full.mcap")
    );
    assert!(finished.fallback.unwrap().contains("No space left"));
    // The cut copy on the full disk is gone; the whole record is in the fallback directory.
    assert!(!dir.path().join("full.mcap.partial").exists());
    assert!(!dir.path().join("full.mcap").exists());
    let r = Record::open(&finished.path).unwrap();
    assert_eq!(
        r.integrity().state,
        FileState::Complete,
        "{}",
        r.integrity().describe()
    );
    assert_eq!(r.integrity().messages, pushed());
    assert_eq!(r.ending(), &Ending::Completed);
    assert_eq!(r.attachments().len(), 1);
    assert_python_agrees(&[&finished.path]);
}

#[test]
fn without_a_fallback_directory_the_failure_names_both_and_the_partial_file_stays() {
    let dir = tempfile::tempdir().unwrap();
    let (status, finished) = record(dir.path(), fast_options(), Some(60_000));
    assert!(
        status
            .in_memory
            .unwrap()
            .contains("no fallback directory is set"),
    );
    let e = finished.unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, RecordError::Fallback { .. }), "{text}");
    assert!(text.contains("No space left on device"), "{text}");
    assert!(text.contains("no fallback directory is set"), "{text}");
    // Said once: the error's text holds each cause once and it has no source to print again.
    assert_eq!(text.matches("No space left on device").count(), 1, "{text}");
    assert!(std::error::Error::source(&e).is_none());
    let partial = dir.path().join("full.mcap.partial");
    let r = Record::open(&partial).unwrap();
    assert_eq!(r.integrity().state, FileState::Truncated);
    assert_eq!(std::fs::metadata(&partial).unwrap().len(), 60_000);
}

#[test]
fn the_reservation_is_given_back_at_close() {
    let dir = tempfile::tempdir().unwrap();
    let options = RecordOptions {
        reserve_bytes: 8 << 20,
        ..fast_options()
    };
    let (_, finished) = record(dir.path(), options, None);
    let finished = finished.unwrap();
    let meta = std::fs::metadata(&finished.path).unwrap();
    assert_eq!(meta.len(), finished.bytes);
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        // Allocated blocks (512 B each) cover the data, not the 8 MiB reserved.
        assert!(meta.blocks() * 512 < (4 << 20), "{} blocks", meta.blocks());
    }
    assert!(Record::open(&finished.path).unwrap().integrity().is_whole());
}

/// A 2 MB tmpfs, mounted for the test (root only), unmounted when dropped.
struct SmallFs(PathBuf);

impl SmallFs {
    fn mount() -> Result<SmallFs, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc_geteuid() } != 0 {
            return Err("not root: cannot mount a small tmpfs".into());
        }
        let dir = tempfile::tempdir().unwrap().keep();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs"])
            .arg(&dir)
            .status()
            .map_err(|e| format!("mount: {e}"))?;
        if !ok.success() {
            return Err(format!("mount -t tmpfs failed: {ok}"));
        }
        Ok(SmallFs(dir))
    }
}

impl Drop for SmallFs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

unsafe extern "C" {
    #[link_name = "geteuid"]
    fn libc_geteuid() -> u32;
}

#[test]
fn on_a_real_small_filesystem_room_is_checked_reserved_and_a_full_disk_falls_back() {
    let fs = match SmallFs::mount() {
        Ok(fs) => fs,
        Err(why) => {
            eprintln!("skipped: {why}");
            return;
        }
    };
    // 2 MB free: a 1 MB record needs 3 MB, refused naming both.
    let e = space::check_room(&fs.0.join("shots"), 1_000_000).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("not enough free space"), "{text}");
    assert!(
        text.contains("2.1 MB free") || text.contains("2.0 MB free"),
        "{text}"
    );
    assert!(text.contains("3.0 MB needed"), "{text}");
    assert!(space::check_room(&fs.0, 500_000).is_ok());
    // A reservation beyond the file system is refused when the record is created.
    let options = RecordOptions {
        reserve_bytes: 4 << 20,
        ..fast_options()
    };
    let e = Recorder::create(&fs.0, &spec("big"), options).unwrap_err();
    assert!(e.to_string().contains("reserving"), "{e}");
    assert!(!fs.0.join("big.mcap.partial").exists());
    // Something else fills the disk mid-shot: the record goes to the fallback, whole.
    std::fs::write(fs.0.join("filler"), vec![0u8; 1_900_000]).unwrap();
    let fallback = tempfile::tempdir().unwrap();
    let options = RecordOptions {
        fallback_dir: Some(fallback.path().to_path_buf()),
        ..fast_options()
    };
    // Whether the disk is full already when the data are flushed or only
    // when the summary is written depends on how the writer cut its chunks
    // (by wall-clock age too), so the live status is not asserted here
    // (it failed CI once); the outcome is: the record went to the fallback.
    let (_status, finished) = record(&fs.0, options, None);
    let finished = finished.unwrap();
    assert!(finished.fallback.is_some(), "no fallback: {finished:?}");
    assert_eq!(finished.path, fallback.path().join("full.mcap"));
    let r = Record::open(&finished.path).unwrap();
    assert!(r.integrity().is_whole(), "{}", r.integrity().describe());
    assert_eq!(r.integrity().messages, pushed());
}
