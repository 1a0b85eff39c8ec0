//! Replay: the recorded lockstep simulation reproduced from the record, a
//! what-if with other parameters, and a truncated record.
#![allow(clippy::unwrap_used)]

mod common;

use sled_report::fixture::truncated_copy;
use sled_report::replay::replay;
use sled_report::sim::SimSetup;
use sled_report::{ReportOptions, Shot};

#[test]
fn replay_reproduces_the_recorded_lockstep_peaks() {
    let fixture = common::standard();
    let shot = Shot::open(&fixture.path).unwrap();
    let setup = SimSetup::from_shot(&shot).unwrap();
    assert!(
        setup.source.contains("sledctl.scenario"),
        "{}",
        setup.source
    );
    assert_eq!(setup.params, fixture.nominal.params);
    let (r, report) = replay(&shot, &setup, &ReportOptions::default(), None).unwrap();
    assert_eq!(r.peaks.len(), 10);
    for p in &r.peaks {
        let (rec, rep) = (p.recorded.unwrap(), p.replayed.unwrap());
        if rec.value == 0.0 {
            assert_eq!(rep.value, 0.0, "{}", p.name);
            continue;
        }
        let d = p.difference_pct.unwrap();
        assert!(
            d.abs() <= 0.1,
            "{}: recorded {} replayed {} ({d} %)",
            p.name,
            rec.value,
            rep.value
        );
        assert!((rec.time_s - rep.time_s).abs() < 1e-9, "{}", p.name);
    }
    assert!(r.max_peak_difference_pct.unwrap() <= 0.1);
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    // Re-scored against the replay like the report against the lockstep run.
    let belt = r.channels.iter().find(|c| c.name == "belt_load").unwrap();
    assert_eq!(belt.lockstep.as_ref().unwrap().simulation, "replay");
    assert!(report.figures.iter().any(|f| f.id == "fig13_belt_load"));
}

#[test]
fn replay_from_the_attached_files_when_the_scenario_is_missing() {
    let fixture = common::standard();
    let mut shot = Shot::open(&fixture.path).unwrap();
    shot.scenario = None;
    let setup = SimSetup::from_shot(&shot).unwrap();
    assert!(setup.source.contains("test.toml"), "{}", setup.source);
    assert_eq!(setup.params, fixture.nominal.params);
    let (r, _) = replay(&shot, &setup, &ReportOptions::default(), None).unwrap();
    assert!(r.max_peak_difference_pct.unwrap() <= 0.1);
}

#[test]
fn a_what_if_changes_the_loads_and_the_scores() {
    let fixture = common::standard();
    let shot = Shot::open(&fixture.path).unwrap();
    let base = SimSetup::from_shot(&shot).unwrap();
    let (same, _) = replay(&shot, &base, &ReportOptions::default(), None).unwrap();
    // The "real" belt was 8 % stiffer and the limiter 3 % higher: set them so.
    let cab1 = base.params.code("CAB1").unwrap();
    let ra = fixture
        .truth
        .scenario
        .load_limiter
        .lbf(&fixture.truth.params);
    let what_if = base
        .clone()
        .with_override(&format!("CAB1={}", cab1 * 1.08))
        .unwrap()
        .with_override(&format!("RA={ra} lbf"))
        .unwrap();
    assert_eq!(what_if.changes.len(), 2);
    let (changed, _) = replay(&shot, &what_if, &ReportOptions::default(), None).unwrap();
    let horizontal = |r: &sled_report::replay::ReplayReport| {
        r.peaks
            .iter()
            .find(|p| p.name == "horizontal_seat")
            .unwrap()
            .replayed
            .unwrap()
            .value
    };
    assert!(
        (horizontal(&changed) - ra).abs() < 1.0,
        "{}",
        horizontal(&changed)
    );
    assert!((horizontal(&same) - 5660.0).abs() < 1.0);
    // Closer to the truth, so the measured peaks are matched better.
    let diff = |r: &sled_report::replay::ReplayReport, name: &str| {
        r.channels
            .iter()
            .find(|c| c.name == name)
            .and_then(|c| c.lockstep.as_ref())
            .and_then(|c| c.peak_difference_pct)
            .unwrap()
            .abs()
    };
    for name in ["horizontal_seat", "belt_load"] {
        assert!(
            diff(&changed, name) < diff(&same, name),
            "{name}: {} vs {}",
            diff(&changed, name),
            diff(&same, name)
        );
    }
    assert_eq!(changed.setup.changes[0].code, "CAB1");
    // A different seat preset replaces every code.
    let seat_a = sled_config::builtin::seat_preset("A").unwrap();
    let other = base.with_seat(&seat_a).unwrap();
    assert!(!other.changes.is_empty() && other.seat == "A");
}

#[test]
fn replay_of_a_truncated_record_says_what_was_missing() {
    let fixture = common::standard();
    let cut = truncated_copy(&fixture.path, 0.5, &common::scratch("replay-cut")).unwrap();
    let shot = Shot::open(&cut).unwrap();
    let setup = SimSetup::from_shot(&shot).unwrap();
    let (r, _) = replay(&shot, &setup, &ReportOptions::default(), None).unwrap();
    assert_eq!(r.ending, "truncated");
    assert!(r.replayed.end_s < fixture.end_s, "{:?}", r.replayed);
    assert!(
        r.notes.iter().any(|n| n.contains("truncated")),
        "{:?}",
        r.notes
    );
    // Over the span both cover, the recovered lockstep rows are still reproduced.
    for p in r
        .peaks
        .iter()
        .filter(|p| p.recorded.is_some_and(|x| x.value != 0.0))
    {
        assert!(p.difference_pct.unwrap().abs() <= 0.1, "{p:?}");
    }
}
