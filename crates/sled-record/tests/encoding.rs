//! The two message encodings: records written in JSON (before the protobuf blocks) still read
//! whole, a record written either way reads back the same, and the Python `mcap` package with
//! `mcap-protobuf-support` (the decoder of Foxglove's ecosystem) decodes the protobuf blocks
//! and frames, with the schemas in the file, to exactly the values written.
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::*;

const MS: u64 = 1_000_000;
use sled_record::*;

/// The fixture's content, as `tests/fixtures/json-v1.mcap` was written (by the JSON-only
/// recorder of 2026-12-20, before the protobuf encoding): row `k` at `k` ms.
fn row(k: u64) -> [f64; 3] {
    let v = if k == 7 {
        f64::NAN
    } else {
        k as f64 * 0.5 - 3.25
    };
    [v, -1.0e-300 * k as f64, 1.0 / 3.0 + k as f64]
}

fn frame(k: u64) -> CanFrame {
    let t = ORIGIN_NS + k * MS;
    let data: Vec<u8> = (0..if k.is_multiple_of(2) { 8 } else { 64 })
        .map(|i| (i as u64 * 7 + k) as u8)
        .collect();
    let flags = if k.is_multiple_of(2) {
        FrameFlags::empty()
    } else {
        FrameFlags::FD | FrameFlags::BRS
    };
    CanFrame::new(0x100 + k as u32, flags, &data, t + 400)
}

/// Writes the fixture's content again, in `encoding`.
fn write_like_fixture(dir: &Path, encoding: Encoding) -> PathBuf {
    let spec = RecordSpec {
        test_id: format!("again-{encoding:?}"),
        ..spec("x")
    };
    let options = RecordOptions {
        encoding,
        ..fast_options()
    };
    let mut rec = Recorder::create(dir, &spec, options).unwrap();
    let g = rec
        .add_group(
            SignalKind::Measured,
            "sled",
            &[
                Signal::new("sled_accel", "m/s^2"),
                Signal::new("sled_velocity", "m/s"),
                Signal::new("sled_position", "m"),
            ],
        )
        .unwrap();
    let s = rec
        .add_signal(SignalKind::Measured, Signal::new("belt_load", "lbf"))
        .unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    let mut p = rec.producer("host").unwrap();
    for k in 0..50u64 {
        let t = ORIGIN_NS + k * MS;
        p.push_row(g, t, &row(k)).unwrap();
        p.push_sample(s, t, 10.0 * k as f64 + 0.5).unwrap();
        p.push_frame(bus, t + 500, &frame(k)).unwrap();
    }
    rec.finish(Outcome::Completed).unwrap().path
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/json-v1.mcap")
}

/// A channel's name, times and values (as bits, so NaN compares).
type Channel = (String, Vec<f64>, Vec<u64>);

/// Series and frames, with NaN made comparable (its bits).
fn content(r: &Record) -> (Vec<Channel>, Vec<FrameRecord>) {
    let mut series = Vec::new();
    for name in ["sled_accel", "sled_velocity", "sled_position", "belt_load"] {
        let s = r.series(name).unwrap();
        series.push((
            name.to_string(),
            s.time_s,
            s.values.iter().map(|v| v.to_bits()).collect(),
        ));
    }
    (series, r.can_frames(None))
}

#[test]
fn a_record_written_in_json_before_the_binary_encoding_still_reads_whole() {
    let r = Record::open(fixture()).unwrap();
    assert_eq!(r.ending(), &Ending::Completed);
    assert!(r.integrity().is_whole(), "{:?}", r.integrity());
    assert_eq!(r.spec().test_id, "json-v1");
    assert_eq!(r.topic("/measured/sled").unwrap().messages, 50);
    assert_eq!(r.find_signal("sled_accel").unwrap().messages, 50);
    let sa = r.series("sled_accel").unwrap();
    let sp = r.series("sled_position").unwrap();
    for k in 0..50u64 {
        assert_eq!(sa.time_s[k as usize], (k * MS) as f64 / 1e9);
        let want = row(k);
        assert_eq!(sa.values[k as usize].to_bits(), want[0].to_bits(), "{k}");
        assert_eq!(sp.values[k as usize], want[2]);
    }
    let frames = r.can_frames(Some("can0"));
    assert_eq!(frames.len(), 50);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.frame, frame(k as u64));
        assert_eq!(f.log_time_ns, ORIGIN_NS + k as u64 * MS + 500);
    }
    assert_eq!(
        r.events().last().map(|e| e.text.as_str()),
        Some("test completed")
    );
}

#[test]
fn the_same_data_reads_back_the_same_in_either_encoding_and_as_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let old = content(&Record::open(fixture()).unwrap());
    let json = Record::open(write_like_fixture(dir.path(), Encoding::Json)).unwrap();
    let binary = Record::open(write_like_fixture(dir.path(), Encoding::Protobuf)).unwrap();
    assert_eq!(content(&json), old);
    assert_eq!(content(&binary), old);
    // Rows 1 ms apart: one row a message in both (Foxglove plots each at its own time).
    assert_eq!(binary.topic("/measured/sled").unwrap().messages, 50);
    let enc = |r: &Record, topic: &str| r.topic(topic).unwrap().schema.clone();
    assert_eq!(enc(&binary, "/measured/sled"), "sledctl.measured.sled");
    assert_eq!(enc(&binary, "/can/can0"), "sledctl.CanFrame");
    assert_python_agrees(&[json.path(), binary.path()]);
}

#[test]
fn a_group_signal_may_not_take_the_name_of_a_block_time() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("reserved"), fast_options()).unwrap();
    let e = rec
        .add_group(
            SignalKind::Measured,
            "g",
            &[Signal::new("a", "g"), Signal::new("block_dt_ns", "ns")],
        )
        .unwrap_err();
    assert!(e.to_string().contains("block_dt_ns"), "{e}");
    assert!(e.to_string().contains("reserved"), "{e}");
    // Nothing was registered: the group's other name is still free.
    rec.add_group(SignalKind::Measured, "g", &[Signal::new("a", "g")])
        .unwrap();
    rec.finish(Outcome::Completed).unwrap();
}

const PY_DECODE: &str = r#"
import sys, json
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
signals, frames = {}, {}
with open(sys.argv[1], "rb") as f:
    r = make_reader(f, decoder_factories=[DecoderFactory()])
    binary = [c.topic for c in r.get_summary().channels.values() if c.message_encoding == "protobuf"]
    for schema, channel, message, m in r.iter_decoded_messages(topics=binary, log_time_order=True):
        if schema.name == "sledctl.CanFrame":
            frames.setdefault(channel.topic, []).append(
                [message.log_time, m.bus_time_ns, m.id, m.fd, m.brs, m.tx, m.data.hex()])
            continue
        assert m.block_t0_ns == message.log_time
        t, times = m.block_t0_ns, []
        for dt in m.block_dt_ns:
            t += dt
            times.append(t)
        for fd in m.DESCRIPTOR.fields:
            if fd.name.startswith("block_"):
                continue
            s = signals.setdefault(channel.topic + "." + fd.name, {"t": [], "v": []})
            values = list(getattr(m, fd.name))
            assert len(values) == len(times), (fd.name, len(values), len(times))
            s["t"].extend(times)
            s["v"].extend(values)
print(json.dumps({"signals": signals, "frames": frames}))
"#;

#[derive(serde::Deserialize)]
struct PySeries {
    t: Vec<u64>,
    v: Vec<f64>,
}

/// log time, bus time, id, fd, brs, tx, data as hex.
type PyFrame = (u64, u64, u32, bool, bool, bool, String);

#[derive(serde::Deserialize)]
struct PyDecoded {
    signals: BTreeMap<String, PySeries>,
    frames: BTreeMap<String, Vec<PyFrame>>,
}

#[test]
fn python_decodes_the_protobuf_blocks_and_frames_to_the_values_written() {
    // 4 groups of 16 channels at 20 kHz for 30 ms, and their FD frames, as a crash DAQ.
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("pb"), fast_options()).unwrap();
    let groups: Vec<SignalGroup> = (0..4)
        .map(|g| {
            let signals: Vec<Signal> = (0..16)
                .map(|k| Signal::new(format!("ch{:03}", g * 16 + k), "g"))
                .collect();
            rec.add_group(SignalKind::Measured, &format!("daq{g}"), &signals)
                .unwrap()
        })
        .collect();
    let bus = rec.add_can_bus("daq").unwrap();
    let mut p = rec
        .producer_with("rx", 1 << 16, Backpressure::Wait)
        .unwrap();
    let value =
        |n: u64, c: usize| ((n * 7919 + c as u64 * 104_729) % 65_536) as f64 * 0.0123 - 400.0;
    let mut frames = Vec::new();
    for n in 0..600u64 {
        let t = ORIGIN_NS + n * 50_000;
        for (g, group) in groups.iter().enumerate() {
            let row: Vec<f64> = (0..16).map(|k| value(n, g * 16 + k)).collect();
            p.push_row(*group, t, &row).unwrap();
        }
        if n % 2 == 1 {
            let data: Vec<u8> = (0..64).map(|i| (i as u64 ^ n) as u8).collect();
            let f = CanFrame::new(0x400, FrameFlags::FD | FrameFlags::BRS, &data, t + 5_000);
            p.push_frame(bus, t + 6_000, &f).unwrap();
            frames.push(f);
        }
    }
    let done = rec.finish(Outcome::Completed).unwrap();
    assert_eq!(done.lost_messages, 0);
    // Blocks of 0.5 ms: 10 rows a message, 60 messages a group.
    let r = Record::open(&done.path).unwrap();
    assert_eq!(r.topic("/measured/daq0").unwrap().messages, 60);
    assert_eq!(r.find_signal("ch000").unwrap().messages, 600);

    let out = sled_testkit::run_python(PY_DECODE, &[done.path.to_str().unwrap()]);
    let py: PyDecoded = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(py.signals.len(), 64);
    for (g, _) in groups.iter().enumerate() {
        for k in 0..16 {
            let c = g * 16 + k;
            let s = &py.signals[&format!("/measured/daq{g}.ch{c:03}")];
            let ours = r.series(&format!("ch{c:03}")).unwrap();
            assert_eq!(s.v.len(), 600);
            for n in 0..600u64 {
                assert_eq!(s.t[n as usize], ORIGIN_NS + n * 50_000);
                assert_eq!(s.v[n as usize], value(n, c), "ch{c:03} sample {n}");
                assert_eq!(ours.values[n as usize], value(n, c));
            }
        }
    }
    let pf = &py.frames["/can/daq"];
    assert_eq!(pf.len(), frames.len());
    for (got, f) in pf.iter().zip(&frames) {
        assert_eq!(got.0, f.bus_time_ns + 1_000);
        assert_eq!(
            (got.1, got.2, got.3, got.4, got.5),
            (f.bus_time_ns, 0x400, true, true, false)
        );
        let hex: String = f.payload().iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(got.6, hex);
    }
}

#[test]
fn a_256_channel_20_khz_daq_with_its_frames_records_every_sample() {
    // The crash DAQ of issue 14 at full rate for 100 ms of log time (not paced: the producer
    // waits for room, so the test is about what the file holds, not about speed): 16 groups
    // of 16 channels and one CAN FD bus per group, each frame two sample times of 16 counts.
    const GROUPS: usize = 16;
    const RATE_HZ: u64 = 20_000;
    const SAMPLES: u64 = 2_000;
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("daq256"), fast_options()).unwrap();
    let mut groups = Vec::new();
    let mut buses = Vec::new();
    for g in 0..GROUPS {
        let signals: Vec<Signal> = (0..16)
            .map(|k| Signal::new(format!("ch{:03}", g * 16 + k), "g"))
            .collect();
        groups.push(
            rec.add_group(SignalKind::Measured, &format!("daq{g:02}"), &signals)
                .unwrap(),
        );
        buses.push(rec.add_can_bus(&format!("daq{g:02}")).unwrap());
    }
    let mut p = rec
        .producer_with("rx", 1 << 12, Backpressure::Wait)
        .unwrap();
    let count = |n: u64, c: usize| ((n * 31 + c as u64 * 977) % 4096) as i16 - 2048;
    let scale = |c: usize| 0.001 + 0.000_37 * c as f64;
    let dt_ns = 1_000_000_000 / RATE_HZ;
    let mut data = [[0u8; 64]; GROUPS];
    for n in 0..SAMPLES {
        let t = ORIGIN_NS + n * dt_ns;
        for g in 0..GROUPS {
            let row: Vec<f64> = (0..16)
                .map(|k| f64::from(count(n, g * 16 + k)) * scale(g * 16 + k))
                .collect();
            p.push_row(groups[g], t, &row).unwrap();
            let half = (n % 2) as usize * 32;
            for k in 0..16 {
                data[g][half + 2 * k..half + 2 * k + 2]
                    .copy_from_slice(&count(n, g * 16 + k).to_le_bytes());
            }
            if n % 2 == 1 {
                let f = CanFrame::new(0x400 + g as u32, FrameFlags::FD, &data[g], t + 5_000);
                p.push_frame(buses[g], t + 5_000, &f).unwrap();
            }
        }
    }
    let done = rec.finish(Outcome::Completed).unwrap();
    assert_eq!(done.lost_messages, 0);
    let r = Record::open(&done.path).unwrap();
    assert!(r.integrity().is_whole(), "{:?}", r.integrity());
    assert_eq!(r.signals().len(), 256);
    for g in 0..GROUPS {
        let series = r.group_series(&format!("/measured/daq{g:02}")).unwrap();
        for (k, s) in series.iter().enumerate() {
            let c = g * 16 + k;
            assert_eq!(s.values.len() as u64, SAMPLES, "ch{c:03}");
            for n in 0..SAMPLES {
                assert_eq!(s.time_s[n as usize], (n * dt_ns) as f64 / 1e9);
                assert_eq!(s.values[n as usize], f64::from(count(n, c)) * scale(c));
            }
        }
        // The frames carry the same counts.
        let frames = r.can_frames(Some(&format!("daq{g:02}")));
        assert_eq!(frames.len() as u64, SAMPLES / 2);
        for (j, f) in frames.iter().enumerate() {
            let n = 2 * j as u64;
            let got = i16::from_le_bytes([f.frame.data[2], f.frame.data[3]]);
            assert_eq!(got, count(n, g * 16 + 1));
        }
    }
    assert_python_agrees(&[&done.path]);
}
