//! `log list` on a catalog of 1,000 synthetic records: the filter of the
//! issue (`--seat B --pulse fig17:3 --since 2026-01-01 --outcome completed
//! --where "belt_load > 5000 lbf"`) and the whole list, on SQLite and, when
//! `SLEDCTL_TEST_POSTGRES` names a server, on PostgreSQL. Run:
//! `cargo bench -p sled-catalog --bench list`, or against a throwaway server
//! `scripts/pg-test cargo bench -p sled-catalog --bench list`.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use sled_catalog::{Catalog, Filter, PeakRow, PgStore, Row, SqliteStore, Store, parse_condition};

fn rows(n: usize) -> Vec<Row> {
    (0..n)
        .map(|i| {
            let belt = 3000.0 + (i * 37 % 4000) as f64;
            let peak = |channel: &str, kind: &str, v: f64, unit: &str, si: f64| PeakRow {
                channel: channel.into(),
                kind: kind.into(),
                value: v,
                unit: unit.into(),
                value_si: si,
                time_s: 0.08,
            };
            Row {
                path: format!("logs/test-{i:04}.mcap"),
                file_bytes: 2_000_000,
                mtime_ns: i as i64,
                test_id: format!("test-{i:04}"),
                started_utc: format!("2026-{:02}-{:02}T10:00:00.000Z", i % 12 + 1, i % 28 + 1),
                date: format!("2026-{:02}-{:02}", i % 12 + 1, i % 28 + 1),
                rig: "mock".into(),
                seat: ["A", "B", "C"][i % 3].into(),
                dummy: "FAA Hybrid III".into(),
                pulse: format!("fig17:{}", i % 5 + 1),
                outcome: if i % 10 == 0 { "aborted" } else { "completed" }.into(),
                reason: String::new(),
                lost_messages: Some(0),
                ratings: Default::default(),
                sensors: vec!["BLT-7731".into(), "ACC-51001".into()],
                peaks: ["measured", "sim.lockstep", "sim.prediction"]
                    .iter()
                    .flat_map(|k| {
                        [
                            peak("belt_load", k, belt, "lbf", belt * 4.448_221_615_260_5),
                            peak("pelvis_accel_x", k, 30.0, "g", 30.0 * 9.806_65),
                            peak("front_leg_vertical", k, 2000.0, "lbf", 8896.0),
                        ]
                    })
                    .collect(),
            }
        })
        .collect()
}

fn the_filter() -> Filter {
    Filter {
        seat: Some("B".into()),
        pulse: Some("fig17:3".into()),
        outcome: Some("completed".into()),
        peaks: vec![parse_condition("belt_load > 5000 lbf").unwrap()],
        ..Filter::default()
    }
    .since("2026-01-01")
    .unwrap()
}

fn bench_catalog<S: Store>(c: &mut Criterion, store: &str, cat: &Catalog<S>) {
    let filter = the_filter();
    let n = cat.list(&filter).unwrap().len();
    assert!(n > 0);
    assert_eq!(cat.list(&Filter::default()).unwrap().len(), 1000);
    c.bench_function(
        &format!("log list ({store}): 1000 records, seat+pulse+since+outcome+where ({n} rows)"),
        |b| b.iter(|| cat.list(&filter).unwrap()),
    );
    c.bench_function(&format!("log list ({store}): 1000 records, all"), |b| {
        b.iter(|| cat.list(&Filter::default()).unwrap())
    });
}

fn bench(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let mut store = SqliteStore::open(&tmp.path().join(sled_catalog::FILE_NAME)).unwrap();
    store.upsert_all(&rows(1000)).unwrap();
    bench_catalog(c, "SQLite", &Catalog::new(tmp.path(), store));
    match std::env::var("SLEDCTL_TEST_POSTGRES") {
        Ok(url) => {
            let dir = tmp.path().join("pg");
            std::fs::create_dir(&dir).unwrap();
            let mut store = PgStore::connect(&url, &dir.to_string_lossy()).unwrap();
            store.clear().unwrap();
            store.upsert_all(&rows(1000)).unwrap();
            bench_catalog(c, "PostgreSQL", &Catalog::new(&dir, store));
        }
        Err(_) => eprintln!(
            "PostgreSQL SKIPPED: SLEDCTL_TEST_POSTGRES is not set; run `scripts/pg-test cargo bench -p sled-catalog --bench list` for both stores"
        ),
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
