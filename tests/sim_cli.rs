//! `sledctl sim` end to end: the built binary, its JSON contract, CSV and
//! plots, the "seat failed" result and its error messages.
#![allow(clippy::unwrap_used)]

mod common;

use common::{json, sledctl};

fn fails_with(args: &[&str], needles: &[&str]) {
    let out = sledctl(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    for n in needles {
        assert!(
            stderr.contains(n),
            "{args:?}: stderr lacks {n:?}:\n{stderr}"
        );
    }
}

const KEYS: [&str; 9] = [
    "seat_displacement_in",
    "belt_load_lbf",
    "front_leg_vertical_lbf",
    "rear_leg_vertical_lbf",
    "horizontal_seat_lbf",
    "pelvis_displacement_in",
    "pelvis_decel_g",
    "head_velocity_ips",
    "harness_load_lbf",
];

#[test]
fn json_has_every_peak_with_its_time_and_the_scenario_with_units() {
    let v = json(&[
        "sim",
        "--seat",
        "B",
        "--pulse",
        "fig17:3",
        "--load-limiter",
        "25g",
        "--quo",
        "0.2",
        "--zero-damping",
        "--json",
    ]);
    for k in KEYS {
        let p = &v["peaks"][k];
        let t = p["t_s"].as_f64().unwrap_or_else(|| panic!("{k}: {p}"));
        assert!(p["value"].as_f64().is_some(), "{k}");
        assert!((0.0..=0.3).contains(&t), "{k} at {t}");
    }
    // The standard case: the load limiter caps the horizontal reaction,
    // the belt carries thousands of pounds, the pelvis decelerates harder
    // than the 20 G floor, no harness load without a harness.
    let peak = |k: &str| v["peaks"][k]["value"].as_f64().unwrap();
    assert!(peak("horizontal_seat_lbf") <= 5660.0 * 1.001);
    assert!((1000.0..10000.0).contains(&peak("belt_load_lbf")));
    assert!(peak("pelvis_decel_g") > 20.0);
    assert_eq!(peak("harness_load_lbf"), 0.0);
    assert_eq!(v["seat_failed"], false);
    assert!(v["steps"].as_u64().unwrap() > 100);
    assert!(v["wall_time_s"].as_f64().unwrap() > 0.0);
    let s = &v["scenario"];
    assert_eq!(s["pulse"]["id"], "fig17:3");
    assert_eq!(s["seat"], "B");
    assert!((s["load_limiter_lbf"].as_f64().unwrap() - 5660.0).abs() < 1e-6);
    assert!((s["load_limiter_g"].as_f64().unwrap() - 25.0).abs() < 1e-9);
    assert_eq!(s["zero_damping"], true);
    assert_eq!(s["overrides"]["CAY2F"]["unit"], "lb*s/in");
    assert_eq!(s["overrides"]["CAY2R"]["value"], 0.0);
    assert_eq!(s["harness"], false);
}

#[test]
fn a_value_with_units_equals_the_bare_number_in_the_table_ii_unit() {
    let base = [
        "sim",
        "--zero-damping",
        "--t-end",
        "200ms",
        "--json",
        "--set",
    ];
    let a = json(&[&base[..], &["RB=8000"]].concat());
    let b = json(&[&base[..], &["RB=35.5858 kN"]].concat());
    let c = json(&[&base[..], &["RB=4000"]].concat());
    let front = |v: &serde_json::Value| {
        v["peaks"]["front_leg_vertical_lbf"]["value"]
            .as_f64()
            .unwrap()
    };
    assert!(
        (front(&a) - front(&b)).abs() < 1.0,
        "{} {}",
        front(&a),
        front(&b)
    );
    assert!((a["scenario"]["t_end_s"].as_f64().unwrap() - 0.2).abs() < 1e-12);
    // The override reaches the model: a lower buckling load caps the front legs.
    assert!(front(&c) <= 4000.0 + 1.0 && front(&a) > 5000.0);
}

#[test]
fn text_output_is_a_table_with_units_and_times() {
    let out = sledctl(&["sim", "--zero-damping", "--slack", "2in", "--harness"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "seat belt load",
        "pelvic deceleration",
        " in/s",
        " lb ",
        " G ",
        "belt slack 2 in",
        "belt and shoulder harness",
        "steps",
    ] {
        assert!(text.contains(needle), "missing {needle:?}:\n{text}");
    }
    assert!(!text.contains("SEAT FAILED"));
}

#[test]
fn a_collapsed_seat_is_a_result_said_clearly() {
    let args = [
        "sim",
        "--zero-damping",
        "--set",
        "RB=2000",
        "--set",
        "YPPSC=0.5in",
    ];
    let out = sledctl(&args);
    assert!(out.status.success(), "a collapsed seat is not an error");
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("SEAT FAILED"), "{text}");
    let v = json(&[&args[..], &["--json"]].concat());
    assert_eq!(v["seat_failed"], true);
    let t = v["seat_failed_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 0.3);
    assert!((v["t_reached_s"].as_f64().unwrap() - t).abs() < 1e-9);
}

#[test]
fn csv_and_plots_carry_every_design_variable() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let plots = dir.path().join("plots");
    let out = sledctl(&[
        "sim",
        "--zero-damping",
        "--t-end",
        "0.1s",
        "--interval",
        "1ms",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t_s");
    assert_eq!(header[1], "floor_decel_g");
    for k in KEYS.iter().chain(&["belt_stretch_in"]) {
        assert!(header.contains(k), "{k}");
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 101);
    assert!((rows[50][0] - 0.05).abs() < 1e-12);
    assert!(
        (rows[50][1] - 10.0).abs() < 1e-9,
        "pulse 3 is 10 G at 50 ms"
    );
    for name in KEYS {
        let f = plots.join(format!("{name}.svg"));
        let svg = std::fs::read_to_string(&f).unwrap();
        assert!(svg.starts_with("<svg"), "{}", f.display());
    }
}

#[test]
fn a_test_definition_sets_the_scenario_and_flags_override_it() {
    let dir = tempfile::tempdir().unwrap();
    let test = dir.path().join("t.toml");
    std::fs::write(
        &test,
        r#"[test]
id = "t1"
pulse = "fig17:1"
seat = "A"
load_limiter = "15 g"
quo = 0.0
belt_slack = "50.8 mm"
harness = true
harness_slack = "1 in"

[seat_overrides]
CAY2F = "0 lb*s/in"
CAY2R = "0 lb*s/in"
"#,
    )
    .unwrap();
    let t = test.to_str().unwrap();
    let v = json(&["sim", "--test", t, "--t-end", "0.15s", "--json"]);
    let s = &v["scenario"];
    assert_eq!(s["pulse"]["id"], "fig17:1");
    assert_eq!(s["seat"], "A");
    assert!((s["load_limiter_lbf"].as_f64().unwrap() - 3396.0).abs() < 1e-6);
    assert_eq!(s["quo"], 0.0);
    assert!((s["belt_slack_in"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    assert_eq!(s["harness"], true);
    assert!((s["harness_slack_in"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    assert_eq!(s["overrides"]["CAY2R"]["value"], 0.0);
    assert!(v["peaks"]["harness_load_lbf"]["value"].as_f64().unwrap() > 0.0);
    let w = json(&[
        "sim",
        "--test",
        t,
        "--t-end",
        "0.15s",
        "--load-limiter",
        "5660lbf",
        "--pulse",
        "fig17:3",
        "--json",
    ]);
    assert_eq!(w["scenario"]["pulse"]["id"], "fig17:3");
    assert!((w["scenario"]["load_limiter_lbf"].as_f64().unwrap() - 5660.0).abs() < 1e-6);
    assert_eq!(w["scenario"]["seat"], "A");
}

#[test]
fn bad_input_names_the_argument() {
    fails_with(
        &["sim", "--set", "CAY2G=0"],
        &["--set", "unknown Table II code `CAY2G`", "CAY2F"],
    );
    fails_with(
        &["sim", "--set", "CAY2F=0 lb"],
        &["--set", "CAY2F", "got a force"],
    );
    fails_with(
        &["sim", "--load-limiter", "5660in"],
        &["--load-limiter", "expected a force"],
    );
    fails_with(&["sim", "--slack", "2"], &["--slack", "2 in"]);
    fails_with(
        &["sim", "--pulse", "fig17:99"],
        &["--pulse `fig17:99`", "fig17:31"],
    );
    fails_with(&["sim", "--seat", "D"], &["--seat `D`"]);
    fails_with(&["sim", "--set", "W1=-3"], &["W1", "greater than zero"]);
    fails_with(&["sim", "--t-end", "0s"], &["--t-end", "positive"]);
}

/// `--uncertainty N --seed S`: the issue's `"uncertainty"` object, with the
/// same peak keys as `"peaks"`, every nominal peak inside its own 5–95 %
/// band (the deterministic run is the corridor's nominal member), the same
/// bands to the last digit for the same seed, other bands for another.
#[test]
fn uncertainty_gives_each_peak_a_band_that_holds_the_deterministic_run() {
    let args = ["sim", "--json", "--uncertainty", "32", "--seed", "11"];
    let a = json(&args);
    let u = &a["uncertainty"];
    assert_eq!(u["samples"], 32);
    assert_eq!(u["seed"], 11);
    assert_eq!(u["failed"], 0);
    let peaks = a["peaks"].as_object().unwrap();
    let bands = u["peaks"].as_object().unwrap();
    let mut keys: Vec<&String> = peaks.keys().collect();
    let mut band_keys: Vec<&String> = bands.keys().collect();
    keys.sort();
    band_keys.sort();
    assert_eq!(keys, band_keys);
    for k in KEYS {
        let b = &bands[k];
        let (lo, mid, hi) = (
            b["p05"].as_f64().unwrap(),
            b["p50"].as_f64().unwrap(),
            b["p95"].as_f64().unwrap(),
        );
        assert!(lo <= mid && mid <= hi, "{k}: {b}");
        let v = peaks[k]["value"].as_f64().unwrap();
        assert!(lo <= v && v <= hi, "{k}: deterministic {v} outside {b}");
        let s = u["sensitivity"][k].as_array().unwrap();
        assert!(!s.is_empty() && s[0]["code"].is_string(), "{k}: {s:?}");
    }
    // The belt load is the Chapter 2 headline: its band has a width.
    let belt = &bands["belt_load_lbf"];
    assert!(belt["p95"].as_f64().unwrap() > belt["p05"].as_f64().unwrap());
    assert_eq!(json(&args)["uncertainty"], *u, "same seed, same bands");
    let other = json(&["sim", "--json", "--uncertainty", "32", "--seed", "12"]);
    assert_ne!(other["uncertainty"]["peaks"], u["peaks"]);
}

#[test]
fn uncertainty_refuses_fewer_than_two_samples_and_a_seed_alone() {
    fails_with(
        &["sim", "--uncertainty", "1"],
        &["at least 2 samples, got 1"],
    );
    fails_with(&["sim", "--seed", "3"], &["--uncertainty"]);
}

/// A test file's `[uncertainty]` is what `--uncertainty` varies: an input it
/// widens changes the bands, one it adds shows in the sensitivity, and the
/// JSON otherwise keeps its keys.
#[test]
fn a_test_files_uncertainty_section_replaces_and_extends_the_shipped_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let standard = std::fs::read_to_string(
        sled_testkit::workspace_root().join("rig-config/tests/standard.toml"),
    )
    .unwrap();
    let path = dir.path().join("wide.toml");
    std::fs::write(
        &path,
        format!(
            "{standard}\n[uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"1 in\"\nhigh = \"10 in\"\n\
             [uncertainty.U]\ndistribution = \"uniform\"\nlow = 0.5\nhigh = 0.9\nreason = \"cushion cover varies\"\n"
        ),
    )
    .unwrap();
    let file = path.to_str().unwrap();
    let shipped = json(&["sim", "--json", "--uncertainty", "24", "--seed", "5"]);
    let own = json(&[
        "sim",
        "--json",
        "--test",
        file,
        "--uncertainty",
        "24",
        "--seed",
        "5",
    ]);
    assert_eq!(
        shipped["peaks"], own["peaks"],
        "the nominal run is the same"
    );
    assert_ne!(
        shipped["uncertainty"]["peaks"], own["uncertainty"]["peaks"],
        "a wider ELB and a varied U move the bands"
    );
    let codes = |v: &serde_json::Value| -> Vec<String> {
        v["uncertainty"]["sensitivity"]["belt_load_lbf"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["code"].as_str().unwrap().to_string())
            .collect()
    };
    assert!(!codes(&shipped).contains(&"U".to_string()));
    assert!(codes(&own).contains(&"U".to_string()), "{:?}", codes(&own));
    assert!(codes(&own).contains(&"ELB".to_string()));
}

/// A written distribution that cannot reach the value the prediction uses
/// is refused, naming the file, line and field.
#[test]
fn an_uncertainty_section_that_excludes_the_prediction_is_refused_where_it_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let standard = std::fs::read_to_string(
        sled_testkit::workspace_root().join("rig-config/tests/standard.toml"),
    )
    .unwrap();
    let lines = standard.lines().count();
    let path = dir.path().join("narrow.toml");
    std::fs::write(
        &path,
        format!("{standard}[uncertainty.ELB]\ndistribution = \"uniform\"\nlow = \"6 in\"\nhigh = \"8 in\"\n"),
    )
    .unwrap();
    let file = path.to_str().unwrap();
    fails_with(
        &["sim", "--test", file, "--uncertainty", "8"],
        &[
            &format!(
                "{file}:{}:1: uncertainty.ELB: the prediction uses ELB = 5 in",
                lines + 1
            ),
            "outside this distribution (uniform 6 to 8 in)",
        ],
    );
}
