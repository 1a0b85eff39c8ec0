//! The catalog against real MCAP records: indexed, filtered, kept in step
//! with the files (a new, a changed and a deleted record), and rebuilt from
//! them.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use sled_catalog::{Catalog, CatalogError, Filter, parse_condition};
use sled_record::{Outcome, Peak, RecordOptions, RecordSpec, RecordSummary, Recorder, SignalKind};

fn write(dir: &Path, id: &str, seat: &str, pulse: &str, belt_lbf: f64, abort: bool) -> PathBuf {
    let mut spec = RecordSpec::new(id, 0);
    spec.rig = "mock".into();
    spec.seat = seat.into();
    spec.pulse = pulse.into();
    let rec = Recorder::create(dir, &spec, RecordOptions::default()).unwrap();
    rec.set_summary(&RecordSummary {
        peaks: vec![
            Peak {
                channel: "belt_load".into(),
                kind: SignalKind::Measured,
                value: belt_lbf,
                unit: "lbf".into(),
                time_s: 0.08,
            },
            Peak {
                channel: "belt_load".into(),
                kind: SignalKind::SimLockstep,
                value: belt_lbf * 1.1,
                unit: "lbf".into(),
                time_s: 0.08,
            },
        ],
        notes: [("pulse".to_string(), "pass".to_string())].into(),
    })
    .unwrap();
    let done = if abort {
        rec.finish(Outcome::aborted("operator"))
    } else {
        rec.finish(Outcome::Completed)
    }
    .unwrap();
    done.path
}

fn ids(rows: &[sled_catalog::Row]) -> Vec<&str> {
    rows.iter().map(|r| r.test_id.as_str()).collect()
}

#[test]
fn records_are_indexed_filtered_kept_in_step_and_rebuilt() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write(dir, "t1", "B", "fig17:3", 4800.0, false);
    write(dir, "t2", "B", "fig17:3", 5200.0, false);
    let t3 = write(dir, "t3", "A", "fig17:1", 6100.0, true);
    let mut cat = Catalog::open_sqlite(dir).unwrap();
    let r = cat.sync().unwrap();
    assert_eq!((r.indexed, r.removed, r.unchanged), (3, 0, 0));
    assert!(dir.join(sled_catalog::FILE_NAME).exists());

    let all = cat.list(&Filter::default()).unwrap();
    assert_eq!(ids(&all), ["t1", "t2", "t3"]);
    assert_eq!(all[2].outcome, "aborted");
    assert_eq!(all[0].peaks.len(), 2);
    assert_eq!(
        all[0].ratings.get("pulse").map(String::as_str),
        Some("pass")
    );

    let seat_b = Filter {
        seat: Some("B".into()),
        pulse: Some("fig17:3".into()),
        outcome: Some("completed".into()),
        ..Filter::default()
    }
    .since("2026-01-01")
    .unwrap();
    assert_eq!(ids(&cat.list(&seat_b).unwrap()), ["t1", "t2"]);
    // In the stored unit, and converted from another one (5000 lbf = 22.24 kN).
    let over = |text: &str| Filter {
        peaks: vec![parse_condition(text).unwrap()],
        ..Filter::default()
    };
    assert_eq!(
        ids(&cat.list(&over("belt_load > 5000 lbf")).unwrap()),
        ["t2", "t3"]
    );
    assert_eq!(
        ids(&cat.list(&over("belt_load > 22.24 kN")).unwrap()),
        ["t2", "t3"]
    );
    assert_eq!(
        ids(&cat
            .list(&over("sim.lockstep:belt_load > 5600 lbf"))
            .unwrap()),
        ["t2", "t3"]
    );
    assert_eq!(
        ids(&cat.list(&over("belt_load <= 4800 lbf")).unwrap()),
        ["t1"]
    );
    // Unknown peaks and wrong dimensions are refused, naming what there is.
    let e = cat.list(&over("lap_load > 5 kN")).unwrap_err();
    assert!(matches!(e, CatalogError::UnknownPeak { .. }), "{e}");
    assert!(e.to_string().contains("measured:belt_load"), "{e}");
    let e = cat.list(&over("belt_load > 5 g")).unwrap_err().to_string();
    assert!(e.contains("is a force") || e.contains("force"), "{e}");

    // Nothing changed: nothing re-read.
    let r = cat.sync().unwrap();
    assert_eq!((r.indexed, r.removed, r.unchanged), (0, 0, 3));
    // A deleted record is forgotten, a new one indexed.
    std::fs::remove_file(&t3).unwrap();
    write(dir, "t4", "C", "fig17:3", 3000.0, false);
    let r = cat.sync().unwrap();
    assert_eq!((r.indexed, r.removed, r.unchanged), (1, 1, 2));
    assert_eq!(
        ids(&cat.list(&Filter::default()).unwrap()),
        ["t1", "t2", "t4"]
    );
    // A file that is not a record is reported, not indexed.
    std::fs::write(dir.join("junk.mcap"), b"not a record").unwrap();
    let r = cat.sync().unwrap();
    assert_eq!(r.unreadable.len(), 1);
    std::fs::remove_file(dir.join("junk.mcap")).unwrap();

    // The catalog is only an index: deleted, it is rebuilt from the files.
    drop(cat);
    std::fs::remove_file(dir.join(sled_catalog::FILE_NAME)).unwrap();
    let mut cat = Catalog::open_sqlite(dir).unwrap();
    assert!(cat.list(&Filter::default()).unwrap().is_empty());
    let r = cat.rebuild().unwrap();
    assert_eq!(r.indexed, 3);
    assert_eq!(
        ids(&cat.list(&over("belt_load > 5000 lbf")).unwrap()),
        ["t2"]
    );
}
