//! `sledctl demo` end to end, as a user runs it: the mock rig in-process on
//! the deterministic co-simulation (virtual time, the default), the standard
//! test flown, recorded, simulated and reported. Then the record is used as a lab uses one later: its report
//! opened in a real browser (Figures 9–13 of the shot), and `sledctl replay`
//! reproducing the lockstep simulation the host recorded during the shot.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

#[test]
fn demo_flies_records_and_reports_and_its_record_replays() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args(["demo", "--out", dir.path().to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "demo failed ({}):\n{stderr}",
        out.status
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["outcome"], "completed", "{stderr}");
    assert!(v["abort_reason"].is_null());
    assert_eq!(v["acceptance"]["passed"], true, "{}", v["acceptance"]);
    // In virtual time every control tick is on time.
    assert_eq!(v["loop_timing"]["overruns"], 0, "{}", v["loop_timing"]);
    assert_eq!(
        v["loop_timing"]["lateness_max_us"], 0.0,
        "{}",
        v["loop_timing"]
    );
    // The host's missing-sample counts, one per recorded channel (the sled's three included).
    let gaps = v["missing_samples"]["channels"].as_array().unwrap();
    let sled_limit_pct = sled_config::builtin::mock_rig()
        .unwrap()
        .acceptance
        .max_missing_sled_pct;
    assert!(
        gaps.iter()
            .any(|c| c["channel"] == "sled_accel" && c["limit_pct"] == sled_limit_pct),
        "{}",
        v["missing_samples"]
    );

    // Peaks measured and simulated by channel, the load cells in lbf.
    for ch in [
        "belt_load",
        "front_leg_vertical",
        "rear_leg_vertical",
        "horizontal_seat",
    ] {
        let p = &v["peaks"][ch];
        assert_eq!(p["unit"], "lbf", "{ch}: {p}");
        let (m, s) = (
            p["measured"].as_f64().unwrap(),
            p["simulated"].as_f64().unwrap(),
        );
        assert!(m.abs() > 1000.0 && s.abs() > 1000.0, "{ch}: {p}");
        // The mock's seat is perturbed, so they differ, but not wildly.
        assert!(
            ((m - s) / s).abs() < 0.25,
            "{ch}: measured {m}, simulated {s}"
        );
    }

    // The prediction corridor: every channel with a simulated counterpart
    // has its 90 % band and its verdict, the others neither.
    assert_eq!(v["corridor"]["samples"], 200, "{}", v["corridor"]);
    assert_eq!(v["corridor"]["seed"], 1967);
    for (ch, p) in v["peaks"].as_object().unwrap() {
        let simulated = !p["sim_output"].is_null();
        assert_eq!(p["band"].is_object(), simulated, "{ch}: {p}");
        assert_eq!(p["inside_band"].is_boolean(), simulated, "{ch}: {p}");
        if simulated {
            let b = |k: &str| p["band"][k].as_f64().unwrap();
            let m = p["measured"].as_f64().unwrap();
            assert!(b("p05") <= b("p50") && b("p50") <= b("p95"), "{ch}: {p}");
            assert_eq!(
                p["inside_band"].as_bool().unwrap(),
                b("p05") <= m && m <= b("p95"),
                "{ch}: {p}"
            );
        }
    }
    assert_eq!(
        v["peaks"]["belt_load"]["inside_band"], true,
        "{}",
        v["peaks"]
    );

    // The record: complete, and with its report beside it.
    let record = Path::new(v["record"].as_str().unwrap());
    assert!(
        record.starts_with(dir.path()) && record.exists(),
        "{record:?}"
    );
    let report = Path::new(v["report"].as_str().unwrap());
    let figures = report.parent().unwrap().join("figures");
    for fig in ["fig09", "fig10", "fig11", "fig12", "fig13"] {
        for ext in ["svg", "png"] {
            let found = std::fs::read_dir(&figures)
                .unwrap()
                .filter_map(Result::ok)
                .any(|e| {
                    let n = e.file_name().to_string_lossy().into_owned();
                    n.starts_with(fig) && n.ends_with(ext) && e.metadata().unwrap().len() > 1000
                });
            assert!(found, "{fig}*.{ext} missing in {}", figures.display());
        }
    }
    // The report judges the pulse with the host's evaluator: the same rule
    // and the same verdict as the run's summary.
    let html = std::fs::read_to_string(report).unwrap();
    let rule = v["acceptance"]["rule"].as_str().unwrap();
    let escaped = rule
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    assert!(
        html.contains(&format!(
            "<li>Pulse acceptance ({escaped}): <span class=\"pass\">pass</span>"
        )),
        "the report does not say `{rule}`: pass"
    );
    // The corridor in the report: its table with a verdict per banded
    // channel, the band shaded behind Figures 10-13 and a tornado chart
    // per headline peak.
    assert!(
        html.contains("id=\"prediction-corridor\""),
        "no corridor section"
    );
    let section = &html[html.find("id=\"prediction-corridor\"").unwrap()..];
    assert!(section.contains("<td>belt_load</td>"), "no belt_load row");
    for fig in ["fig10", "fig12", "fig13"] {
        let svg = std::fs::read_dir(&figures)
            .unwrap()
            .filter_map(Result::ok)
            .find(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.starts_with(fig) && n.ends_with("svg")
            })
            .unwrap();
        let text = std::fs::read_to_string(svg.path()).unwrap();
        assert!(
            text.contains("prediction corridor (90 % band)") && text.contains("<polygon"),
            "{fig} has no shaded band"
        );
    }
    let rendered = sled_testkit::chromium_rendered(report);
    for output in [
        "belt_load",
        "front_leg_vertical",
        "rear_leg_vertical",
        "pelvis_decel",
    ] {
        let id = format!("tornado_{output}");
        let r = rendered
            .iter()
            .find(|r| r.tag == "svg" && r.id.starts_with(&id))
            .unwrap_or_else(|| panic!("{id} not rendered: {rendered:?}"));
        assert!(r.width > 300.0 && r.height > 150.0 && r.loaded, "{r:?}");
    }
    for fig in ["fig09", "fig10", "fig11", "fig12", "fig13"] {
        let r = rendered
            .iter()
            .find(|r| r.tag == "svg" && r.id.starts_with(fig))
            .unwrap_or_else(|| panic!("{fig} not rendered: {rendered:?}"));
        assert!(r.width > 300.0 && r.height > 150.0 && r.loaded, "{r:?}");
    }

    // Replay re-runs the lockstep simulation on the recorded sled samples:
    // the peaks the host recorded during the shot, to 0.1 %.
    let out = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args(["replay", record.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let peaks = r["peaks"].as_array().unwrap();
    assert_eq!(peaks.len(), 10, "{peaks:?}");
    for p in peaks {
        let d = p["difference_pct"].as_f64().unwrap();
        assert!(d.abs() < 0.1, "{}: {d} %", p["name"]);
    }
    // The corridor is recomputed on the measured sled acceleration, with
    // the recorded corridor's samples and seed, and every simulated
    // channel is judged against it; each band holds the replay's own peak.
    let c = &r["corridor"];
    assert_eq!(c["pulse"], "measured", "{c}");
    assert_eq!(c["samples"], 200);
    assert_eq!(c["seed"], 1967);
    let banded: Vec<&serde_json::Value> = r["channels"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|ch| !ch["band"].is_null())
        .collect();
    assert_eq!(banded.len() as u64, c["banded"].as_u64().unwrap());
    assert!(banded.len() >= 5, "{banded:?}");
    for ch in banded {
        let b = &ch["band"];
        let (lo, hi) = (b["p05"].as_f64().unwrap(), b["p95"].as_f64().unwrap());
        assert!(lo <= hi, "{ch}");
        if ch["name"] == "belt_load" || ch["name"] == "front_leg_vertical" {
            let replayed = ch["lockstep"]["simulated_peak"]["value"].as_f64().unwrap();
            assert!(
                lo <= replayed && replayed <= hi,
                "{}: {replayed} outside {b}",
                ch["name"]
            );
        }
    }
    // `--corridor 0`: the corridor the host recorded on the command pulse.
    let out = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args([
            "replay",
            record.to_str().unwrap(),
            "--json",
            "--corridor",
            "0",
        ])
        .output()
        .unwrap();
    let r0: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r0["corridor"]["pulse"], "command", "{}", r0["corridor"]);
}

/// `SLEDCTL_LOG` turns on the library's events on stderr: the shot's state
/// transitions, its events and the recorder's chunk flushes; without it
/// nothing of them is printed (the terminal says what the operator needs,
/// once).
#[test]
fn sledctl_log_shows_state_transitions_and_recorder_flushes_and_is_quiet_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let run = |log: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_sledctl"));
        c.args([
            "demo",
            "--out",
            dir.path().to_str().unwrap(),
            "--json",
            "--no-report",
        ]);
        match log {
            Some(l) => c.env("SLEDCTL_LOG", l),
            None => c.env_remove("SLEDCTL_LOG"),
        };
        let out = c.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let logged = run(Some("sled_host=debug,sled_record=debug"));
    for want in [
        "sled_host::runner: state transition from=\"Idle\" to=\"Armed\"",
        "sled_host::runner: state transition from=\"Braking\" to=\"Safe\"",
        "sled_host::runner: shot event",
        "sled_record::writer: chunk closed and flushed to the OS",
    ] {
        assert!(logged.contains(want), "no `{want}` in:\n{logged}");
    }
    let quiet = run(None);
    assert!(!quiet.contains("sled_host::runner"), "{quiet}");
    assert!(!quiet.contains("sled_record::writer"), "{quiet}");
}

/// A corridor of one sample has no spread: refused before anything runs,
/// naming the option.
#[test]
fn demo_refuses_a_corridor_of_one_sample() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args([
            "demo",
            "--out",
            dir.path().to_str().unwrap(),
            "--corridor",
            "1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--corridor") && stderr.contains("2 to 100000"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
