//! The shipped files: they parse, the catalog is complete and says where its
//! values come from, the Chapter 2 pulses have the report's velocity change,
//! the regulatory pulses carry the regulations' numbers, the seat presets
//! equal Table II, and the mock rig flies the standard pulse.

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use sled_config::{FileKind, LoadLimiter, SeatPreset, builtin};
use sled_model::table2::{CODES, Column};
use sled_pulse::{Shape, profile, standard_pulse};
use sled_units::constants::FOOT_M;

fn catalog() -> sled_pulse::Catalog {
    builtin::catalog().unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_shipped_file_checks_clean() {
    let cat = catalog();
    for (path, text) in builtin::FILES {
        let kind = sled_config::check(path, text, &cat).unwrap_or_else(|e| panic!("{path}:\n{e}"));
        let want = if path.contains("/pulses/") {
            FileKind::Pulses
        } else if path.contains("/rigs/") {
            FileKind::Rig
        } else if path.contains("/seats/") {
            FileKind::Seat
        } else if path.contains("/sensors/") {
            FileKind::Sensors
        } else {
            FileKind::Test
        };
        assert_eq!(kind, want, "{path}");
    }
}

#[test]
fn the_mock_rigs_channels_name_their_sensors() {
    let rig = builtin::mock_rig().unwrap();
    let used = rig.used_sensors();
    // Every DAQ input has its sensor; the sled node's signals have none.
    assert_eq!(used.len(), 9);
    let belt = used.iter().find(|u| u.channel == "belt_load").unwrap();
    assert_eq!(belt.sensor.serial, "BLT-7731");
    assert_eq!(belt.sensor.calibrated.to_string(), "2026-10-15");
    // The file-based load reads the same sensor file.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let loaded = sled_config::load::load_rig(&root.join("rig-config/rigs/mock.toml")).unwrap();
    assert_eq!(loaded.used_sensors().len(), 9);
}

/// The shipped sensor files are the fixtures every mock shot is judged with on
/// the day it runs (`sled_time::today_utc`): a due date that comes near would
/// make every shot test refused (past due) or warned (due within 30 days) from
/// that day on, a time bomb. This reads the clock on purpose: it fails five
/// years before that day, naming the sensor, so the bomb cannot be planted
/// again silently. Tests of the refusal and the warning inject their day.
#[test]
fn the_mock_sensors_are_not_due_for_five_years() {
    const MARGIN_DAYS: i64 = 5 * 366;
    let today = sled_time::today_utc();
    let mut files = 0;
    for (path, text) in builtin::FILES
        .iter()
        .filter(|(p, _)| p.contains("/sensors/"))
    {
        files += 1;
        let f = sled_config::parse_sensors(path, text).unwrap_or_else(|e| panic!("{e}"));
        assert!(!f.sensors.is_empty(), "{path}");
        for s in &f.sensors {
            let left = today.days_until(s.due);
            assert!(
                left >= MARGIN_DAYS,
                "{path}: sensor {} is due {} ({left} days from today, {today}): every shot test on the mock rig would be refused from that day on; keep the fixtures' due dates far in the future (see the file's header)",
                s.serial,
                s.due
            );
        }
    }
    assert!(files >= 1, "no shipped sensor file");
}

#[test]
fn embedded_files_are_the_repository_files() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for (path, text) in builtin::FILES {
        let on_disk = std::fs::read_to_string(root.join(path)).unwrap();
        assert_eq!(&on_disk, text, "{path}");
    }
    // and every file under rig-config/ (except the DBC) is shipped
    for dir in ["rigs", "seats", "pulses", "tests", "sensors"] {
        for e in std::fs::read_dir(root.join("rig-config").join(dir)).unwrap() {
            let name = format!(
                "rig-config/{dir}/{}",
                e.unwrap().file_name().to_string_lossy()
            );
            assert!(
                builtin::file(&name).is_some(),
                "{name} is not embedded in sled_config::builtin"
            );
        }
    }
}

#[test]
fn figure_17_is_complete_with_provenance() {
    let cat = catalog();
    for n in 1..=31 {
        let id = format!("fig17:{n}");
        let p = cat.get(&id).unwrap_or_else(|| panic!("{id} missing"));
        assert!(p.provenance.is_present(), "{id} has no provenance");
        assert!(
            !p.provenance.stated.is_empty(),
            "{id} states nothing from the report"
        );
        for r in &p.provenance.reconstructed {
            assert!(
                !r.value.is_empty() && !r.why.is_empty(),
                "{id}: reconstructed value without reason"
            );
        }
        assert!(
            p.title.starts_with(&format!("Pulse {n}:")),
            "{id}: {}",
            p.title
        );
    }
    assert_eq!(
        cat.pulses()
            .iter()
            .filter(|p| p.id.starts_with("fig17:"))
            .count(),
        31
    );
    // The standard pulse is stated in full by the report: nothing reconstructed.
    let p3 = cat.get("fig17:3").unwrap();
    assert!(p3.provenance.reconstructed.is_empty());
    assert_eq!(p3.shape, standard_pulse());
}

/// Table III row 7: the pulses of the same velocity change, 2 G·s; Chapter 2:
/// every pulse used for data represents 64 ft/s.
const SAME_DELTA_V: [u32; 22] = [
    1, 2, 3, 4, 5, 11, 12, 13, 14, 15, 16, 17, 18, 23, 24, 25, 26, 27, 28, 29, 30, 31,
];

#[test]
fn chapter_2_pulses_have_two_g_seconds() {
    let cat = catalog();
    for n in SAME_DELTA_V {
        let s = cat.get(&format!("fig17:{n}")).unwrap().shape.clone();
        let gs = s.delta_v_gs();
        assert!((gs - 2.0).abs() <= 0.005 * 2.0, "pulse {n}: {gs} G·s");
        // "about 64 feet per second": 64.4 ft/s with the report's g = 32.2 ft/s².
        let fps = s.delta_v_fps();
        assert!((fps - 64.4).abs() <= 0.005 * 64.4, "pulse {n}: {fps} ft/s");
        // and the samples a controller would fly agree with the exact integral
        let sampled = s.sample(10_000.0).unwrap().delta_v_mps();
        assert!(
            (sampled - s.delta_v_mps()).abs() < 1e-3 * s.delta_v_mps(),
            "pulse {n}"
        );
    }
    // Those outside row 7 differ.
    for n in [6, 7, 8, 9, 10, 19, 20, 21, 22] {
        let gs = cat.get(&format!("fig17:{n}")).unwrap().shape.delta_v_gs();
        assert!((gs - 2.0).abs() > 0.1, "pulse {n}: {gs} G·s");
    }
}

#[test]
fn table_iii_families_hold() {
    let cat = catalog();
    let s = |n: u32| cat.get(&format!("fig17:{n}")).unwrap().shape.clone();
    // row 1: 1-5 same duration and peak, different rise times
    let rises: Vec<f64> = (1..=5).map(|n| s(n).rise_time_s()).collect();
    for n in 1..=5 {
        assert!((s(n).peak_g() - 20.0).abs() < 1e-9 && (s(n).duration_s() - 0.2).abs() < 1e-9);
    }
    let mut sorted = rises.clone();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    assert_eq!(sorted.len(), 5, "{rises:?}");
    assert!(
        rises[0] < rises[2] && rises[2] < rises[1],
        "1 early, 3 middle, 2 late: {rises:?}"
    );
    // row 2: 3, 6, 7, 8 same duration and rise time, different peaks
    for n in [6, 7, 8] {
        assert_eq!(s(n).duration_s(), s(3).duration_s());
        assert_eq!(s(n).rise_time_s(), s(3).rise_time_s());
        assert_ne!(s(n).peak_g(), s(3).peak_g());
    }
    // row 3: 4, 9, 10 same peak and rise time, different durations
    for n in [9, 10] {
        assert_eq!(s(n).peak_g(), s(4).peak_g());
        assert!((s(n).rise_time_s() - s(4).rise_time_s()).abs() < 1e-12);
        assert_ne!(s(n).duration_s(), s(4).duration_s());
    }
    // 11 is the 40 G, 0.10 s triangle; 13/15 and 16/18 are 20 G and 40 G
    assert!((s(11).peak_g() - 40.0).abs() < 1e-9 && (s(11).duration_s() - 0.1).abs() < 1e-9);
    for (a, b) in [(13, 15), (16, 18)] {
        assert!((s(a).peak_g() - 20.0).abs() < 1e-6 && (s(b).peak_g() - 40.0).abs() < 1e-6);
    }
    // row 8: 19-22 and 31 sinusoids of equal duration and rise time
    for n in [19, 20, 21, 22, 31] {
        assert_eq!(s(n).family(), "half-sine");
        assert!((s(n).duration_s() - 0.2).abs() < 1e-9 && (s(n).rise_time_s() - 0.1).abs() < 1e-9);
    }
    // row 11: 3, 27-31 equal duration; row 12: 28-30 multiple peaks
    for n in [27, 28, 29, 30, 31] {
        assert!((s(n).duration_s() - 0.2).abs() < 1e-6, "pulse {n}");
    }
    for n in [28, 29, 30] {
        assert_eq!(s(n).family(), "repeated");
    }
    // rows 9-10: spikes on 1 and 2
    for n in [23, 24, 25, 26] {
        assert_eq!(s(n).family(), "spiked");
    }
}

#[test]
fn figure_3_families_all_resolve() {
    let cat = catalog();
    assert_eq!(cat.fig3_entries().count(), 7);
    for f in sled_pulse::Fig3Family::ALL {
        let p = cat.resolve(&format!("fig3:{}", f.code())).unwrap();
        assert!(p.provenance.is_present(), "{}", f.code());
        assert!(p.shape.delta_v_gs() > 0.0);
    }
    // LL1 with pulse 3's parameters is pulse 3
    let p = cat.resolve("fig3:LL1(ACC1=20,T1=0.1,T2=0.2)").unwrap();
    assert_eq!(p.shape, standard_pulse());
}

/// The numbers of each rule, as the regulations state them: (id, peak g,
/// max time to peak s, min ΔV ft/s, pitch deg, yaw deg).
const RULES: &[(&str, f64, f64, f64, f64, f64)] = &[
    ("far25.562:test1", 14.0, 0.08, 35.0, 60.0, 0.0),
    ("far25.562:test2", 16.0, 0.09, 44.0, 0.0, 10.0),
    ("far23.562:test1-first-row", 19.0, 0.05, 31.0, 60.0, 0.0),
    ("far23.562:test1", 15.0, 0.06, 31.0, 60.0, 0.0),
    ("far23.562:test2-first-row", 26.0, 0.05, 42.0, 0.0, 10.0),
    ("far23.562:test2", 21.0, 0.06, 42.0, 0.0, 10.0),
    ("far27.562:test1", 30.0, 0.031, 30.0, 60.0, 0.0),
    ("far27.562:test2", 18.4, 0.071, 42.0, 0.0, 10.0),
    ("far29.562:test1", 30.0, 0.031, 30.0, 60.0, 0.0),
    ("far29.562:test2", 18.4, 0.071, 42.0, 0.0, 10.0),
];

#[test]
fn regulatory_pulses_carry_the_regulations_numbers() {
    let cat = catalog();
    assert_eq!(
        cat.pulses()
            .iter()
            .filter(|p| p.id.starts_with("far"))
            .count(),
        RULES.len()
    );
    for (id, peak, rise, dv_fps, pitch, yaw) in RULES {
        let p = cat.get(id).unwrap_or_else(|| panic!("{id} missing"));
        let r = p
            .acceptance
            .as_ref()
            .unwrap_or_else(|| panic!("{id} has no rule"));
        assert_eq!(r.id, *id);
        assert!((r.peak_g_min - peak).abs() < 1e-9, "{id}");
        assert!((r.rise_time_s_max - rise).abs() < 1e-12, "{id}");
        assert!((r.delta_v_mps_min - dv_fps * FOOT_M).abs() < 1e-9, "{id}");
        assert!(
            (r.orientation.pitch_deg - pitch).abs() < 1e-9
                && (r.orientation.yaw_deg - yaw).abs() < 1e-9,
            "{id}"
        );
        assert!(!r.source.is_empty() && p.provenance.is_present(), "{id}");
        // The ideal pulse meets its own rule. For 25.562 it is AC 25.562-1B's
        // isosceles triangle (peak at the latest allowed time, base twice
        // that) with its rising edge as a lower corridor, as sled-analysis
        // reads it; for the others the smallest triangle meeting the rule
        // (ΔV within 0.2 % above the minimum).
        let s = &p.shape;
        assert!((s.peak_g() - peak).abs() < 1e-9, "{id}");
        assert!(s.delta_v_fps() >= *dv_fps, "{id}: {}", s.delta_v_fps());
        assert!(s.rise_time_s() <= *rise + 1e-12, "{id}");
        if id.starts_with("far25.562") {
            assert!(
                (s.rise_time_s() - rise).abs() < 1e-12
                    && (s.duration_s() - 2.0 * rise).abs() < 1e-12,
                "{id}"
            );
            let c = r.corridor.as_ref().unwrap();
            assert!(c.lower_until_peak && c.upper.is_empty(), "{id}");
            assert_eq!((c.lower[1].t_s, c.lower[1].g), (*rise, *peak), "{id}");
        } else {
            assert!(
                s.delta_v_fps() < dv_fps * 1.002,
                "{id}: {}",
                s.delta_v_fps()
            );
            assert!(r.corridor.is_none(), "{id}");
        }
        let verdict = r.evaluate_shape(s);
        assert!(verdict.passed, "{id}: {:?}", verdict.checks);
        // and a pulse a little short of any number fails
        let low = r.evaluate_shape(&s.scaled(0.98));
        assert!(!low.passed, "{id}");
        let late = Shape::Triangle {
            peak_g: peak * 1.01,
            duration_s: s.duration_s() * 1.4,
            rise_s: rise * 1.3,
        };
        assert!(!r.evaluate_shape(&late).passed, "{id}");
    }
}

/// A preset file as generated from `sled_model::table2` (what
/// `SLEDCTL_BLESS=1` writes when Table II's reading changes).
fn render_preset(letter: &str, col: Column) -> String {
    let description = match col {
        Column::A => {
            "Table II column A: the seat of Figures 18-26, 43-50 and 99-114 (187-lb passenger)"
        }
        Column::B => {
            "Table II column B: the standard case (187-lb passenger), Figures 9-13 and most of Chapter 2"
        }
        Column::C => "Table II column C: the 100-lb passenger (Figures 91-98)",
    };
    let mut out = format!(
        "# Seat preset {letter}: every code of Table II of USAAVLABS TR 67-17, with units.
#
# Values as this project reads them from the OCR; where the print is damaged, or a code
# is not in Table II, the reading is noted above the code (and argued in docs/model.md).
# Units: the report's (lb is pound-force; weights in lb; inertia in lb*in*s^2); any unit of
# the same dimension may be written instead (e.g. \"35.03 N/mm\" for \"200 lb/in\").
# A test in sled-config asserts these equal sled_model::table2 exactly.

[seat]
name = \"{letter}\"
description = \"{description}\"
source = \"USAAVLABS TR 67-17 (1967), Table II, Computer Input Variables, column {letter}\"

[codes]
"
    );
    for spec in CODES {
        out.push_str(&format!("# {}\n", spec.description));
        if !spec.reading.is_empty() {
            out.push_str(&format!("# reading: {}\n", spec.reading));
        }
        let v = spec.value(col);
        if spec.unit == "1" {
            out.push_str(&format!("{} = {v}\n", spec.code));
        } else {
            out.push_str(&format!("{} = \"{v} {}\"\n", spec.code, spec.unit));
        }
    }
    out
}

#[test]
fn seat_presets_equal_table_ii() {
    if std::env::var_os("SLEDCTL_BLESS").is_some() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rig-config/seats");
        for (letter, col) in [("A", Column::A), ("B", Column::B), ("C", Column::C)] {
            std::fs::write(
                root.join(format!("{letter}.toml")),
                render_preset(letter, col),
            )
            .unwrap();
        }
        return;
    }
    for col in Column::ALL {
        let letter = match col {
            Column::A => "A",
            Column::B => "B",
            Column::C => "C",
        };
        let shipped = builtin::seat_preset(letter).unwrap();
        assert_eq!(shipped.values.len(), CODES.len(), "{letter}");
        for spec in CODES {
            // exact: the files are the documented reading, not an approximation
            assert_eq!(
                shipped.value(spec.code),
                Some(spec.value(col)),
                "{letter} {}",
                spec.code
            );
        }
        assert_eq!(shipped.values, SeatPreset::from_column(col).values);
    }
}

#[test]
fn the_standard_test() {
    let t = builtin::standard_test().unwrap();
    let b = builtin::seat_preset("B").unwrap();
    assert_eq!(t.pulse.as_str(), "fig17:3");
    assert_eq!(t.seat, sled_config::SeatRef::Builtin(Column::B));
    assert!((t.load_limiter.force_lbf(&b) - 5660.0).abs() < 1e-9);
    assert!((LoadLimiter::Gs(25.0).force_lbf(&b) - 5660.0).abs() < 1e-9);
    assert_eq!(t.quo, 0.2);
    assert_eq!(t.belt_slack_m, 0.0);
    assert!(!t.harness);
    assert_eq!(t.acceptance, None);
    let f = builtin::far25_test2().unwrap();
    assert_eq!(f.acceptance.as_deref(), Some("far25.562:test2"));
}

#[test]
fn mock_rig_flies_the_standard_pulse_and_not_an_impossible_one() {
    let rig = builtin::mock_rig().unwrap();
    assert_eq!(rig.control.rate_hz, 1000.0);
    assert_eq!(rig.control.arm_window_s, 30.0);
    let sled = rig.node("sled").unwrap();
    assert!((sled.heartbeat_timeout_s - 3.0 * sled.heartbeat_period_s).abs() < 1e-12);
    let limits = rig.rig_limits();
    let ok = profile(&standard_pulse(), &limits).unwrap();
    assert!(ok.feasible, "{:?}", ok.failures());
    let cat = catalog();
    let p8 = cat.get("fig17:8").unwrap();
    let bad = profile(&p8.shape, &limits).unwrap();
    assert!(!bad.feasible);
    let f = bad.failures().join("; ");
    assert!(
        f.contains("m of stroke") && f.contains("rig has 10.00 m"),
        "{f}"
    );
    // channels: every simulated output named once, CFC 1000 channels at ≥ 10 kHz
    for c in &rig.channels {
        if c.cfc == sled_config::Cfc::C1000 {
            assert!(c.sample_rate_hz >= 10_000.0, "{}", c.name);
        }
    }
    for name in [
        "front_leg_vertical",
        "rear_leg_vertical",
        "horizontal_seat",
        "belt_load",
        "harness_load",
        "pelvis_accel_x",
        "head_accel_x",
        "head_accel_y",
        "head_accel_z",
        "sled_accel",
    ] {
        assert!(rig.channel(name).is_some(), "{name}");
    }
    let lab = builtin::lab_rig().unwrap();
    assert_eq!(
        lab.can.transport,
        sled_config::Transport::SocketCan {
            interface: "can0".into()
        }
    );
    assert_eq!(lab.can.mode, sled_config::CanMode::Fd);
    assert_eq!(
        (lab.can.bitrate_bps, lab.can.data_bitrate_bps),
        (1e6, Some(5e6))
    );
    // 400 lb of payload is a mass: pound-mass
    assert!((lab.sled.payload_mass_kg - 400.0 * 0.453_592_37).abs() < 1e-9);
    assert!(
        profile(&standard_pulse(), &lab.rig_limits())
            .unwrap()
            .feasible
    );
}

#[test]
fn presets_build_the_simulator_parameters() {
    for letter in ["A", "B", "C"] {
        let p = builtin::seat_preset(letter).unwrap();
        let from_file =
            sled_model::params::SeatParams::from_codes(p.values.iter().map(|(k, v)| (*k, *v)))
                .unwrap_or_else(|e| panic!("{letter}: {e}"));
        let col = Column::from_letter(letter).unwrap();
        assert_eq!(
            from_file,
            sled_model::params::SeatParams::report_column(col),
            "{letter}"
        );
    }
    // a test's overrides reach the parameters
    let t = builtin::standard_test().unwrap();
    let b = builtin::seat_preset("B").unwrap();
    let with = t.seat_with_overrides(&b);
    assert!(
        sled_model::params::SeatParams::from_codes(with.values.iter().map(|(k, v)| (*k, *v)))
            .is_ok()
    );
}
