//! `sledctl pulse`, `config check` and `profile`, run as the built binary
//! from the repository root (and from elsewhere: the catalog is embedded).

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

fn sledctl(args: &[&str]) -> Output {
    sledctl_in(&repo(), args)
}

fn sledctl_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stdout(o)))
}

const PULSE_KEYS: [&str; 8] = [
    "id",
    "family",
    "peak_g",
    "duration_s",
    "rise_time_s",
    "delta_v_mps",
    "delta_v_fps",
    "provenance",
];

#[test]
fn pulse_show_fig17_3_is_the_standard_triangle() {
    // from a directory with no rig-config: the catalog is embedded
    let elsewhere = tempfile::tempdir().unwrap();
    let o = sledctl_in(elsewhere.path(), &["pulse", "show", "fig17:3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    for k in PULSE_KEYS {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["id"], "fig17:3");
    assert_eq!(v["family"], "triangle");
    assert_eq!(v["peak_g"].as_f64(), Some(20.0));
    assert_eq!(v["duration_s"].as_f64(), Some(0.2));
    // symmetric: the peak at half the duration
    assert_eq!(v["rise_time_s"].as_f64(), Some(0.1));
    let fps = v["delta_v_fps"].as_f64().unwrap();
    assert!((fps - 64.4).abs() < 0.005 * 64.4, "{fps}");
    assert!((v["delta_v_mps"].as_f64().unwrap() - 2.0 * 9.80665).abs() < 1e-9);
    assert!(
        v["provenance"]["source"]
            .as_str()
            .unwrap()
            .contains("TR 67-17")
    );
}

#[test]
fn pulse_list_json_is_the_whole_catalog() {
    let o = sledctl(&["pulse", "list", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    let all = v.as_array().unwrap();
    let ids: Vec<&str> = all.iter().map(|p| p["id"].as_str().unwrap()).collect();
    for p in all {
        for k in PULSE_KEYS {
            assert!(p.get(k).is_some(), "{}: missing {k}", p["id"]);
        }
    }
    assert_eq!(ids.iter().filter(|i| i.starts_with("fig17:")).count(), 31);
    assert_eq!(ids.iter().filter(|i| i.starts_with("fig3:LL")).count(), 7);
    for reg in [
        "far25.562:test1",
        "far25.562:test2",
        "far23.562:test2",
        "far27.562:test1",
        "far29.562:test2",
    ] {
        assert!(ids.contains(&reg), "{reg}");
    }
    // the text form lists the same pulses
    let text = stdout(&sledctl(&["pulse", "list"]));
    assert_eq!(text.lines().count(), all.len() + 1);
}

#[test]
fn pulse_show_parametric_regulatory_and_files() {
    let o = sledctl(&[
        "pulse",
        "show",
        "fig3:LL2(ACC1=16,T1=20ms,T2=0.1,T3=0.125)",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["id"], "fig3:LL2(ACC1=16,T1=0.02,T2=0.1,T3=0.125)");
    assert_eq!(v["family"], "trapezoid");
    assert_eq!(v["rise_time_s"].as_f64(), Some(0.02));

    let o = sledctl(&["pulse", "show", "far25.562:test2", "--json"]);
    let v = json(&o);
    assert_eq!(v["acceptance"]["peak_g_min"].as_f64(), Some(16.0));
    assert_eq!(v["acceptance"]["rise_time_s_max"].as_f64(), Some(0.09));

    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("p.csv");
    std::fs::write(&csv, "time_ms,accel_g\n0,0\n100,20\n200,0\n").unwrap();
    let o = sledctl(&["pulse", "show", csv.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!((json(&o)["delta_v_fps"].as_f64().unwrap() - 64.348).abs() < 1e-3);
}

#[test]
fn pulse_show_writes_csv_at_the_rate_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p3.csv");
    let o = sledctl(&[
        "pulse",
        "show",
        "fig17:3",
        "--csv",
        out.to_str().unwrap(),
        "--rate",
        "2000",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,accel_g"));
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let (t, a) = l.split_once(',').unwrap();
            (t.parse().unwrap(), a.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 401); // 0.2 s at 2 kHz, both ends
    assert_eq!(rows[200], (0.1, 20.0));
    assert!((rows[1].0 - 0.0005).abs() < 1e-12);
}

#[test]
fn unknown_pulse_fails_with_a_hint() {
    let o = sledctl(&["pulse", "show", "fig17:32"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("unknown pulse `fig17:32`") && e.contains("fig17:1 to fig17:31"),
        "{e}"
    );
    let o = sledctl(&["pulse", "show", "fig3:LL1(T2=0.05)"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("T2 must not be earlier than T1"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn config_check_passes_on_the_shipped_files() {
    let mut args = vec!["config", "check"];
    let files = [
        "rig-config/rigs/mock.toml",
        "rig-config/rigs/lab-can0.toml",
        "rig-config/seats/A.toml",
        "rig-config/seats/B.toml",
        "rig-config/seats/C.toml",
        "rig-config/pulses/fig17.toml",
        "rig-config/pulses/fig3.toml",
        "rig-config/pulses/regulatory.toml",
        "rig-config/tests/standard.toml",
        "rig-config/tests/far25-562-test2.toml",
    ];
    args.extend(files);
    let o = sledctl(&args);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    assert_eq!(
        stdout(&o).lines().filter(|l| l.starts_with("ok: ")).count(),
        files.len()
    );
}

#[test]
fn config_check_reports_every_error_of_every_broken_file() {
    let dir = repo().join("tests/config-errors");
    let mut fixtures: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml") || n.ends_with(".csv"))
        .collect();
    fixtures.sort();
    let mut all_expected = Vec::new();
    for f in &fixtures {
        let rel = format!("tests/config-errors/{f}");
        let expected: Vec<String> = std::fs::read_to_string(repo().join(format!("{rel}.expected")))
            .unwrap()
            .lines()
            .map(String::from)
            .collect();
        let o = sledctl(&["config", "check", &rel]);
        assert_eq!(o.status.code(), Some(1), "{rel}");
        let got: Vec<String> = stdout(&o).lines().map(String::from).collect();
        assert_eq!(got, expected, "{rel}");
        assert!(stderr(&o).contains("nothing was changed"), "{rel}");
        all_expected.extend(expected);
    }
    // All at once, with a good file among them: every error of every file.
    let mut args = vec![
        "config".to_string(),
        "check".to_string(),
        "rig-config/rigs/mock.toml".to_string(),
    ];
    args.extend(fixtures.iter().map(|f| format!("tests/config-errors/{f}")));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = sledctl(&refs);
    assert_eq!(o.status.code(), Some(1));
    let got: Vec<String> = stdout(&o).lines().map(String::from).collect();
    assert_eq!(got[0], "ok: rig-config/rigs/mock.toml (rig)");
    assert_eq!(&got[1..], &all_expected[..]);
    // and the JSON form carries line and field
    let o = sledctl(&[
        "config",
        "check",
        "--json",
        "tests/config-errors/rig-wrong-units.toml",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v = json(&o);
    assert_eq!(v["ok"], false);
    let first = &v["files"][0]["errors"][0];
    assert_eq!(first["line"], 9);
    assert_eq!(first["field"], "can.bitrate");
}

#[test]
fn profile_accepts_the_standard_pulse_on_the_mock_rig() {
    let o = sledctl(&[
        "profile",
        "--rig",
        "rig-config/rigs/mock.toml",
        "--pulse",
        "fig17:3",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["feasible"], true);
    for k in ["stroke_needed_m", "stroke_available_m", "peak_velocity_mps"] {
        assert!(v[k].as_f64().is_some(), "{k}");
    }
    assert_eq!(v["stroke_available_m"].as_f64(), Some(10.0));
    assert!(v["stroke_needed_m"].as_f64().unwrap() < 10.0);
    assert!((v["peak_velocity_mps"].as_f64().unwrap() - 19.6133).abs() < 0.01);
    let limits = v["limits"].as_array().unwrap();
    let names: Vec<&str> = limits.iter().map(|l| l["name"].as_str().unwrap()).collect();
    for n in [
        "acceleration",
        "thrust",
        "velocity",
        "stroke",
        "jerk",
        "bandwidth",
        "braking",
    ] {
        assert!(names.contains(&n), "{n}");
    }
    for l in limits {
        let (value, need, margin) = (
            l["value"].as_f64().unwrap(),
            l["need"].as_f64().unwrap(),
            l["margin"].as_f64().unwrap(),
        );
        assert!(
            (value - need - margin).abs() < 1e-9 * value.abs().max(1.0),
            "{l}"
        );
        assert_eq!(l["ok"], true, "{l}");
    }
    // text form, and the shipped rig by name from anywhere
    let elsewhere = tempfile::tempdir().unwrap();
    let o = sledctl_in(
        elsewhere.path(),
        &["profile", "--rig", "mock", "--pulse", "fig17:3"],
    );
    assert!(o.status.success());
    assert!(
        stdout(&o).contains("fig17:3 on rig `mock`: can be flown"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn profile_rejects_an_impossible_pulse_with_the_reason() {
    // pulse 8: 40 G for 0.20 s, ΔV 4 G·s = 39 m/s on a 25 m/s, 10 m rig
    let o = sledctl(&[
        "profile",
        "--rig",
        "rig-config/rigs/mock.toml",
        "--pulse",
        "fig17:8",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("fig17:8 cannot be flown on rig `mock`"), "{e}");
    assert!(
        e.contains("m of stroke") && e.contains("rig has 10.00 m"),
        "{e}"
    );
    assert!(
        e.contains("reaches 39.2") && e.contains("rig allows 25.00 m/s"),
        "{e}"
    );
    let o = sledctl(&[
        "profile",
        "--rig",
        "rig-config/rigs/mock.toml",
        "--pulse",
        "fig17:8",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v = json(&o);
    assert_eq!(v["feasible"], false);
    let stroke = v["limits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["name"] == "stroke")
        .unwrap();
    assert_eq!(stroke["ok"], false);
    assert!(stroke["margin"].as_f64().unwrap() < 0.0);
    // a heavier payload than the thrust allows
    let o = sledctl(&[
        "profile",
        "--rig",
        "mock",
        "--pulse",
        "fig17:11",
        "--payload",
        "300 kg",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("kN of thrust"), "{}", stderr(&o));
}

#[test]
fn profile_writes_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("traj.csv");
    let o = sledctl(&[
        "profile",
        "--rig",
        "mock",
        "--pulse",
        "fig17:3",
        "--csv",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    assert_eq!(
        header,
        "time_s,accel_mps2,velocity_mps,position_m,target_accel_mps2"
    );
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(last[2].abs() < 1e-6, "ends at rest: {last:?}");
    assert!(
        last[3] > 6.0 && last[3] < 10.0,
        "inside the stroke: {last:?}"
    );
}

#[test]
fn a_lab_adds_its_own_pulses_from_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("lab.toml"),
        r#"
[[pulse]]
id = "lab:sled-42"
title = "Our shot 42, idealised"
delta_v = "44 ft/s"
shape = { kind = "haversine", peak = "17 g", duration = "170 ms" }
[pulse.provenance]
source = "lab procedure 7"
stated = ["haversine, 17 g, 170 ms, 44 ft/s"]
"#,
    )
    .unwrap();
    let d = dir.path().to_str().unwrap();
    let o = sledctl(&["pulse", "show", "lab:sled-42", "--pulses", d, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["family"], "haversine");
    assert!((v["delta_v_fps"].as_f64().unwrap() - 44.0).abs() < 1e-9);
    let o = sledctl(&["pulse", "list", "--json", "--pulses", d]);
    assert!(
        json(&o)
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["id"] == "lab:sled-42")
    );
    // without the directory it is unknown
    assert!(!sledctl(&["pulse", "show", "lab:sled-42"]).status.success());
    // a lab file may not redefine a shipped pulse
    std::fs::write(
        dir.path().join("clash.toml"),
        "[[pulse]]\nid = \"fig17:3\"\ntitle = \"x\"\nshape = { kind = \"rectangle\", peak = \"1 g\", duration = \"1 s\" }\n[pulse.provenance]\nsource = \"x\"\nstated = [\"x\"]\n",
    )
    .unwrap();
    let o = sledctl(&["pulse", "list", "--pulses", d]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("`fig17:3` is a shipped pulse"),
        "{}",
        stderr(&o)
    );
}

/// The mock rig in `dir` with its sensor file beside it, the belt cells' calibration due
/// on `belt_due` (their calibration a year before).
fn rig_with_sensors(dir: &Path, belt_due: &str) -> PathBuf {
    let rig = std::fs::read_to_string(repo().join("rig-config/rigs/mock.toml"))
        .unwrap()
        .replace("file = \"../sensors/mock.toml\"", "file = \"sensors.toml\"");
    let year: i32 = belt_due[..4].parse().unwrap();
    let sensors = std::fs::read_to_string(repo().join("rig-config/sensors/mock.toml"))
        .unwrap()
        .replace(
            "calibrated = 2026-10-15",
            &format!("calibrated = {}{}", year - 1, &belt_due[4..]),
        )
        .replace("due = 2099-10-15", &format!("due = {belt_due}"));
    std::fs::write(dir.join("sensors.toml"), sensors).unwrap();
    let path = dir.join("rig.toml");
    std::fs::write(&path, rig).unwrap();
    path
}

#[test]
fn a_shot_with_an_expired_sensor_calibration_is_refused_naming_the_sensor() {
    let tmp = tempfile::tempdir().unwrap();
    // Due on 2026-01-01: past on any day these tests run (they were written on 2026-12-20).
    let rig = rig_with_sensors(tmp.path(), "2026-01-01");
    let out = sledctl(&["config", "check", rig.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let o = sledctl(&[
        "run",
        "--rig",
        rig.to_str().unwrap(),
        "--test",
        "standard",
        "--yes",
        "--bus",
        "vbus:calibration-refused",
        "--out",
        tmp.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains(
            "refusing to arm: sensor BLT-7731 on belt_load: calibration was due 2026-01-01"
        ) && err.contains("BLT-7732 on harness_load")
            && err.contains("--calibration-override"),
        "{err}"
    );
    // Nothing was touched: no record.
    assert!(
        !std::fs::read_dir(tmp.path())
            .unwrap()
            .any(|e| { e.unwrap().file_name().to_string_lossy().contains(".mcap") })
    );
    // A blank reason is no override.
    let o = sledctl(&[
        "run",
        "--rig",
        rig.to_str().unwrap(),
        "--test",
        "standard",
        "--yes",
        "--bus",
        "vbus:calibration-refused",
        "--calibration-override",
        " ",
    ]);
    assert!(
        stderr(&o).contains("--calibration-override needs a reason"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn config_check_reads_the_sensor_file_a_rig_names() {
    let tmp = tempfile::tempdir().unwrap();
    let rig = rig_with_sensors(tmp.path(), "2099-10-15");
    std::fs::write(
        tmp.path().join("sensors.toml"),
        std::fs::read_to_string(tmp.path().join("sensors.toml"))
            .unwrap()
            .replace("serial = \"BLT-7731\"", "serial = \"BLT-0001\""),
    )
    .unwrap();
    let o = sledctl(&["config", "check", rig.to_str().unwrap()]);
    assert!(!o.status.success());
    let out = stdout(&o);
    assert!(
        out.contains("channel[6].sensor: no sensor `BLT-7731` in ")
            && out.contains("sensors.toml: expected one of"),
        "{out}"
    );
}
