//! `sledctl log list|info|export` on complete, aborted, truncated and foreign files.
#![allow(clippy::unwrap_used)]

mod common;

use common::sledctl;
use std::path::Path;
use std::process::Output;

use sled_record::*;

const ORIGIN_NS: u64 = 1_800_000_000_000_000_000;

fn stdout(o: &Output) -> String {
    assert!(
        o.status.success(),
        "sledctl failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn options() -> RecordOptions {
    RecordOptions {
        sync_chunks: false,
        ..RecordOptions::default()
    }
}

fn spec(id: &str, seat: &str) -> RecordSpec {
    RecordSpec {
        test_id: id.into(),
        rig: "mock-rig".into(),
        pulse: "fig17:3".into(),
        seat: seat.into(),
        software: "sledctl test".into(),
        started_unix_ns: 1_797_206_400_000_000_000,
        time_origin_ns: ORIGIN_NS,
    }
}

/// A record with a belt load channel; returns the recorder still open.
fn record(dir: &Path, id: &str) -> Recorder {
    let mut rec = Recorder::create(dir, &spec(id, "B"), options()).unwrap();
    let belt = rec
        .add_signal(SignalKind::Measured, Signal::new("belt_load", "lbf"))
        .unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    let mut p = rec.producer("daq").unwrap();
    for k in 0..200u64 {
        let t = ORIGIN_NS + k * 1_000_000;
        p.push_sample(belt, t, 10.0 * k as f64 + 0.5).unwrap();
        p.push_frame(
            bus,
            t,
            &CanFrame::new(0x10, FrameFlags::empty(), &[1, 2], t),
        )
        .unwrap();
    }
    rec
}

#[test]
fn log_commands_list_show_and_export_every_kind_of_record() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = record(d, "t1-complete");
    rec.set_summary(&RecordSummary {
        peaks: vec![Peak {
            channel: "belt_load".into(),
            kind: SignalKind::Measured,
            value: 5660.4,
            unit: "lbf".into(),
            time_s: 0.112,
        }],
        ..RecordSummary::default()
    })
    .unwrap();
    rec.finish(Outcome::Completed).unwrap();
    record(d, "t2-aborted")
        .abort("over-travel: 1.62 m past the limit")
        .unwrap();
    // A crash: the partial file as it is on disk after the last closed chunk.
    let rec = record(d, "t3-source");
    rec.flush().unwrap();
    std::fs::copy(rec.partial_path(), d.join("t3-crashed.mcap.partial")).unwrap();
    rec.finish(Outcome::Completed).unwrap();
    std::fs::write(d.join("photo.mcap"), b"\x89PNG\r\n\x1a\nxxxx").unwrap();

    // list: one line per test, the crashed one included, the foreign file noted.
    let out = stdout(&sledctl(&["log", "list", d.to_str().unwrap()]));
    let line = |id: &str| {
        out.lines()
            .find(|l| l.starts_with(id))
            .unwrap_or_else(|| panic!("{id} not in\n{out}"))
            .to_string()
    };
    let l1 = line("t1-complete");
    assert!(
        l1.contains("2026-12-14 00:00:00") && l1.contains("fig17:3") && l1.contains("completed"),
        "{l1}"
    );
    assert!(l1.contains("belt_load 5660 lbf"), "{l1}");
    assert!(line("t2-aborted").contains("aborted: over-travel: 1.62 m past the limit"));
    // The crashed record's identity was copied with it; its file name says t3-crashed.
    assert!(line("t3-source").contains("truncated"), "{out}");
    assert!(
        out.contains("not listed: ") && out.contains("photo.mcap") && out.contains("PNG"),
        "{out}"
    );
    let js: serde_json::Value = serde_json::from_str(&stdout(&sledctl(&[
        "log",
        "list",
        d.to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    let arr = js.as_array().unwrap();
    assert_eq!(arr.len(), 5);
    let t2 = arr.iter().find(|v| v["test_id"] == "t2-aborted").unwrap();
    assert_eq!(t2["ending"]["outcome"], "aborted");
    assert_eq!(t2["ending"]["reason"], "over-travel: 1.62 m past the limit");
    assert!(arr.iter().any(|v| {
        v["error"]
            .as_str()
            .is_some_and(|e| e.contains("photo.mcap"))
    }));

    // info: the test, the outcome, channels with counts and time ranges, losses.
    let info = stdout(&sledctl(&[
        "log",
        "info",
        d.join("t1-complete.mcap").to_str().unwrap(),
    ]));
    assert!(info.contains("outcome     completed"), "{info}");
    assert!(info.contains("losses      none"));
    let belt = info
        .lines()
        .find(|l| l.trim_start().starts_with("belt_load"))
        .unwrap();
    assert!(
        belt.contains("lbf")
            && belt.contains("200")
            && belt.contains("0.0000")
            && belt.contains("0.1990"),
        "{belt}"
    );
    let crashed = stdout(&sledctl(&[
        "log",
        "info",
        d.join("t3-crashed.mcap.partial").to_str().unwrap(),
    ]));
    assert!(crashed.contains("outcome     truncated"), "{crashed}");
    assert!(
        crashed.contains("truncated: recovered 400 messages"),
        "{crashed}"
    );
    let ij: serde_json::Value = serde_json::from_str(&stdout(&sledctl(&[
        "log",
        "info",
        "--json",
        d.join("t2-aborted.mcap").to_str().unwrap(),
    ])))
    .unwrap();
    assert_eq!(ij["ending"]["outcome"], "aborted");
    assert_eq!(ij["channels"][0]["name"], "belt_load");
    assert_eq!(ij["channels"][0]["messages"], 200);
    assert_eq!(ij["lost_messages"], 0);
    assert!(
        ij["topics"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["topic"] == "/can/can0" && t["messages"] == 200)
    );

    // export: time_s,value with the unit in the header; every sample.
    let csv = d.join("belt.csv");
    let o = sledctl(&[
        "log",
        "export",
        d.join("t1-complete.mcap").to_str().unwrap(),
        "--channel",
        "belt_load",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,value [lbf]"));
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let (t, v) = l.split_once(',').unwrap();
            (t.parse().unwrap(), v.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 200);
    assert_eq!(rows[3], (0.003, 30.5));
    // A truncated record exports what it has, and says it is truncated.
    let o = sledctl(&[
        "log",
        "export",
        d.join("t3-crashed.mcap.partial").to_str().unwrap(),
        "--channel",
        "belt_load",
        "--csv",
        "-",
    ]);
    assert_eq!(String::from_utf8(o.stdout).unwrap().lines().count(), 201);
    assert!(String::from_utf8_lossy(&o.stderr).contains("truncated"));

    // The Python mcap package counts what `log info` counts, per topic, in every file written.
    let script = r#"
import sys, json
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
out = []
for path in sys.argv[1:]:
    counts, channels = {}, {}
    with open(path, "rb") as f:
        if path.endswith(".partial"):
            try:
                for rec in StreamReader(f).records:
                    if isinstance(rec, Channel):
                        channels[rec.id] = rec.topic
                    elif isinstance(rec, Message):
                        counts[channels[rec.channel_id]] = counts.get(channels[rec.channel_id], 0) + 1
            except Exception:
                pass
        else:
            for _, c, _ in make_reader(f).iter_messages():
                counts[c.topic] = counts.get(c.topic, 0) + 1
    out.append(counts)
print(json.dumps(out))
"#;
    let files = [
        "t1-complete.mcap",
        "t2-aborted.mcap",
        "t3-source.mcap",
        "t3-crashed.mcap.partial",
    ]
    .map(|f| d.join(f));
    let args: Vec<&str> = files.iter().map(|p| p.to_str().unwrap()).collect();
    let py: Vec<serde_json::Map<String, serde_json::Value>> =
        serde_json::from_str(&sled_testkit::run_python(script, &args)).unwrap();
    for (file, counts) in files.iter().zip(py) {
        let info: serde_json::Value = serde_json::from_str(&stdout(&sledctl(&[
            "log",
            "info",
            "--json",
            file.to_str().unwrap(),
        ])))
        .unwrap();
        let ours: serde_json::Map<String, serde_json::Value> = info["topics"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|t| t["messages"] != 0)
            .map(|t| {
                (
                    t["topic"].as_str().unwrap().to_string(),
                    t["messages"].clone(),
                )
            })
            .collect();
        assert_eq!(ours, counts, "{}", file.display());
    }

    // Errors are clear and the exit status says so.
    let o = sledctl(&[
        "log",
        "export",
        d.join("t1-complete.mcap").to_str().unwrap(),
        "--channel",
        "nope",
        "--csv",
        "-",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no channel \"nope\"") && err.contains("belt_load"),
        "{err}"
    );
    let o = sledctl(&["log", "info", d.join("photo.mcap").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not an MCAP file: it is a PNG image"));
}

#[test]
fn log_info_prints_the_missing_samples_the_record_keeps() {
    use sled_record::shot::{ChannelGaps, GapsMeta, META_GAPS, StreamGaps};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let gaps = GapsMeta {
        method: "counted by the host".into(),
        streams: vec![StreamGaps {
            node: "seat_daq".into(),
            class: "seat".into(),
            sample_rate_hz: 5000.0,
            received: 9_940,
            missing_by_sequence: 50,
            missing_by_time: 10,
            duplicates: 2,
            reordered: 1,
            restarts: 1,
            ..StreamGaps::default()
        }],
        channels: vec![ChannelGaps {
            channel: "belt_load".into(),
            node: "seat_daq".into(),
            class: "seat".into(),
            missing_samples: 60,
            expected_samples: 10_000,
            limit_pct: 0.1,
        }],
    };
    let rec = record(d, "t-gaps");
    rec.add_metadata_from(META_GAPS, &gaps).unwrap();
    rec.finish(Outcome::Completed).unwrap();
    record(d, "t-old").finish(Outcome::Completed).unwrap();
    let path = d.join("t-gaps.mcap");

    // The record keeps the counts exactly.
    let back = Record::open(&path).unwrap();
    assert_eq!(back.metadata_as::<GapsMeta>(META_GAPS).unwrap(), Some(gaps));

    let info = stdout(&sledctl(&["log", "info", path.to_str().unwrap()]));
    assert!(
        info.contains("missing     60 samples missing in 1 of 1 channels"),
        "{info}"
    );
    let seat = info
        .lines()
        .find(|l| l.trim_start().starts_with("seat_daq"))
        .unwrap_or_else(|| panic!("no seat_daq line in\n{info}"));
    assert!(
        seat.contains("60 of 10000 samples (0.60 %, limit 0.1 % for seat channels) OVER")
            && seat.contains("50 by counter, 10 by node time")
            && seat.contains("2 duplicate blocks, 1 reordered blocks, 1 restarts")
            && seat.ends_with(": belt_load"),
        "{seat}"
    );
    assert!(
        info.contains("invalid: 60 samples missing on belt_load (0.60 % > 0.1 % allowed for seat channels): not valid for acceptance or scoring"),
        "{info}"
    );
    let js: serde_json::Value = serde_json::from_str(&stdout(&sledctl(&[
        "log",
        "info",
        "--json",
        path.to_str().unwrap(),
    ])))
    .unwrap();
    assert_eq!(js["missing_samples"]["channels"][0]["missing_samples"], 60);
    assert_eq!(js["missing_samples"]["streams"][0]["restarts"], 1);

    // A record from before the counts says so, and its JSON has null.
    let old = d.join("t-old.mcap");
    let info = stdout(&sledctl(&["log", "info", old.to_str().unwrap()]));
    assert!(info.contains("missing     not counted"), "{info}");
    let js: serde_json::Value = serde_json::from_str(&stdout(&sledctl(&[
        "log",
        "info",
        "--json",
        old.to_str().unwrap(),
    ])))
    .unwrap();
    assert!(js["missing_samples"].is_null());
}

/// A finished record of seat `seat` whose measured belt load peaked at `belt_lbf`.
fn shot(dir: &Path, id: &str, seat: &str, belt_lbf: f64) {
    let rec = Recorder::create(dir, &spec(id, seat), options()).unwrap();
    rec.set_summary(&RecordSummary {
        peaks: vec![Peak {
            channel: "belt_load".into(),
            kind: SignalKind::Measured,
            value: belt_lbf,
            unit: "lbf".into(),
            time_s: 0.1,
        }],
        ..RecordSummary::default()
    })
    .unwrap();
    rec.finish(Outcome::Completed).unwrap();
}

#[test]
fn log_list_filters_from_the_catalog_and_log_index_rebuilds_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    list_and_rebuild(d, &[], &|| {
        std::fs::remove_file(d.join("catalog.sqlite")).unwrap();
    });
    assert!(d.join("catalog.sqlite").exists());
}

/// `log list`'s filters and `log index --rebuild` on records in `d`, with
/// `catalog` (`--catalog URL`, or nothing: SQLite); `wipe` loses the catalog.
fn list_and_rebuild(d: &Path, catalog: &[&str], wipe: &dyn Fn()) {
    shot(d, "c1", "B", 4800.0);
    shot(d, "c2", "B", 5300.0);
    shot(d, "c3", "A", 6000.0);
    let ds = d.to_str().unwrap();
    let ids = |args: &[&str]| -> Vec<String> {
        let mut all = vec!["log", "list", ds, "--json"];
        all.extend_from_slice(catalog);
        all.extend_from_slice(args);
        let js: serde_json::Value = serde_json::from_str(&stdout(&sledctl(&all))).unwrap();
        js.as_array()
            .unwrap()
            .iter()
            .map(|v| v["test_id"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(ids(&[]), ["c1", "c2", "c3"]);
    assert_eq!(
        ids(&[
            "--seat",
            "B",
            "--pulse",
            "fig17:3",
            "--since",
            "2026-01-01",
            "--outcome",
            "completed"
        ]),
        ["c1", "c2"]
    );
    assert_eq!(ids(&["--where", "belt_load > 5000 lbf"]), ["c2", "c3"]);
    assert_eq!(
        ids(&["--seat", "B", "--where", "belt_load > 23 kN"]),
        ["c2"]
    );
    // A record written after the catalog: listed by the next `log list`.
    shot(d, "c4", "B", 7000.0);
    assert_eq!(ids(&["--where", "belt_load >= 7000 lbf"]), ["c4"]);
    // Bad expressions and unknown peaks: a clear error, exit non-zero.
    for (cond, want) in [
        ("belt_load 5000 lbf", "expected `PEAK OP VALUE UNIT`"),
        ("lap_belt > 5 kN", "no record has this peak"),
        ("belt_load > 5 s", "force"),
    ] {
        let mut args = vec!["log", "list", ds, "--where", cond];
        args.extend_from_slice(catalog);
        let o = sledctl(&args);
        assert!(!o.status.success(), "{cond}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(want), "{cond}: {err}");
    }
    // The catalog is an index: lost, `log index --rebuild` makes it again from the files.
    wipe();
    let mut args = vec!["log", "index", ds, "--rebuild"];
    args.extend_from_slice(catalog);
    let out = stdout(&sledctl(&args));
    assert!(out.contains("4 record(s) indexed"), "{out}");
    assert_eq!(
        ids(&["--where", "belt_load > 5000 lbf"]),
        ["c2", "c3", "c4"]
    );
}

/// The mock rig copied into `dir` (its sensor file named by its full path),
/// with `extra` appended.
fn mock_rig_with(dir: &Path, extra: &str) -> std::path::PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let sensors = root.join("rig-config/sensors/mock.toml");
    let text = std::fs::read_to_string(root.join("rig-config/rigs/mock.toml"))
        .unwrap()
        .replace(
            "file = \"../sensors/mock.toml\"",
            &format!("file = {:?}", sensors.display().to_string()),
        );
    let path = dir.join("rig.toml");
    std::fs::write(&path, format!("{text}\n{extra}")).unwrap();
    path
}

#[test]
fn a_bad_catalog_url_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let o = sledctl(&["log", "list", d, "--catalog", "mysql://db/x"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--catalog") && err.contains("`mysql://db/x` is not a PostgreSQL URL"),
        "{err}"
    );
    // In the rig file: a located error from `config check`, and from `log list --rig`.
    let rig = mock_rig_with(dir.path(), "[catalog]\nurl = \"db.lab/sledctl\"\n");
    let o = sledctl(&["config", "check", rig.to_str().unwrap()]);
    assert!(!o.status.success());
    let out = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains("rig.toml:")
            && out.contains("catalog.url: `db.lab/sledctl` is not a PostgreSQL URL"),
        "{out}"
    );
    let o = sledctl(&["log", "list", d, "--rig", rig.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("catalog.url"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A server that is not there: an error naming it (without its password), nothing listed.
    let url = format!(
        "postgresql:///sledctl?user=lab&password=hunter2&host={}",
        dir.path().display()
    );
    let o = sledctl(&["log", "list", d, "--catalog", &url]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("the catalog postgresql:///sledctl?user=lab&password=***")
            && err.contains("connecting"),
        "{err}"
    );
    assert!(!err.contains("hunter2"), "{err}");
}

/// `log list|index --catalog postgres://…` and a rig file's `[catalog] url`,
/// on the server `SLEDCTL_TEST_POSTGRES` names (skipped, saying so, without
/// one; `scripts/pg-test` starts one).
mod postgres {
    use super::*;

    fn server(test: &str) -> Option<String> {
        match std::env::var("SLEDCTL_TEST_POSTGRES") {
            Ok(url) if !url.trim().is_empty() => Some(url),
            _ => {
                eprintln!(
                    "SKIPPED {test}: SLEDCTL_TEST_POSTGRES is not set (no PostgreSQL server); scripts/pg-test starts a throwaway server and runs these tests with it"
                );
                None
            }
        }
    }

    #[test]
    fn log_list_filters_and_log_index_rebuilds_on_a_server() {
        let Some(url) = server("postgres::log_list_filters_and_log_index_rebuilds_on_a_server")
        else {
            return;
        };
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let wipe = || {
            use sled_catalog::Store;
            let abs = std::fs::canonicalize(d).unwrap();
            sled_catalog::PgStore::connect(&url, &abs.to_string_lossy())
                .unwrap()
                .clear()
                .unwrap();
        };
        list_and_rebuild(d, &["--catalog", &url], &wipe);
        // Nothing was written beside the records.
        assert!(!d.join("catalog.sqlite").exists());
    }

    #[test]
    fn the_rig_files_catalog_url_is_used() {
        let Some(url) = server("postgres::the_rig_files_catalog_url_is_used") else {
            return;
        };
        let dir = tempfile::tempdir().unwrap();
        let records = dir.path().join("records");
        std::fs::create_dir(&records).unwrap();
        shot(&records, "r1", "B", 5100.0);
        let rig = mock_rig_with(dir.path(), &format!("[catalog]\nurl = {url:?}\n"));
        let o = sledctl(&["config", "check", rig.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        let r = records.to_str().unwrap();
        let out = stdout(&sledctl(&[
            "log",
            "index",
            r,
            "--rig",
            rig.to_str().unwrap(),
        ]));
        assert!(
            out.contains("1 record(s) indexed") && out.contains("postgresql://"),
            "{out}"
        );
        let js: serde_json::Value = serde_json::from_str(&stdout(&sledctl(&[
            "log",
            "list",
            r,
            "--json",
            "--catalog",
            &url,
            "--where",
            "belt_load > 5 kN",
        ])))
        .unwrap();
        assert_eq!(js[0]["test_id"], "r1", "{js}");
        assert!(!records.join("catalog.sqlite").exists());
    }
}

/// Runs the `postgres::` tests above against a real server, from the README's
/// test command (see sled-catalog's test of the same name).
#[test]
fn the_postgres_tests_pass_on_a_throwaway_server() {
    sled_testkit::run_postgres_tests_of_this_binary(2);
}

/// The ISO-MME folder read by `pyisomme`, an independent reader: each
/// channel's name and its sensor fields as pyisomme parses them.
const ISO_SENSORS_PEER: &str = r#"
import os, sys, json
os.environ["TQDM_DISABLE"] = "1"
from pyisomme import Isomme

def info(ch, label):
    if hasattr(ch, "get_info"):
        v = ch.get_info(label)
    else:
        v = dict(ch.info).get(label)
    if v is None:
        return None
    # pyisomme reads a date field as a date: it must be one.
    if hasattr(v, "strftime"):
        return "date:" + v.strftime("%Y-%m-%d")
    return str(v)

iso = Isomme().read(sys.argv[1])
out = []
for ch in iso.channels:
    out.append({
        "code": str(ch.code),
        "name": info(ch, "Name of the channel"),
        "serial": info(ch, "Transducer serial number"),
        "sensitivity": info(ch, "Transducer sensitivity"),
        "calibrated": info(ch, "Transducer calibration date"),
    })
print(json.dumps(out))
"#;

/// A shot on the mock rig (the demo, co-simulated) carries its sensors from
/// the rig's sensor file into the record: `log info` lists each used sensor
/// with its serial, calibration date and due date (text and JSON), and the
/// ISO-MME export's channel files carry serial, sensitivity and calibration
/// date, as pyisomme reads them.
#[test]
fn a_shots_sensors_reach_log_info_and_the_iso_mme_export() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let o = sledctl(&[
        "demo",
        "--out",
        d,
        "--corridor",
        "0",
        "--no-report",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["outcome"], "completed", "{v}");
    let record = v["record"].as_str().unwrap().to_string();

    let used = sled_config::builtin::mock_rig().unwrap().used_sensors();
    assert_eq!(used.len(), 9);
    // Text: one line per sensor with channel, serial, calibration and due date.
    let text = stdout(&sledctl(&["log", "info", &record]));
    assert!(
        text.contains("\nsensors     calibrations judged on "),
        "{text}"
    );
    for u in &used {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().nth(1) == Some(u.sensor.serial.as_str()))
            .unwrap_or_else(|| panic!("no line for {} in:\n{text}", u.sensor.serial));
        let cols: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(cols[0], u.channel, "{line}");
        assert!(
            cols.contains(&u.sensor.calibrated.to_string().as_str())
                && cols.contains(&u.sensor.due.to_string().as_str())
                && line.ends_with(&u.sensor.certificate),
            "{line}"
        );
    }
    // JSON: the same entries.
    let js: serde_json::Value =
        serde_json::from_str(&stdout(&sledctl(&["log", "info", &record, "--json"]))).unwrap();
    let entries = js["sensors"]["sensors"].as_array().unwrap();
    assert_eq!(entries.len(), used.len(), "{js}");
    for u in &used {
        let e = entries
            .iter()
            .find(|e| e["serial"] == u.sensor.serial.as_str())
            .unwrap();
        assert_eq!(e["channel"], u.channel.as_str());
        assert_eq!(e["calibrated"], u.sensor.calibrated.to_string());
        assert_eq!(e["due"], u.sensor.due.to_string());
        assert_eq!(e["status"], "ok");
    }

    // ISO-MME: every exported channel with a sensor carries its fields.
    let iso = dir.path().join("iso");
    let o = sledctl(&[
        "export",
        &record,
        "--format",
        "iso-mme",
        "--out",
        iso.to_str().unwrap(),
    ]);
    stdout(&o);
    let folder = std::fs::read_dir(&iso)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.is_dir())
        .unwrap_or_else(|| iso.clone());
    let peer = sled_testkit::run_python(ISO_SENSORS_PEER, &[folder.to_str().unwrap()]);
    let chans: serde_json::Value = serde_json::from_str(peer.lines().last().unwrap()).unwrap();
    let chans = chans.as_array().unwrap();
    let mut with_sensor = 0;
    for c in chans {
        let name = c["name"].as_str().unwrap_or_default();
        match used.iter().find(|u| u.channel == name) {
            Some(u) => {
                with_sensor += 1;
                assert_eq!(c["serial"], u.sensor.serial.as_str(), "{c}");
                assert_eq!(c["sensitivity"], u.sensor.sensitivity.as_str(), "{c}");
                // Parsed as a date by pyisomme, not kept as text.
                assert_eq!(
                    c["calibrated"],
                    format!("date:{}", u.sensor.calibrated),
                    "{c}"
                );
            }
            // No sensor (the sled's own signals): NOVALUE, which pyisomme reads as none.
            None => assert!(c["serial"].is_null() && c["calibrated"].is_null(), "{c}"),
        }
    }
    // Every sensor whose channel has an ISO-MME code was exported with its fields
    // (the mock rig: the belt cell and the dummy's four accelerometers).
    let rig = sled_config::builtin::mock_rig().unwrap();
    let coded = used
        .iter()
        .filter(|u| rig.channel(&u.channel).is_some_and(|c| c.iso_mme.is_some()))
        .count();
    assert!(coded >= 5, "{coded}");
    assert_eq!(with_sensor, coded, "{chans:?}");
}
