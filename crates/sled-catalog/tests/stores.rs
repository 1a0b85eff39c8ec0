//! The catalog against real MCAP records, one suite for every store (a
//! generic function over `Store`, run on SQLite and on PostgreSQL): indexed,
//! filtered, kept in step with the files (a new, a changed and a deleted
//! record), and rebuilt from them; rows round-trip field for field and sort
//! bytewise.
//!
//! The PostgreSQL tests (`mod postgres`) need a server: `SLEDCTL_TEST_POSTGRES`
//! names it (`postgresql:///postgres?user=postgres&host=/tmp/…`). Without it
//! they say they are skipped and pass; `scripts/pg-test` starts a throwaway
//! server and runs them with it, and the test
//! `the_postgres_tests_pass_on_a_throwaway_server` runs that script from the
//! README's test command.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use sled_catalog::{
    Catalog, CatalogError, Filter, PeakRow, Row, SqliteStore, Store, parse_condition,
};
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

/// How a suite reaches one kind of store: a catalog of a directory, and a
/// way to lose everything it holds for that directory.
trait Kind {
    type S: Store;
    fn open(&self, dir: &Path) -> Catalog<Self::S>;
    /// A store of the directory's rows alone (for the store-level suite).
    fn store(&self, dir: &Path) -> Self::S;
    /// Forgets the directory's catalog (the SQLite file deleted, the server's rows dropped).
    fn wipe(&self, dir: &Path);
}

struct Sqlite;

impl Kind for Sqlite {
    type S = SqliteStore;
    fn open(&self, dir: &Path) -> Catalog<SqliteStore> {
        let c = Catalog::open_sqlite(dir).unwrap();
        assert!(dir.join(sled_catalog::FILE_NAME).exists());
        c
    }
    fn store(&self, dir: &Path) -> SqliteStore {
        SqliteStore::open(&dir.join(sled_catalog::FILE_NAME)).unwrap()
    }
    fn wipe(&self, dir: &Path) {
        std::fs::remove_file(dir.join(sled_catalog::FILE_NAME)).unwrap();
    }
}

#[test]
fn sqlite_records_are_indexed_filtered_kept_in_step_and_rebuilt() {
    records_are_indexed_filtered_kept_in_step_and_rebuilt(&Sqlite);
}

#[test]
fn sqlite_rows_round_trip_and_sort_bytewise() {
    rows_round_trip_and_sort_bytewise(&Sqlite);
}

fn records_are_indexed_filtered_kept_in_step_and_rebuilt<K: Kind>(kind: &K) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write(dir, "t1", "B", "fig17:3", 4800.0, false);
    write(dir, "t2", "B", "fig17:3", 5200.0, false);
    let t3 = write(dir, "t3", "A", "fig17:1", 6100.0, true);
    let mut cat = kind.open(dir);
    let r = cat.sync().unwrap();
    assert_eq!((r.indexed, r.removed, r.unchanged), (3, 0, 0));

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
    // On the magnitude, and `!=`.
    assert_eq!(
        ids(&cat.list(&over("|belt_load| >= 5200 lbf")).unwrap()),
        ["t2", "t3"]
    );
    assert_eq!(
        ids(&cat.list(&over("belt_load != 5200 lbf")).unwrap()),
        ["t1", "t3"]
    );
    // Two conditions at once, with a field filter.
    let both = Filter {
        seat: Some("B".into()),
        peaks: vec![
            parse_condition("belt_load > 4000 lbf").unwrap(),
            parse_condition("sim.lockstep:belt_load < 5500 lbf").unwrap(),
        ],
        ..Filter::default()
    };
    assert_eq!(ids(&cat.list(&both).unwrap()), ["t1"]);
    let none = Filter {
        outcome: Some("truncated".into()),
        ..Filter::default()
    };
    assert!(cat.list(&none).unwrap().is_empty());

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
    kind.wipe(dir);
    let mut cat = kind.open(dir);
    assert!(cat.list(&Filter::default()).unwrap().is_empty());
    let r = cat.rebuild().unwrap();
    assert_eq!(r.indexed, 3);
    assert_eq!(
        ids(&cat.list(&over("belt_load > 5000 lbf")).unwrap()),
        ["t2"]
    );
}

/// A synthetic row of `dir`, every field set (and some awkward ones).
fn row(dir: &Path, id: &str, date: &str, seat: &str, belt_lbf: f64) -> Row {
    let peak = |channel: &str, kind: &str, value: f64, unit: &str, si: f64| PeakRow {
        channel: channel.into(),
        kind: kind.into(),
        value,
        unit: unit.into(),
        value_si: si,
        time_s: 0.08,
    };
    Row {
        path: dir.join(format!("{id}.mcap")).to_string_lossy().to_string(),
        file_bytes: 2_000_000_000_000,
        mtime_ns: -5,
        test_id: id.into(),
        started_utc: format!("{date}T10:00:00.000Z"),
        date: date.into(),
        rig: "mock".into(),
        seat: seat.into(),
        dummy: "FAA Hybrid III 50th, 170 lb".into(),
        pulse: "fig17:3".into(),
        outcome: "aborted".into(),
        reason: "operator: \"stop\"; it's late".into(),
        lost_messages: if seat == "A" { None } else { Some(7) },
        ratings: [
            ("pulse".to_string(), "pass".to_string()),
            ("hic".to_string(), "312 (limit 1000)".to_string()),
        ]
        .into(),
        sensors: vec!["BLT-7731".into(), "ACC-51001".into()],
        peaks: vec![
            peak(
                "belt_load",
                "measured",
                belt_lbf,
                "lbf",
                belt_lbf * 4.448_221_615_260_5,
            ),
            peak(
                "belt_load",
                "sim.lockstep",
                -belt_lbf,
                "lbf",
                -belt_lbf * 4.448_221_615_260_5,
            ),
            // A unit the catalog does not know: kept, never matched by a comparison.
            peak("odd", "measured", 3.0, "furlong", f64::NAN),
        ],
    }
}

/// What a row is, with NaN made comparable.
fn plain(r: &Row) -> String {
    format!("{r:?}").replace("NaN", "nan")
}

fn rows_round_trip_and_sort_bytewise<K: Kind>(kind: &K) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut store = kind.store(dir);
    // Same day: sorted by start time, then test id, bytewise (`T` before `a`
    // before `t`, whatever the server's locale).
    let rows = [
        row(dir, "T0", "2026-03-01", "B", 5100.0),
        row(dir, "a1", "2026-03-01", "B", 4900.0),
        row(dir, "t1", "2026-03-01", "A", 6000.0),
        row(dir, "b2", "2025-12-31", "B", 5200.0),
    ];
    for r in rows.iter().rev() {
        store.upsert(r).unwrap();
    }
    let all = store.query(&Filter::default()).unwrap();
    assert_eq!(ids(&all), ["b2", "T0", "a1", "t1"]);
    // Every field comes back as it went in (peaks in their order, the
    // unknown unit's SI value as NaN, no lost-message count as none).
    for got in &all {
        let want = rows.iter().find(|r| r.test_id == got.test_id).unwrap();
        assert_eq!(plain(got), plain(want));
        assert_eq!(got.mtime_ns, want.mtime_ns);
    }
    // Replacing a row replaces its peaks too.
    let mut again = rows[0].clone();
    again.peaks.truncate(1);
    again.outcome = "completed".into();
    store.upsert(&again).unwrap();
    let f = Filter {
        outcome: Some("completed".into()),
        ..Filter::default()
    };
    let got = store.query(&f).unwrap();
    assert_eq!(ids(&got), ["T0"]);
    assert_eq!(got[0].peaks.len(), 1);
    let since = Filter::default().since("2026-01-01").unwrap();
    assert_eq!(ids(&store.query(&since).unwrap()), ["T0", "a1", "t1"]);
    let f = Filter {
        // The store compares SI values; the unknown unit's is NULL/NaN.
        peaks: vec![parse_condition("odd > -1e30 m").unwrap()],
        ..Filter::default()
    };
    assert!(store.query(&f).unwrap().is_empty(), "NaN never matches");
    assert_eq!(
        store.peak_names().unwrap(),
        [
            ("measured:belt_load".to_string(), "lbf".to_string()),
            ("measured:odd".to_string(), "furlong".to_string()),
            ("sim.lockstep:belt_load".to_string(), "lbf".to_string()),
        ]
    );
    let mut known: Vec<String> = store.known().unwrap().into_iter().map(|k| k.0).collect();
    known.sort();
    assert_eq!(known.len(), 4);
    assert!(
        store
            .known()
            .unwrap()
            .iter()
            .all(|(_, b, m)| *b == 2_000_000_000_000 && *m == -5)
    );
    store.remove(&rows[1].path).unwrap();
    assert_eq!(
        ids(&store.query(&Filter::default()).unwrap()),
        ["b2", "T0", "t1"]
    );
    store.clear().unwrap();
    assert!(store.query(&Filter::default()).unwrap().is_empty());
    assert!(store.peak_names().unwrap().is_empty());
}

/// The PostgreSQL store, on the server `SLEDCTL_TEST_POSTGRES` names.
mod postgres {
    use super::*;
    use sled_catalog::PgStore;

    const VAR: &str = "SLEDCTL_TEST_POSTGRES";

    /// The server's URL, or `None` after saying the test is skipped.
    fn server(test: &str) -> Option<String> {
        match std::env::var(VAR) {
            Ok(url) if !url.trim().is_empty() => Some(url),
            _ => {
                eprintln!(
                    "SKIPPED {test}: {VAR} is not set (no PostgreSQL server); scripts/pg-test starts a throwaway server and runs these tests with it"
                );
                None
            }
        }
    }

    struct Pg(String);

    impl Kind for Pg {
        type S = PgStore;
        fn open(&self, dir: &Path) -> Catalog<PgStore> {
            Catalog::open_postgres(dir, &self.0).unwrap()
        }
        fn store(&self, dir: &Path) -> PgStore {
            PgStore::connect(&self.0, &dir.to_string_lossy()).unwrap()
        }
        fn wipe(&self, dir: &Path) {
            let abs = std::fs::canonicalize(dir).unwrap();
            self.store(&abs).clear().unwrap();
        }
    }

    #[test]
    fn records_are_indexed_filtered_kept_in_step_and_rebuilt() {
        if let Some(url) = server("postgres::records_are_indexed_filtered_kept_in_step_and_rebuilt")
        {
            super::records_are_indexed_filtered_kept_in_step_and_rebuilt(&Pg(url));
        }
    }

    #[test]
    fn rows_round_trip_and_sort_bytewise() {
        if let Some(url) = server("postgres::rows_round_trip_and_sort_bytewise") {
            super::rows_round_trip_and_sort_bytewise(&Pg(url));
        }
    }

    /// Two directories on one server are two catalogs: a sync or a rebuild of
    /// one never forgets the other's records.
    #[test]
    fn each_directory_is_its_own_catalog_on_the_server() {
        let Some(url) = server("postgres::each_directory_is_its_own_catalog_on_the_server") else {
            return;
        };
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        write(a.path(), "a1", "B", "fig17:3", 5000.0, false);
        write(b.path(), "b1", "B", "fig17:3", 5000.0, false);
        write(b.path(), "b2", "C", "fig17:3", 5000.0, false);
        let mut ca = Catalog::open_postgres(a.path(), &url).unwrap();
        let mut cb = Catalog::open_postgres(b.path(), &url).unwrap();
        assert_eq!(ca.sync().unwrap().indexed, 1);
        assert_eq!(cb.sync().unwrap().indexed, 2);
        assert_eq!(ca.rebuild().unwrap().indexed, 1);
        assert_eq!(ids(&cb.list(&Filter::default()).unwrap()), ["b1", "b2"]);
        assert_eq!(ids(&ca.list(&Filter::default()).unwrap()), ["a1"]);
        // The rows' paths are absolute: another analyst's view of the same directory.
        let rows = cb.list(&Filter::default()).unwrap();
        assert!(
            rows.iter().all(|r| Path::new(&r.path).is_absolute()),
            "{rows:?}"
        );
        assert!(
            cb.store().location().contains("records of /"),
            "{}",
            cb.store().location()
        );
    }

    #[test]
    fn an_unreachable_server_is_a_clear_error() {
        // Always runs: nothing listens on a socket in an empty directory.
        let tmp = tempfile::tempdir().unwrap();
        let url = format!(
            "postgresql:///sledctl?user=lab&password=hunter2&host={}",
            tmp.path().display()
        );
        let e = Catalog::open_postgres(tmp.path(), &url).unwrap_err();
        let text = format!("{e}");
        assert!(
            text.contains("the catalog postgresql:///sledctl") && text.contains("connecting"),
            "{text}"
        );
        assert!(!text.contains("hunter2"), "{text}");
    }
}

/// Runs the PostgreSQL tests above against a real server from the README's
/// test command: `scripts/pg-test` (Debian's `postgresql`, installed if
/// missing and possible) starts a throwaway cluster, runs this test binary's
/// `postgres::` tests with `SLEDCTL_TEST_POSTGRES` set, and removes it. Where
/// PostgreSQL cannot be installed the script says so and this passes, saying
/// the tests were skipped.
#[test]
fn the_postgres_tests_pass_on_a_throwaway_server() {
    sled_testkit::run_postgres_tests_of_this_binary(4);
}
