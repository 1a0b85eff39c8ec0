//! The independent peer: Python `cantools` loads `rig-config/sled.dbc`
//! (strict), reads a candump log of frames our codec produced, and decodes
//! them signal for signal to the same values; it also re-encodes them to the
//! same bytes and reads the same message and signal properties from the DBC.
#![allow(clippy::unwrap_used)]

use std::fmt::Write as _;

use sled_protocol::candump::format_line;
use sled_protocol::msg::{self, Message};
use sled_protocol::{CanMessage, builtin};

const SCRIPT: &str = r#"
import json, math, sys
import cantools
from cantools.logreader import Parser

dbc_path, log_path, expected_path = sys.argv[1:4]
db = cantools.database.load_file(dbc_path, strict=True)
expected = json.load(open(expected_path))

# Message and signal properties, as cantools reads them from the DBC.
for em in expected["messages"]:
    m = db.get_message_by_frame_id(em["id"])
    assert m.name == em["name"], (m.name, em["name"])
    assert m.length == em["len"], (m.name, m.length)
    assert bool(m.is_fd) == em["fd"], (m.name, m.is_fd)
    assert m.cycle_time == em["cycle_time_ms"], (m.name, m.cycle_time, em["cycle_time_ms"])
    assert m.senders == [em["sender"]], (m.name, m.senders)
    brs = m.dbc.attributes["CANFD_BRS"].value if "CANFD_BRS" in m.dbc.attributes else 0
    assert bool(int(brs)) == em["brs"], (m.name, brs)
    assert len(m.signals) == len(em["signals"]), m.name
    for s, es in zip(m.signals, em["signals"]):
        assert s.name == es["name"], (m.name, s.name, es["name"])
        assert s.start == es["start"] and s.length == es["size"], s.name
        assert s.is_signed == es["signed"], s.name
        assert s.byte_order == "little_endian", s.name
        assert math.isclose(s.scale, es["factor"]) and math.isclose(s.offset, es["offset"]), s.name
        assert (s.minimum, s.maximum) == (es["min"], es["max"]) or (
            math.isclose(s.minimum, es["min"]) and math.isclose(s.maximum, es["max"])), (s.name, s.minimum, s.maximum, es["min"], es["max"])
        assert (s.unit or "") == es["unit"], (s.name, s.unit)
        assert sorted(s.receivers) == sorted(es["receivers"]), (s.name, s.receivers)
        choices = {int(k): str(v) for k, v in (s.choices or {}).items()}
        assert choices == {int(k): v for k, v in es["values"].items()}, (s.name, choices)

# Frames from our codec, through cantools' own candump log reader.
frames = []
with open(log_path) as f:
    for entry in Parser(f):
        frames.append(entry)
assert len(frames) == len(expected["frames"]), (len(frames), len(expected["frames"]))
nsig = 0
for fr, ef in zip(frames, expected["frames"]):
    assert fr.frame_id == ef["id"], (fr.frame_id, ef["id"])
    m = db.get_message_by_frame_id(fr.frame_id)
    assert bytes(fr.data).hex().upper() == ef["data"], (m.name, bytes(fr.data).hex(), ef["data"])
    decoded = m.decode(bytes(fr.data), decode_choices=False, scaling=True, allow_truncated=False)
    assert set(decoded) == set(ef["signals"]), (m.name, set(decoded) ^ set(ef["signals"]))
    for name, want in ef["signals"].items():
        got = float(decoded[name])
        assert math.isclose(got, want, rel_tol=1e-12, abs_tol=1e-9), (m.name, name, got, want)
        nsig += 1
    # cantools encodes the same values to the same bytes.
    again = m.encode(decoded, scaling=True, strict=True)
    again = again + bytes(len(fr.data) - len(again))
    assert again.hex().upper() == ef["data"], (m.name, again.hex(), ef["data"])
print(f"OK {len(frames)} frames {nsig} signals {len(expected['messages'])} messages")
"#;

fn json_num(v: f64) -> String {
    let s = format!("{v:?}");
    if s == "-0.0" { "0.0".into() } else { s }
}

#[test]
fn cantools_decodes_our_frames_signal_for_signal() {
    let db = builtin().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut log = String::new();
    let mut json = String::from("{\"messages\": [");
    for (i, m) in db.messages.iter().enumerate() {
        if i > 0 {
            json.push(',');
        }
        let _ = write!(
            json,
            "{{\"id\": {}, \"name\": \"{}\", \"len\": {}, \"fd\": {}, \"brs\": {}, \"cycle_time_ms\": {}, \"sender\": \"{}\", \"signals\": [",
            m.id,
            m.name,
            m.len,
            m.fd,
            m.brs,
            m.cycle_time_ms
                .map_or("null".to_string(), |c| c.to_string()),
            m.sender
        );
        for (j, s) in m.signals.iter().enumerate() {
            if j > 0 {
                json.push(',');
            }
            let values: Vec<String> = s
                .values
                .iter()
                .map(|(v, l)| format!("\"{v}\": \"{l}\""))
                .collect();
            let recv: Vec<String> = s.receivers.iter().map(|r| format!("\"{r}\"")).collect();
            let _ = write!(
                json,
                "{{\"name\": \"{}\", \"start\": {}, \"size\": {}, \"signed\": {}, \"factor\": {}, \"offset\": {}, \"min\": {}, \"max\": {}, \"unit\": \"{}\", \"receivers\": [{}], \"values\": {{{}}}}}",
                s.name,
                s.start_bit,
                s.size,
                if s.signed { "true" } else { "false" },
                json_num(s.factor),
                json_num(s.offset),
                s.min.map_or("null".into(), json_num),
                s.max.map_or("null".into(), json_num),
                s.unit,
                recv.join(", "),
                values.join(", ")
            );
        }
        json.push_str("]}");
    }
    json.push_str("], \"frames\": [");

    // Frames made by the typed codec: a few per message, values spread
    // over each signal's range (including the ends).
    let mut frames = Vec::new();
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    for m in &db.messages {
        for k in 0..6u64 {
            let mut data = vec![0u8; m.len];
            for s in &m.signals {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let raw: i128 = if !s.values.is_empty() {
                    i128::from(s.values[(seed as usize) % s.values.len()].0)
                } else {
                    let (mut lo, mut hi) = s.raw_limits();
                    if let (Some(min), Some(max)) = (s.min, s.max) {
                        lo = lo.max(((min - s.offset) / s.factor).ceil() as i128);
                        hi = hi.min(((max - s.offset) / s.factor).floor() as i128);
                    }
                    match k {
                        0 => lo,
                        1 => hi,
                        _ => lo + (seed as u128 % (hi - lo + 1) as u128) as i128,
                    }
                };
                s.insert(&mut data, raw);
            }
            let id = sled_protocol::CanId::standard(m.id as u16).unwrap();
            let raw_frame = if m.fd {
                sled_protocol::Frame::fd(id, &data, m.brs).unwrap()
            } else {
                sled_protocol::Frame::classic(id, &data).unwrap()
            };
            // Through the typed codec: decode and encode again.
            let typed = Message::decode(&raw_frame).unwrap();
            frames.push(typed);
        }
    }
    // And a few built field by field.
    frames.push(
        msg::HostArm::signed(
            &sled_protocol::secoc::RigKey::TEST,
            0xDEAD_BEEF,
            0x0BAD_F00D,
            30,
            0x5EED_0001,
        )
        .unwrap()
        .into(),
    );
    frames.push(
        msg::SledMotion {
            seq: 65535,
            node_time_us: 123_456_789,
            accel_mps2: -196.133,
            velocity_mps: 19.62,
            position_m: 1.234567,
            valve_pos_pct: -12.34,
        }
        .into(),
    );
    for (i, typed) in frames.iter().enumerate() {
        let frame = typed.to_frame().unwrap();
        let _ = writeln!(
            log,
            "{}",
            format_line(1_700_000_000 + i as u64, 123_456, "vcan0", &frame)
        );
        if i > 0 {
            json.push(',');
        }
        let hex: String = frame.data().iter().map(|b| format!("{b:02X}")).collect();
        let _ = write!(
            json,
            "{{\"id\": {}, \"data\": \"{hex}\", \"signals\": {{",
            frame.id().raw()
        );
        // What our codec decodes from the frame it produced.
        let ours = Message::decode(&frame).unwrap();
        let mut first = true;
        ours.visit_signals(&mut |name, v| {
            if !first {
                json.push(',');
            }
            first = false;
            let _ = write!(json, "\"{name}\": {}", json_num(v));
        });
        json.push_str("}}");
    }
    json.push_str("]}");
    let log_path = dir.path().join("frames.log");
    let json_path = dir.path().join("expected.json");
    std::fs::write(&log_path, log).unwrap();
    std::fs::write(&json_path, json).unwrap();
    let dbc = sled_testkit::workspace_root().join("rig-config/sled.dbc");
    let out = sled_testkit::run_python(
        SCRIPT,
        &[
            dbc.to_str().unwrap(),
            log_path.to_str().unwrap(),
            json_path.to_str().unwrap(),
        ],
    );
    let expected_frames = db.messages.len() * 6 + 2;
    assert!(
        out.trim()
            .starts_with(&format!("OK {expected_frames} frames")),
        "{out}"
    );
    // HOST_Arm is a CAN FD frame (challenge and MAC, protocol version 2):
    // cantools decoded it at its DBC length above.
    assert_eq!(msg::HostArm::LEN, 20);
}
