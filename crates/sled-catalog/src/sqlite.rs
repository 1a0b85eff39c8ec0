//! The SQLite store: `records` (one row per record file) and `peaks` (one
//! row per recorded peak, its value in the recorded unit and in SI), with
//! indexes on what `log list` filters.

use std::path::{Path, PathBuf};

use rusqlite::{Connection, params, params_from_iter};

use crate::Store;
use crate::error::{CatalogError, Result};
use crate::filter::Filter;
use crate::row::{PeakRow, Row, ratings_of, ratings_text, sensors_of, sensors_text};
use crate::sql::{Arg, ORDER_BY};

/// Bumped when the tables change: an older catalog is rebuilt from the files.
const SCHEMA_VERSION: i64 = 1;

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS records (
    path TEXT PRIMARY KEY,
    file_bytes INTEGER NOT NULL,
    mtime_ns INTEGER NOT NULL,
    test_id TEXT NOT NULL,
    started_utc TEXT NOT NULL,
    date TEXT NOT NULL,
    rig TEXT NOT NULL,
    seat TEXT NOT NULL,
    dummy TEXT NOT NULL,
    pulse TEXT NOT NULL,
    outcome TEXT NOT NULL,
    reason TEXT NOT NULL,
    lost_messages INTEGER,
    ratings TEXT NOT NULL,
    sensors TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS peaks (
    path TEXT NOT NULL REFERENCES records(path) ON DELETE CASCADE,
    kind TEXT NOT NULL,
    channel TEXT NOT NULL,
    value REAL NOT NULL,
    unit TEXT NOT NULL,
    value_si REAL,
    time_s REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS peaks_by_name ON peaks(channel, kind, value_si);
CREATE INDEX IF NOT EXISTS peaks_by_path ON peaks(path);
CREATE INDEX IF NOT EXISTS records_by_date ON records(date, test_id);
";

/// The catalog in an SQLite file.
#[derive(Debug)]
pub struct SqliteStore {
    path: PathBuf,
    conn: Connection,
}

impl SqliteStore {
    /// Opens (or creates) the catalog file.
    pub fn open(path: &Path) -> Result<Self> {
        let db = |action| {
            let path = path.to_path_buf();
            move |source| CatalogError::Db {
                path,
                action,
                source,
            }
        };
        let conn = Connection::open(path).map_err(db("opening"))?;
        let version: i64 = conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(db("reading the schema version"))?;
        if version != SCHEMA_VERSION {
            // Only an index: drop what an older version wrote and start again.
            conn.execute_batch("DROP TABLE IF EXISTS peaks; DROP TABLE IF EXISTS records;")
                .map_err(db("dropping an old schema"))?;
        }
        conn.execute_batch(SCHEMA)
            .map_err(db("creating the tables"))?;
        conn.execute_batch(&format!(
            "PRAGMA user_version = {SCHEMA_VERSION}; PRAGMA foreign_keys = ON;"
        ))
        .map_err(db("setting the schema version"))?;
        Ok(SqliteStore {
            path: path.to_path_buf(),
            conn,
        })
    }

    fn err(&self, action: &'static str) -> impl FnOnce(rusqlite::Error) -> CatalogError + '_ {
        move |source| CatalogError::Db {
            path: self.path.clone(),
            action,
            source,
        }
    }

    /// Adds many rows in one transaction (the benchmark's synthetic catalog).
    pub fn upsert_all(&mut self, rows: &[Row]) -> Result<()> {
        let path = self.path.clone();
        let db = |action| {
            let path = path.clone();
            move |source| CatalogError::Db {
                path,
                action,
                source,
            }
        };
        let tx = self
            .conn
            .transaction()
            .map_err(db("starting a transaction"))?;
        for r in rows {
            upsert_in(&tx, r).map_err(db("writing a record's row"))?;
        }
        tx.commit().map_err(db("committing"))
    }
}

fn upsert_in(conn: &Connection, r: &Row) -> rusqlite::Result<()> {
    conn.execute("DELETE FROM peaks WHERE path = ?1", params![r.path])?;
    conn.execute(
        "INSERT OR REPLACE INTO records (path, file_bytes, mtime_ns, test_id, started_utc, date, rig, seat, dummy, pulse, outcome, reason, lost_messages, ratings, sensors)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)",
        params![
            r.path,
            r.file_bytes as i64,
            r.mtime_ns,
            r.test_id,
            r.started_utc,
            r.date,
            r.rig,
            r.seat,
            r.dummy,
            r.pulse,
            r.outcome,
            r.reason,
            r.lost_messages.map(|n| n as i64),
            ratings_text(r),
            sensors_text(r),
        ],
    )?;
    let mut ins = conn.prepare_cached(
        "INSERT INTO peaks (path, kind, channel, value, unit, value_si, time_s) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
    )?;
    for p in &r.peaks {
        let si = p.value_si.is_finite().then_some(p.value_si);
        ins.execute(params![
            r.path, p.kind, p.channel, p.value, p.unit, si, p.time_s
        ])?;
    }
    Ok(())
}

impl Store for SqliteStore {
    fn known(&self) -> Result<Vec<(String, u64, i64)>> {
        let mut st = self
            .conn
            .prepare("SELECT path, file_bytes, mtime_ns FROM records")
            .map_err(self.err("listing the records"))?;
        let rows = st
            .query_map([], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, i64>(1)? as u64,
                    r.get(2)?,
                ))
            })
            .and_then(Iterator::collect)
            .map_err(self.err("listing the records"))?;
        Ok(rows)
    }

    fn upsert(&mut self, row: &Row) -> Result<()> {
        self.upsert_all(std::slice::from_ref(row))
    }

    fn remove(&mut self, path: &str) -> Result<()> {
        self.conn
            .execute("DELETE FROM peaks WHERE path = ?1", params![path])
            .and_then(|_| {
                self.conn
                    .execute("DELETE FROM records WHERE path = ?1", params![path])
            })
            .map(|_| ())
            .map_err(self.err("forgetting a record"))
    }

    fn clear(&mut self) -> Result<()> {
        self.conn
            .execute_batch("DELETE FROM peaks; DELETE FROM records;")
            .map_err(self.err("clearing"))
    }

    fn query(&self, f: &Filter) -> Result<Vec<Row>> {
        let mut sql = String::from(
            "SELECT path, file_bytes, mtime_ns, test_id, started_utc, date, rig, seat, dummy, pulse, outcome, reason, lost_messages, ratings, sensors FROM records r WHERE 1=1",
        );
        let (conditions, args) =
            crate::sql::conditions(f, "peaks", "p.path = r.path", || "?".to_string());
        sql.push_str(&conditions);
        let args: Vec<rusqlite::types::Value> = args
            .into_iter()
            .map(|a| match a {
                Arg::Text(t) => t.into(),
                Arg::Real(v) => v.into(),
            })
            .collect();
        sql.push_str(ORDER_BY);
        let mut st = self.conn.prepare(&sql).map_err(self.err("filtering"))?;
        let mut rows: Vec<Row> = st
            .query_map(params_from_iter(args), |r| {
                let ratings: String = r.get(13)?;
                let sensors: String = r.get(14)?;
                Ok(Row {
                    path: r.get(0)?,
                    file_bytes: r.get::<_, i64>(1)? as u64,
                    mtime_ns: r.get(2)?,
                    test_id: r.get(3)?,
                    started_utc: r.get(4)?,
                    date: r.get(5)?,
                    rig: r.get(6)?,
                    seat: r.get(7)?,
                    dummy: r.get(8)?,
                    pulse: r.get(9)?,
                    outcome: r.get(10)?,
                    reason: r.get(11)?,
                    lost_messages: r.get::<_, Option<i64>>(12)?.map(|n| n as u64),
                    ratings: ratings_of(&ratings),
                    sensors: sensors_of(&sensors),
                    peaks: Vec::new(),
                })
            })
            .and_then(Iterator::collect)
            .map_err(self.err("filtering"))?;
        let mut peaks = self
            .conn
            .prepare_cached(
                "SELECT kind, channel, value, unit, value_si, time_s FROM peaks WHERE path = ?1 ORDER BY rowid",
            )
            .map_err(self.err("reading peaks"))?;
        for row in &mut rows {
            row.peaks = peaks
                .query_map(params![row.path], |r| {
                    Ok(PeakRow {
                        kind: r.get(0)?,
                        channel: r.get(1)?,
                        value: r.get(2)?,
                        unit: r.get(3)?,
                        value_si: r.get::<_, Option<f64>>(4)?.unwrap_or(f64::NAN),
                        time_s: r.get(5)?,
                    })
                })
                .and_then(Iterator::collect)
                .map_err(self.err("reading peaks"))?;
        }
        Ok(rows)
    }

    fn location(&self) -> String {
        self.path.display().to_string()
    }

    fn peak_names(&self) -> Result<Vec<(String, String)>> {
        let mut st = self
            .conn
            .prepare("SELECT kind || ':' || channel, min(unit) FROM peaks GROUP BY kind, channel ORDER BY 1")
            .map_err(self.err("listing the peaks"))?;
        let names = st
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
            .and_then(Iterator::collect)
            .map_err(self.err("listing the peaks"))?;
        Ok(names)
    }
}
