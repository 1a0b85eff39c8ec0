//! Damaged records, shot-shaped: a damaged attachment, chunk, length field, footer or summary
//! costs only what it damaged, and the reader says the file is damaged and about how much is
//! lost. Every corruption is at a fixed place, found by walking the record's framing.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use common::*;
use sled_record::*;

/// A record shaped like a demo shot: three signal groups at 1 kHz (11 channels), a CAN bus at
/// 2 kHz, state transitions and events, three attachments and metadata, over 4 s of log time
/// in chunks of 100 ms (about 40 chunks).
fn shot_like(dir: &Path) -> PathBuf {
    let options = RecordOptions {
        flush_interval: Duration::from_millis(100),
        // Chunks close by log time only, however slow the machine.
        ..fast_options()
    };
    let mut rec = Recorder::create(dir, &spec("shot"), options).unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    let sled = rec
        .add_group(
            SignalKind::Measured,
            "sled",
            &[
                Signal::new("sled_accel", "g"),
                Signal::new("sled_velocity", "m/s"),
                Signal::new("belt_load", "lbf"),
                Signal::new("pressure", "bar"),
            ],
        )
        .unwrap();
    let dummy = rec
        .add_group(
            SignalKind::Measured,
            "dummy",
            &[
                Signal::new("head_ax", "g"),
                Signal::new("head_ay", "g"),
                Signal::new("head_az", "g"),
                Signal::new("chest_ax", "g"),
            ],
        )
        .unwrap();
    let target = rec
        .add_group(
            SignalKind::Command,
            "sled",
            &[
                Signal::new("accel_target", "g"),
                Signal::new("valve", "%"),
                Signal::new("corridor", "g"),
            ],
        )
        .unwrap();
    for (name, body) in [
        ("rig.toml", "name = \"mock\"\n".repeat(40)),
        ("test.toml", "pulse = \"fig17:3\"\n".repeat(40)),
        ("sled.dbc", "BO_ 512 HOST_Arm: 8 HOST\n".repeat(200)),
    ] {
        rec.attach(name, "text/plain", body.into_bytes()).unwrap();
    }
    let mut p = rec.producer("daq").unwrap();
    for k in 0..4000u64 {
        let t = ORIGIN_NS + k * 1_000_000;
        let x = k as f64 * 1e-3;
        p.push_row(sled, t, &[x.sin() * 20.0, x * 3.0, 1000.0 + x, 80.0 - x])
            .unwrap();
        p.push_row(dummy, t, &[x.cos(), -x.cos(), x.sin(), 2.0 * x.sin()])
            .unwrap();
        p.push_row(target, t, &[x.sin() * 20.0, 50.0, 22.0])
            .unwrap();
        for half in 0..2u64 {
            p.push_frame(
                bus,
                t + half * 500_000,
                &CanFrame::new(0x200, FrameFlags::FD, &[k as u8; 16], t),
            )
            .unwrap();
        }
        if k.is_multiple_of(500) {
            p.push_state(t, "Armed", "Firing").unwrap();
            p.push_event(t, Level::Info, "host", "a step").unwrap();
        }
    }
    rec.finish(Outcome::Completed).unwrap().path
}

/// The pristine record's bytes and what our reader finds in it.
fn pristine() -> &'static (Vec<u8>, u64, usize) {
    static P: OnceLock<(Vec<u8>, u64, usize)> = OnceLock::new();
    P.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = shot_like(dir.path());
        let r = Record::open(&path).unwrap();
        assert_eq!(r.integrity().state, FileState::Complete);
        assert!(r.integrity().chunks >= 30, "{:?}", r.integrity());
        (
            std::fs::read(&path).unwrap(),
            r.integrity().messages,
            r.integrity().chunks,
        )
    })
}

/// The records of the file: (offset, opcode, body length).
fn records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        out.push((pos, bytes[pos], len));
        if bytes[pos] == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

fn of(bytes: &[u8], opcode: u8) -> Vec<(usize, usize)> {
    records(bytes)
        .into_iter()
        .filter(|r| r.1 == opcode)
        .map(|r| (r.0, r.2))
        .collect()
}

/// Flips `n` bytes from `at` (xor 0xa5: every byte changes).
fn flip(bytes: &mut [u8], at: usize, n: usize) {
    for b in &mut bytes[at..at + n] {
        *b ^= 0xa5;
    }
}

fn read(bytes: Vec<u8>) -> Record {
    Record::from_bytes("damaged.mcap", bytes).unwrap()
}

const CHUNK: u8 = 0x06;
const ATTACHMENT: u8 = 0x09;
const FOOTER: u8 = 0x02;
const CHUNK_INDEX: u8 = 0x08;

/// At least 95 % of the messages, and the file said to be damaged, with an estimate of the
/// loss that is exact here (the summary's statistics, or the damaged chunks' indexes).
fn assert_salvaged(r: &Record, what: &str) {
    let (_, total, _) = pristine();
    let i = r.integrity();
    assert_eq!(i.state, FileState::Damaged, "{what}: {}", i.describe());
    assert!(
        i.messages * 100 >= total * 95,
        "{what}: recovered {} of {total}: {}",
        i.messages,
        i.describe()
    );
    assert_eq!(
        i.messages + i.lost_messages_estimate,
        *total,
        "{what}: {}",
        i.describe()
    );
    assert!(
        i.describe().starts_with("damaged: "),
        "{what}: {}",
        i.describe()
    );
    assert_eq!(r.ending(), &Ending::Completed, "{what}");
}

#[test]
fn a_damaged_attachment_costs_only_itself() {
    let (bytes, total, chunks) = pristine();
    let mut b = bytes.clone();
    let (at, len) = of(&b, ATTACHMENT)[0];
    flip(&mut b, at + 9 + len / 2, 16);
    let r = read(b);
    assert_salvaged(&r, "attachment");
    assert_eq!(r.integrity().messages, *total);
    assert_eq!(r.integrity().chunks, *chunks);
    assert_eq!(r.integrity().damaged_chunks, 0);
    assert_eq!(r.integrity().damaged_records, 1);
    assert_eq!(r.attachments().len(), 2);
    assert!(r.attachment("rig.toml").is_none());
    assert!(
        r.integrity().describe().starts_with("damaged: 0 of"),
        "{}",
        r.integrity().describe()
    );
    assert!(
        r.integrity()
            .problem
            .as_ref()
            .unwrap()
            .contains("an attachment")
    );
}

#[test]
fn one_damaged_chunk_costs_only_its_messages() {
    let (bytes, _, chunks) = pristine();
    let mut b = bytes.clone();
    let list = of(&b, CHUNK);
    let (at, len) = list[list.len() / 2];
    flip(&mut b, at + 9 + len - 40, 16);
    let r = read(b);
    assert_salvaged(&r, "one chunk");
    let i = r.integrity();
    assert_eq!((i.damaged_chunks, i.total_chunks), (1, *chunks));
    assert!(
        i.describe()
            .starts_with(&format!("damaged: 1 of {chunks} chunks unreadable, about ")),
        "{}",
        i.describe()
    );
}

#[test]
fn eight_damaged_chunks_are_counted_and_said() {
    let (bytes, total, chunks) = pristine();
    let mut b = bytes.clone();
    for (at, len) in of(&b, CHUNK).into_iter().skip(2).step_by(4).take(8) {
        flip(&mut b, at + 9 + len / 2, 16);
    }
    let r = read(b);
    let i = r.integrity();
    assert_eq!(i.state, FileState::Damaged);
    assert_eq!((i.damaged_chunks, i.total_chunks), (8, *chunks));
    assert_eq!(i.chunks, chunks - 8);
    assert_eq!(i.messages + i.lost_messages_estimate, *total);
    assert!(
        i.describe().starts_with(&format!(
            "damaged: 8 of {chunks} chunks unreadable, about {} messages lost",
            i.lost_messages_estimate
        )),
        "{}",
        i.describe()
    );
}

#[test]
fn a_damaged_length_field_is_resynchronised_through_the_chunk_index() {
    let (bytes, _, chunks) = pristine();
    let list = of(bytes, CHUNK);
    let (at, len) = list[list.len() / 3];
    // (what, the damaged length, chunks lost): a length 5 bytes too long leaves the chunk's
    // own data whole (its header says how much is compressed data, and the CRC matches).
    for (what, bad, lost) in [
        ("a length past the end", u64::MAX / 3, 1),
        ("a length too short", (len - 100) as u64, 1),
        ("a length too long", (len + 5) as u64, 0),
    ] {
        let mut b = bytes.clone();
        b[at + 1..at + 9].copy_from_slice(&bad.to_le_bytes());
        let r = read(b);
        assert_salvaged(&r, what);
        assert_eq!(r.integrity().chunks, chunks - lost, "{what}");
        assert_eq!(r.integrity().damaged_chunks, lost, "{what}");
    }
    // The length of an attachment.
    let mut b = bytes.clone();
    let (at, _) = of(&b, ATTACHMENT)[1];
    b[at + 1..at + 9].copy_from_slice(&(u64::MAX / 5).to_le_bytes());
    let r = read(b);
    assert_salvaged(&r, "an attachment's length");
    assert_eq!(r.attachments().len(), 2);
}

#[test]
fn without_a_summary_a_damaged_length_is_resynchronised_by_scanning() {
    let (bytes, total, _) = pristine();
    let list = of(bytes, CHUNK);
    let (at, _) = list[list.len() / 2];
    // The summary is damaged too (its first chunk index), so the reader cannot use it.
    let (ci, _) = of(bytes, CHUNK_INDEX)[0];
    let mut b = bytes.clone();
    b[at + 1..at + 9].copy_from_slice(&(u64::MAX / 3).to_le_bytes());
    b[ci + 1..ci + 9].copy_from_slice(&(u64::MAX / 7).to_le_bytes());
    let r = read(b);
    let i = r.integrity();
    assert_eq!(i.state, FileState::Damaged, "{}", i.describe());
    assert!(i.messages * 100 >= total * 95, "{}", i.describe());
    assert_eq!(i.damaged_chunks, 1, "{}", i.describe());
    // Estimated from the damaged chunk's message indexes, which follow it intact.
    assert_eq!(
        i.messages + i.lost_messages_estimate,
        *total,
        "{}",
        i.describe()
    );

    // A file cut short (no summary, no footer) with a damaged length in its middle: truncated,
    // and everything around the damage is read.
    let mut b = bytes.clone();
    let (last_at, _) = *list.last().unwrap();
    b.truncate(last_at + 30);
    b[at + 1..at + 9].copy_from_slice(&(u64::MAX / 3).to_le_bytes());
    let r = read(b);
    let i = r.integrity();
    assert_eq!(i.state, FileState::Truncated, "{}", i.describe());
    assert_eq!(r.ending(), &Ending::Truncated);
    assert_eq!(i.damaged_chunks, 1, "{}", i.describe());
    assert!(i.messages * 100 >= total * 90, "{}", i.describe());
    assert!(
        i.describe().contains("1 damaged chunks skipped"),
        "{}",
        i.describe()
    );
}

#[test]
fn a_damaged_footer_or_summary_costs_no_message() {
    let (bytes, total, chunks) = pristine();
    let (footer, _) = of(bytes, FOOTER)[0];
    let (ci, _) = of(bytes, CHUNK_INDEX)[3];
    type Damage = Box<dyn Fn(&mut Vec<u8>)>;
    let cases: [(&str, Damage); 4] = [
        (
            "the footer's summary offset",
            Box::new(move |b| flip(b, footer + 9, 4)),
        ),
        (
            "the footer's opcode and length",
            Box::new(move |b| flip(b, footer, 9)),
        ),
        (
            "a chunk index's length",
            Box::new(move |b| flip(b, ci + 1, 8)),
        ),
        (
            "a chunk index's body",
            Box::new(move |b| flip(b, ci + 9 + 16, 8)),
        ),
    ];
    for (what, damage) in cases {
        let mut b = bytes.clone();
        damage(&mut b);
        let r = read(b);
        let i = r.integrity();
        assert_eq!(i.state, FileState::Damaged, "{what}: {}", i.describe());
        assert_eq!(i.messages, *total, "{what}: {}", i.describe());
        assert_eq!(i.chunks, *chunks, "{what}");
        assert_eq!(r.ending(), &Ending::Completed, "{what}: {}", i.describe());
        assert_eq!(r.attachments().len(), 3, "{what}");
    }
}

#[test]
fn a_damaged_record_lists_as_closed_with_its_outcome() {
    let (bytes, _, _) = pristine();
    let dir = tempfile::tempdir().unwrap();
    let mut b = bytes.clone();
    let list = of(&b, CHUNK);
    let (at, _) = list[list.len() / 2];
    b[at + 1..at + 9].copy_from_slice(&(u64::MAX / 3).to_le_bytes());
    let path = dir.path().join("shot.mcap");
    std::fs::write(&path, b).unwrap();
    let l = peek(&path).unwrap();
    assert_eq!(l.ending, Ending::Completed);
    assert_eq!(l.test_id, "shot");
}

#[test]
fn a_pristine_shot_is_complete_and_python_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let path = shot_like(dir.path());
    let r = Record::open(&path).unwrap();
    let i = r.integrity();
    assert_eq!(i.state, FileState::Complete);
    assert_eq!(
        (
            i.damaged_chunks,
            i.damaged_records,
            i.lost_messages_estimate
        ),
        (0, 0, 0)
    );
    assert_eq!(i.total_chunks, i.chunks);
    assert!(i.describe().starts_with("complete: "));
    assert_python_agrees(&[&path]);
}
