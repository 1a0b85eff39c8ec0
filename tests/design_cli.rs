//! `sledctl design …` end to end: the built binary, its JSON, its plots and
//! its error messages.
#![allow(clippy::unwrap_used)]

mod common;

use common::{json, sledctl};

fn fails_with(args: &[&str], needle: &str) {
    let out = sledctl(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(
        stderr.contains(needle),
        "{args:?}: stderr lacks {needle:?}:\n{stderr}"
    );
}

#[test]
fn load_limiter_with_units_and_table_iv() {
    let v = json(&[
        "design",
        "load-limiter",
        "--n",
        "4",
        "--mu",
        "0.47",
        "--d",
        "0.300in",
        "--c",
        "19.431mm",
        "--t",
        "0.125in",
        "--r",
        "0.5",
        "--E",
        "10e6psi",
        "--Syp",
        "35ksi",
        "--b",
        "1.5in",
        "--json",
    ]);
    let f = v["terms"]["f_ll_lb"].as_f64().unwrap();
    assert!((f / 4950.0 - 1.0).abs() < 0.02, "{f}");
    for term in [
        "p_yp_lb", "d_yp_in", "p_max_lb", "p_lim_lb", "d_lim_in", "e_r_psi", "f_b_lb",
    ] {
        assert!(v["terms"][term].as_f64().unwrap() > 0.0, "{term}");
    }
    let case = json(&["design", "load-limiter", "--case", "2", "--json"]);
    assert_eq!(case["table_iv_case"]["calculated_lb"], 1230.0);
}

#[test]
fn load_limiter_bad_inputs_name_the_parameter() {
    fails_with(
        &["design", "load-limiter", "--case", "1", "--t", "-0.125in"],
        "t (flange thickness)",
    );
    fails_with(
        &["design", "load-limiter", "--case", "1", "--b", "0"],
        "b (flange width)",
    );
    fails_with(
        &["design", "load-limiter", "--case", "1", "--mu", "1.0"],
        "mu (friction coefficient)",
    );
    fails_with(
        &["design", "load-limiter", "--case", "1", "--n", "8"],
        "friction would lock",
    );
    fails_with(
        &["design", "load-limiter", "--case", "1", "--t", "3psi"],
        "expected a length (in, mm, m), got a pressure (`3psi`)",
    );
    fails_with(&["design", "load-limiter", "--n", "4"], "--mu is required");
}

#[test]
fn floor_examples() {
    let b = json(&[
        "design", "floor", "bulge", "--rise", "1.5in", "--span", "15in", "--json",
    ]);
    assert!((b["psi_small_angle_rad"].as_f64().unwrap() - 0.4).abs() < 1e-12);
    assert!((b["psi_exact_deg"].as_f64().unwrap() - 22.62).abs() < 0.01);
    let w = json(&[
        "design", "floor", "warp", "--K", "50000", "--beta", "0.15", "--d", "15in", "--json",
    ]);
    assert_eq!(w["torque_in_lb"], 7500.0);
    assert_eq!(w["leg_force_lb"], 500.0);
    fails_with(
        &[
            "design", "floor", "bulge", "--rise", "-1in", "--span", "15in",
        ],
        "delta_B (bulge rise)",
    );
}

#[test]
fn head_impact_limit_and_check() {
    let v = json(&[
        "design",
        "head-impact",
        "--foam",
        "3",
        "--thickness",
        "6in",
        "--k",
        "1.5",
        "--limit",
        "--velocity",
        "800in/s",
        "--json",
    ]);
    let limit = v["limits"]["limiting_velocity_in_s"].as_f64().unwrap();
    assert!((limit / 347.0 - 1.0).abs() < 0.03, "{limit}");
    assert_eq!(v["limits"]["governed_by"], "tolerance");
    assert_eq!(v["check"]["exceeds"], true);
}

#[test]
fn head_impact_time_histories_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("impact.png");
    let v = json(&[
        "design",
        "head-impact",
        "--yield-stress",
        "30psi",
        "--max-stress",
        "66psi",
        "--thickness",
        "2in",
        "--velocity",
        "5m/s",
        "--plot",
        png.to_str().unwrap(),
        "--json",
    ]);
    let samples = v["samples"].as_array().unwrap();
    assert!(samples.len() > 100);
    let last = samples.last().unwrap();
    assert_eq!(last["velocity_in_s"], 0.0);
    assert_eq!(last["time_s"], v["summary"]["pulse_duration_s"]);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");

    let svg = dir.path().join("fig157.svg");
    let out = sledctl(&[
        "design",
        "head-impact",
        "--foam",
        "1",
        "--thickness",
        "2in",
        "--limit",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("strain limit") && text.contains("tolerance limit"));
}

#[test]
fn head_impact_bad_inputs() {
    fails_with(
        &[
            "design",
            "head-impact",
            "--yield-stress",
            "30psi",
            "--max-stress",
            "66psi",
            "--strain-a",
            "0.4",
            "--thickness",
            "2in",
            "--velocity",
            "100",
        ],
        "out of order",
    );
    fails_with(
        &[
            "design",
            "head-impact",
            "--foam",
            "7",
            "--thickness",
            "2in",
            "--velocity",
            "100",
        ],
        "Table VII",
    );
    fails_with(
        &[
            "design",
            "head-impact",
            "--foam",
            "3",
            "--thickness",
            "-2in",
            "--velocity",
            "100",
        ],
        "thickness",
    );
    fails_with(
        &[
            "design",
            "head-impact",
            "--foam",
            "4",
            "--thickness",
            "1in",
            "--velocity",
            "900in/s",
        ],
        "bottoms out",
    );
    fails_with(
        &["design", "head-impact", "--foam", "3", "--velocity", "100"],
        "--thickness is required",
    );
    fails_with(
        &[
            "design",
            "head-impact",
            "--foam",
            "3",
            "--thickness",
            "2in",
            "--velocity",
            "100",
            "--plot",
            "x.jpg",
        ],
        "unknown image format",
    );
}

/// Every quantity option goes through `sled-units`: the units the help text
/// promises are read, a plain number is in the report's unit, and a wrong
/// one names the option and what was expected.
#[test]
fn quantity_options_read_by_sled_units() {
    let warp = |k: &str, beta: &str, d: &str| {
        json(&[
            "design", "floor", "warp", "--K", k, "--beta", beta, "--d", d, "--json",
        ])
    };
    let w = warp("50000", "0.15", "15");
    assert_eq!(w["torque_in_lb"], 7500.0);
    let w = warp("50000in*lb/rad", "0.15rad", "381mm");
    assert!((w["leg_force_lb"].as_f64().unwrap() - 500.0).abs() < 1e-9);
    let w = warp("5649.24N*m/rad", "8.594deg", "15in");
    assert!((w["torque_in_lb"].as_f64().unwrap() / 7500.0 - 1.0).abs() < 1e-4);
    let impact = |extra: &[&str]| {
        let mut args = vec!["design", "head-impact", "--foam", "3", "--thickness", "6in"];
        args.extend_from_slice(extra);
        args.push("--json");
        json(&args)
    };
    let a = impact(&["--velocity", "347in/s"]);
    let b = impact(&["--velocity", "8.8138m/s", "--head-weight", "5.579kg"]);
    let c = impact(&["--velocity", "19.716mph", "--head-weight", "54.71N"]);
    let avg = |v: &serde_json::Value| v["summary"]["average_decel_g"].as_f64().unwrap();
    assert!(
        (avg(&b) / avg(&a) - 1.0).abs() < 1e-3,
        "{} {}",
        avg(&a),
        avg(&b)
    );
    assert!(
        (avg(&c) / avg(&a) - 1.0).abs() < 1e-3,
        "{} {}",
        avg(&a),
        avg(&c)
    );
    let weight = b["setup"]["head"]["weight_lb"].as_f64().unwrap();
    assert!((weight - 12.3).abs() < 1e-3, "{weight}");
    let e = json(&[
        "design",
        "load-limiter",
        "--case",
        "1",
        "--E",
        "68.9476GPa",
        "--Syp",
        "35ksi",
        "--json",
    ]);
    assert!((e["input"]["e_psi"].as_f64().unwrap() / 1.0e7 - 1.0).abs() < 1e-6);
    assert!((e["input"]["syp_psi"].as_f64().unwrap() - 35e3).abs() < 1e-9);

    fails_with(
        &[
            "design",
            "head-impact",
            "--foam",
            "3",
            "--thickness",
            "6in",
            "--velocity",
            "3kg",
        ],
        "expected a velocity (m/s, ft/s, in/s), got a mass (`3kg`)",
    );
    fails_with(
        &[
            "design",
            "head-impact",
            "--foam",
            "3",
            "--thickness",
            "6in",
            "--velocity",
            "9",
            "--head-weight",
            "2in",
        ],
        "expected a weight (lb, N, or a mass in kg), got a length (`2in`)",
    );
    fails_with(
        &[
            "design",
            "load-limiter",
            "--case",
            "1",
            "--E",
            "10 furlongs",
        ],
        "unknown unit `furlongs`",
    );
    fails_with(
        &[
            "design", "floor", "warp", "--K", "5 N*m", "--beta", "0.1", "--d", "15in",
        ],
        "expected a torsional rigidity (in*lb/rad, N*m/rad)",
    );
    fails_with(
        &[
            "design",
            "head-impact",
            "--foam",
            "3",
            "--thickness",
            "6in",
            "--velocity",
            "9",
            "--step",
            "5mm",
        ],
        "--step",
    );
}
