//! `sledctl can dump|send|decode|budget` as separate processes on a virtual
//! bus; the dump is read back by cantools' candump log reader.
#![allow(clippy::unwrap_used)]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

const SLEDCTL: &str = env!("CARGO_BIN_EXE_sledctl");

fn bus_name() -> String {
    format!(
        "cli-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .subsec_nanos()
    )
}

#[test]
fn dump_shows_what_send_sends_and_cantools_reads_it() {
    let name = bus_name();
    let bus = format!("vbus:{name}");
    let mut dump = Command::new(SLEDCTL)
        .args(["can", "dump", &bus, "-n", "4", "--duration", "20s"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the dump has joined the bus.
    let mut err = BufReader::new(dump.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    assert!(line.contains("dumping"), "{line}");
    // A heartbeat from the codec, a classic frame, an FD frame, a remote frame.
    let hb = sled_protocol::msg::HostHeartbeat {
        counter: 7,
        host_state: sled_protocol::msg::HostState::Idle,
        protocol_version: 1,
    };
    let hb = sled_protocol::CanMessage::to_frame(&hb)
        .unwrap()
        .to_string();
    let st = Command::new(SLEDCTL)
        .args([
            "can",
            "send",
            &bus,
            &hb,
            "123#DEADBEEF",
            "1F0##1001122334455667788",
            "7FF#R",
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let out = dump.wait_with_output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "{text}");
    for (l, want) in lines.iter().zip([
        hb.as_str(),
        "123#DEADBEEF",
        "1F0##1001122334455667788000000",
        "7FF#R",
    ]) {
        // (seconds.micros) bus frame, as candump -l writes it.
        let (ts, rest) = l.split_once(") ").unwrap();
        let ts = ts.strip_prefix('(').unwrap();
        let (s, us) = ts.split_once('.').unwrap();
        assert!(
            s.parse::<u64>().unwrap() > 1_600_000_000 && us.len() == 6,
            "{l}"
        );
        assert_eq!(rest, format!("{bus} {want}"), "{l}");
    }
    // The independent reader: cantools parses every line and decodes the heartbeat.
    let log = std::env::temp_dir().join(format!("{name}.log"));
    std::fs::write(&log, &text).unwrap();
    let dbc = sled_testkit::workspace_root().join("rig-config/sled.dbc");
    let py = r#"
import sys, cantools
from cantools.logreader import Parser
db = cantools.database.load_file(sys.argv[1])
frames = list(Parser(open(sys.argv[2])))
assert len(frames) == 4, frames
hb = db.decode_message(frames[0].frame_id, frames[0].data, decode_choices=True)
print(len(frames), frames[1].frame_id, frames[1].data.hex(), len(frames[2].data), frames[3].is_remote_frame, hb["Counter"], hb["HostState"])
"#;
    let got = sled_testkit::run_python(py, &[dbc.to_str().unwrap(), log.to_str().unwrap()]);
    assert_eq!(got.trim(), "4 291 deadbeef 12 True 7 Idle");
    // And our own decoder names the heartbeat's signals.
    let dec = Command::new(SLEDCTL)
        .args(["can", "decode", log.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(dec.status.success());
    let d = String::from_utf8(dec.stdout).unwrap();
    assert!(
        d.lines()
            .next()
            .unwrap()
            .contains("HOST_Heartbeat: Counter=7, HostState=Idle(1), ProtocolVersion=1"),
        "{d}"
    );
    assert!(d.contains("no message with identifier 123"), "{d}");
    let summary = String::from_utf8(dec.stderr).unwrap();
    assert!(summary.contains("1 decoded, 3 refused"), "{summary}");
    let _ = std::fs::remove_file(&log);
    let _ = sled_can::vbus::Vbus::remove(&name);
}

#[test]
fn bad_input_is_refused_with_a_clear_message() {
    let bus = format!("vbus:{}", bus_name());
    let out = Command::new(SLEDCTL)
        .args(["can", "send", &bus, "12#00"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("\"12#00\"") && err.contains("3 (standard) or 8 (extended)"),
        "{err}"
    );
    let out = Command::new(SLEDCTL)
        .args(["can", "dump", "vbus:no/slash"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let log = std::env::temp_dir().join(format!("bad-{}.log", std::process::id()));
    std::fs::write(&log, "(1.000000) vcan0 123#00\nnot a line\n").unwrap();
    let out = Command::new(SLEDCTL)
        .args(["can", "decode", log.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8(out.stderr)
            .unwrap()
            .contains(":2: not a candump log line")
    );
    let _ = std::fs::remove_file(&log);
}

#[test]
fn budget_reports_the_shot_phase_under_60_percent() {
    let out = Command::new(SLEDCTL)
        .args(["can", "budget", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let shot = v["phases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["phase"] == "shot")
        .unwrap();
    let pct = shot["load_pct"].as_f64().unwrap();
    assert!(pct > 40.0 && pct < 60.0, "{pct}");
    // At the brief's 10 kHz seat rate the same bus would be over budget.
    let out = Command::new(SLEDCTL)
        .args(["can", "budget", "--sample-rate", "DAQ_SEAT_Samples=10kHz"])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("above the 60 % budget"), "{text}");
}

/// Each quantity option is read by `sled-units`; a bad one is refused with
/// the option's name and what was expected.
#[test]
fn quantity_options_name_the_option_and_the_problem() {
    let refused = |args: &[&str], needles: &[&str]| {
        let out = Command::new(SLEDCTL).args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        for n in needles {
            assert!(err.contains(n), "{args:?}: stderr lacks {n:?}:\n{err}");
        }
    };
    refused(
        &["can", "budget", "--nominal", "fast"],
        &["--nominal", "`fast` is not a number with a unit"],
    );
    refused(
        &["can", "budget", "--data", "2 ms"],
        &["--data", "expected a bit rate", "a time (`2 ms`)"],
    );
    refused(
        &["can", "budget", "--rate", "HOST_Setpoint=2 s"],
        &["HOST_Setpoint=2 s", "expected a rate (Hz, kHz)"],
    );
    refused(
        &["can", "dump", "vbus:x", "--duration", "5"],
        &["--duration", "expected a time", "`5 s`"],
    );
    // The shorthand and the spelled-out units agree.
    let load = |nominal: &str| {
        let out = Command::new(SLEDCTL)
            .args(["can", "budget", "--json", "--nominal", nominal])
            .output()
            .unwrap();
        assert!(out.status.success(), "{nominal}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["nominal_bps"].as_f64().unwrap()
    };
    assert_eq!(load("500k"), 500e3);
    assert_eq!(load("500 kbit/s"), 500e3);
    assert_eq!(load("500000"), 500e3);
}
