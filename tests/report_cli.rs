//! `sledctl report`, `replay`, `export` end to end on a synthetic shot record
//! (the layout of `sled_record::shot`), and `sledctl filter` on an exported
//! channel.
#![allow(clippy::unwrap_used)]

mod common;

use common::sledctl;
use std::path::Path;
use std::process::{Command, Output};

use sled_analysis::cfc::{Cfc, FilterOptions, filter_cfc};
use sled_report::fixture::{FixtureOptions, write_shot};

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "sledctl failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_str(&ok(out)).unwrap()
}

fn shot(dir: &Path) -> std::path::PathBuf {
    write_shot(dir, &FixtureOptions::default()).unwrap().path
}

#[test]
fn report_writes_the_figures_and_the_page_and_prints_its_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let log = shot(dir.path());
    let out_dir = dir.path().join("rep");
    let v = json(&sledctl(&[
        "report",
        log.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]));
    // The paths written.
    let html = v["files"]["html"].as_str().unwrap();
    assert!(Path::new(html).exists() && html.ends_with("fixture-standard.html"));
    let figures = v["files"]["figures"].as_array().unwrap();
    assert!(figures.len() >= 20);
    for f in figures {
        assert!(Path::new(f["svg"].as_str().unwrap()).exists());
        assert!(Path::new(f["png"].as_str().unwrap()).exists());
    }
    for id in [
        "fig09_sled_accel",
        "fig10_front_leg_vertical",
        "fig11_horizontal_seat",
        "fig12_rear_leg_vertical",
        "fig13_belt_load",
    ] {
        assert!(figures.iter().any(|f| f["id"] == id), "{id}");
    }
    // The numbers, with their units in the names or beside them.
    assert_eq!(v["test"]["test_id"], "fixture-standard");
    assert_eq!(v["ending"]["outcome"], "completed");
    assert!(v["time_zero"]["measured_s"].as_f64().unwrap() > 0.5);
    let belt = v["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "belt_load")
        .unwrap();
    assert_eq!(belt["unit"], "lbf");
    assert!(belt["peak"]["value"].as_f64().unwrap() > 4000.0);
    assert!(belt["peak"]["time_ms"].as_f64().unwrap() > 50.0);
    for run in ["prediction", "lockstep"] {
        let r = &belt[run]["rating"];
        for k in ["corridor", "phase", "magnitude", "slope", "total"] {
            let x = r[k].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&x), "{run} {k} {x}");
        }
        assert!(belt[run]["peak_difference_pct"].is_number());
    }
    assert!(v["hic"]["hic15"]["value"].as_f64().unwrap() > 0.0);
    assert!(v["head_impact"]["limiting_velocity_in_s"].as_f64().unwrap() > 300.0);
    assert!(v["design_variables"].as_array().unwrap().len() == 10);

    // The text form, with the default directory beside the record.
    let text = ok(&sledctl(&["report", log.to_str().unwrap()]));
    assert!(
        text.contains("report: ") && text.contains("fixture-standard-report"),
        "{text}"
    );
    assert!(text.contains("belt_load") && text.contains("lbf"));
    assert!(
        dir.path()
            .join("fixture-standard-report/fixture-standard.html")
            .exists()
    );

    // Bad options name themselves.
    let bad = sledctl(&["report", log.to_str().unwrap(), "--cushion-thickness", "6"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--cushion-thickness"));
    let missing = sledctl(&["report", dir.path().join("nope.mcap").to_str().unwrap()]);
    assert!(!missing.status.success());
}

#[test]
fn replay_export_and_filter_of_a_record() {
    let dir = tempfile::tempdir().unwrap();
    let log = shot(dir.path());
    let log_s = log.to_str().unwrap();

    // Replay with the recorded set-up reproduces the lockstep run.
    let v = json(&sledctl(&["replay", log_s, "--json"]));
    assert!(
        v["max_peak_difference_pct"].as_f64().unwrap() <= 0.1,
        "{}",
        v["max_peak_difference_pct"]
    );
    assert_eq!(v["peaks"].as_array().unwrap().len(), 10);
    // A what-if: a 6000 lbf load limiter.
    let v = json(&sledctl(&[
        "replay",
        log_s,
        "--set",
        "RA=6000 lbf",
        "--json",
    ]));
    assert_eq!(v["setup"]["changes"][0]["code"], "RA");
    let horizontal = v["peaks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "horizontal_seat")
        .unwrap();
    assert!((horizontal["replayed"]["value"].as_f64().unwrap() - 6000.0).abs() < 1.0);
    let bad = sledctl(&["replay", log_s, "--set", "NOPE=1"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("NOPE"));
    let text = ok(&sledctl(&["replay", log_s, "--seat", "A"]));
    assert!(
        text.contains("seat A") && text.contains("changed"),
        "{text}"
    );

    // Export: CSV and ISO-MME.
    let csv_dir = dir.path().join("csv");
    let v = json(&sledctl(&[
        "export",
        log_s,
        "--format",
        "csv",
        "--out",
        csv_dir.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["format"], "csv");
    let belt = csv_dir.join("measured/belt_load.csv");
    assert!(
        std::fs::read_to_string(&belt)
            .unwrap()
            .starts_with("time_s,value [lbf]\n")
    );
    let iso_dir = dir.path().join("iso");
    let v = json(&sledctl(&[
        "export",
        log_s,
        "--format",
        "iso-mme",
        "--out",
        iso_dir.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["format"], "iso-mme");
    assert!(Path::new(v["mme"].as_str().unwrap()).exists());
    assert_eq!(v["channels"].as_array().unwrap().len(), 6);

    // `sledctl filter` reads the exported channel, unit in the header, and keeps the header.
    let filtered = dir.path().join("belt_cfc60.csv");
    let s = json(&sledctl(&[
        "filter",
        "--cfc",
        "60",
        belt.to_str().unwrap(),
        "--out",
        filtered.to_str().unwrap(),
        "--json",
    ]));
    assert!((s["sample_rate_hz"].as_f64().unwrap() - 10_000.0).abs() < 1e-3);
    assert_eq!(s["unit"], "lbf");
    let text = std::fs::read_to_string(&filtered).unwrap();
    assert!(text.starts_with("time_s,value [lbf]\n"), "{}", &text[..40]);
    let input: Vec<f64> = std::fs::read_to_string(&belt)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split_once(',').unwrap().1.parse().unwrap())
        .collect();
    let got: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split_once(',').unwrap().1.parse().unwrap())
        .collect();
    let want = filter_cfc(
        &input,
        s["sample_rate_hz"].as_f64().unwrap(),
        Cfc::new(60.0).unwrap(),
        &FilterOptions::default(),
    )
    .unwrap();
    assert_eq!(got, want.values);
}

/// `replay --to-bus`: every recorded frame arrives on the bus, once and in
/// order, and the player says it completed. How close to its recorded time
/// each frame goes out is a real-time figure, measured by the benchmark
/// `cargo bench -p sled-can --bench player` against this machine's own
/// timer (docs/performance.md); the pacing itself is tested on a manual
/// clock (`sled_can::player`'s tests).
#[test]
fn replay_to_bus_plays_every_recorded_frame_once_and_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let log = shot(dir.path());
    let rec = sled_record::Record::open(&log).unwrap();
    let original: Vec<u32> = rec.can_frames(None).iter().map(|f| f.frame.id).collect();
    assert!(original.len() > 1000, "{} frames", original.len());
    // Unpaced: the synthetic record packs its frames denser than a real
    // 1 Mbit/s wire would carry them, and a paced bus would queue them.
    let spec = format!("vbus:replay-to-bus-{}?bitrate=0", std::process::id());
    // Join before the player starts, so nothing is missed; the whole
    // record fits in the bus's ring, so a receiver that falls behind (a
    // paused process) loses nothing either.
    assert!(original.len() < sled_can::vbus::RING);
    let bus = sled_can::open(&spec, &sled_can::OpenOptions::default()).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_sledctl"))
        .args(["replay", log.to_str().unwrap(), "--to-bus", &spec, "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut got: Vec<u32> = Vec::new();
    while got.len() < original.len()
        && let Some(r) = bus
            .recv_timeout(std::time::Duration::from_secs(30))
            .unwrap()
    {
        got.push(r.frame.id().raw());
    }
    let v = json(&child.wait_with_output().unwrap());
    assert_eq!(v["frames_sent"], original.len());
    assert_eq!(v["ending"], "completed");
    assert_eq!(got, original, "frames received, in order");
    // Nothing more than the record arrives.
    assert!(
        bus.recv_timeout(std::time::Duration::from_millis(50))
            .unwrap()
            .is_none()
    );
}

#[test]
fn replay_to_bus_refuses_a_bad_speed_and_a_missing_bus_name() {
    let dir = tempfile::tempdir().unwrap();
    let log = shot(dir.path());
    let out = sledctl(&[
        "replay",
        log.to_str().unwrap(),
        "--to-bus",
        "vbus:x",
        "--speed",
        "0",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("speed") && err.contains("positive"), "{err}");
    let out = sledctl(&[
        "replay",
        log.to_str().unwrap(),
        "--to-bus",
        "vbus:x",
        "--from-bus",
        "nosuchbus",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nosuchbus") && err.contains("recorded CAN topics"),
        "{err}"
    );
}
