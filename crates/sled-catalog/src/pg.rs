//! The PostgreSQL store, for a lab whose rigs and analysts share one catalog
//! server (`--catalog postgres://…`, or `[catalog] url` in the rig file).
//!
//! Tables `sledctl_records` and `sledctl_peaks`, as in the SQLite store, with
//! one more key column: `dir`, the records' directory (absolute). Each
//! directory is its own catalog on the server: a sync or a rebuild of one
//! never forgets another's records, and a `log list` of a directory lists
//! its records, as the SQLite file beside them would. Text columns compare
//! and sort bytewise (`COLLATE "C"`, SQLite's order), whatever the server's
//! locale. The tables are created on first use, under an advisory lock so
//! that clients starting together do not race; an older schema is dropped
//! and rebuilt from the files (the catalog is only an index).
//!
//! The client is the synchronous `postgres` crate, without TLS: a server
//! on the lab's network or this machine. The URL's password is never
//! shown in a message.

use std::cell::RefCell;
use std::collections::HashMap;
use std::str::FromStr;
use std::time::Duration;

use postgres::types::ToSql;
use postgres::{Client, NoTls};

use crate::Store;
use crate::error::{CatalogError, Result};
use crate::filter::Filter;
use crate::row::{PeakRow, Row, ratings_of, ratings_text, sensors_of, sensors_text};
use crate::sql::{Arg, ORDER_BY};

/// Bumped when the tables change: an older catalog is dropped and rebuilt.
const SCHEMA_VERSION: i32 = 1;

/// The key of the advisory lock the schema is created under ("sledctl" in ASCII).
const SCHEMA_LOCK: i64 = 0x0073_6c65_6463_746c;

/// How long to wait for the server before giving up.
const CONNECT_TIMEOUT_S: u64 = 10;

const SCHEMA: &str = r#"
CREATE TABLE IF NOT EXISTS sledctl_records (
    dir TEXT COLLATE "C" NOT NULL,
    path TEXT COLLATE "C" NOT NULL,
    file_bytes BIGINT NOT NULL,
    mtime_ns BIGINT NOT NULL,
    test_id TEXT COLLATE "C" NOT NULL,
    started_utc TEXT COLLATE "C" NOT NULL,
    date TEXT COLLATE "C" NOT NULL,
    rig TEXT COLLATE "C" NOT NULL,
    seat TEXT COLLATE "C" NOT NULL,
    dummy TEXT COLLATE "C" NOT NULL,
    pulse TEXT COLLATE "C" NOT NULL,
    outcome TEXT COLLATE "C" NOT NULL,
    reason TEXT NOT NULL,
    lost_messages BIGINT,
    ratings TEXT NOT NULL,
    sensors TEXT NOT NULL,
    PRIMARY KEY (dir, path)
);
CREATE TABLE IF NOT EXISTS sledctl_peaks (
    dir TEXT COLLATE "C" NOT NULL,
    path TEXT COLLATE "C" NOT NULL,
    seq INTEGER NOT NULL,
    kind TEXT COLLATE "C" NOT NULL,
    channel TEXT COLLATE "C" NOT NULL,
    value DOUBLE PRECISION NOT NULL,
    unit TEXT COLLATE "C" NOT NULL,
    value_si DOUBLE PRECISION,
    time_s DOUBLE PRECISION NOT NULL,
    PRIMARY KEY (dir, path, seq),
    FOREIGN KEY (dir, path) REFERENCES sledctl_records (dir, path) ON DELETE CASCADE
);
CREATE INDEX IF NOT EXISTS sledctl_peaks_by_name ON sledctl_peaks (dir, channel, kind, value_si);
CREATE INDEX IF NOT EXISTS sledctl_records_by_date ON sledctl_records (dir, date, test_id);
CREATE TABLE IF NOT EXISTS sledctl_schema (version INTEGER NOT NULL);
"#;

const DROP: &str = "DROP TABLE IF EXISTS sledctl_peaks; DROP TABLE IF EXISTS sledctl_records; DROP TABLE IF EXISTS sledctl_schema;";

/// `url` with its password (if any) replaced by `***`, for messages.
pub fn redacted(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    let (auth, host) = match rest.rsplit_once('@') {
        Some((a, h)) => (Some(a), h),
        None => (None, rest),
    };
    let auth = auth.map(|a| match a.split_once(':') {
        Some((user, _)) => format!("{user}:***@"),
        None => format!("{a}@"),
    });
    let mut out = format!("{scheme}://{}{host}", auth.unwrap_or_default());
    // `?password=…` in the query too.
    if let Some(q) = out.find("password=") {
        let end = out[q..].find('&').map_or(out.len(), |e| q + e);
        out.replace_range(q + "password=".len()..end, "***");
    }
    out
}

/// The catalog of one directory on a PostgreSQL server.
pub struct PgStore {
    /// The URL without its password.
    url: String,
    /// The records' directory: this catalog's rows on the server.
    dir: String,
    client: RefCell<Client>,
}

impl std::fmt::Debug for PgStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PgStore")
            .field("url", &self.url)
            .field("dir", &self.dir)
            .finish_non_exhaustive()
    }
}

impl PgStore {
    /// Connects to the server at `url` (creating the tables on first use)
    /// for the catalog of the records in `dir` (its absolute path is the key).
    pub fn connect(url: &str, dir: &str) -> Result<Self> {
        let shown = redacted(url);
        let mut config = postgres::Config::from_str(url).map_err(|source| CatalogError::Pg {
            url: shown.clone(),
            action: "reading the URL",
            source,
        })?;
        config.connect_timeout(Duration::from_secs(CONNECT_TIMEOUT_S));
        if config.get_application_name().is_none() {
            config.application_name("sledctl");
        }
        let client = config.connect(NoTls).map_err(|source| CatalogError::Pg {
            url: shown.clone(),
            action: "connecting",
            source,
        })?;
        let store = PgStore {
            url: shown,
            dir: dir.to_string(),
            client: RefCell::new(client),
        };
        store.create_schema()?;
        Ok(store)
    }

    fn err(&self, action: &'static str) -> impl FnOnce(postgres::Error) -> CatalogError + '_ {
        move |source| CatalogError::Pg {
            url: self.url.clone(),
            action,
            source,
        }
    }

    fn create_schema(&self) -> Result<()> {
        let mut c = self.client.borrow_mut();
        let mut tx = c
            .transaction()
            .map_err(self.err("starting a transaction"))?;
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&SCHEMA_LOCK])
            .map_err(self.err("locking the schema"))?;
        let exists: bool = tx
            .query_one("SELECT to_regclass('sledctl_schema') IS NOT NULL", &[])
            .map_err(self.err("looking for the tables"))?
            .get(0);
        let version: Option<i32> = if exists {
            tx.query_opt("SELECT version FROM sledctl_schema LIMIT 1", &[])
                .map_err(self.err("reading the schema version"))?
                .map(|r| r.get(0))
        } else {
            None
        };
        if version != Some(SCHEMA_VERSION) {
            tx.batch_execute(DROP)
                .map_err(self.err("dropping an old schema"))?;
            tx.batch_execute(SCHEMA)
                .map_err(self.err("creating the tables"))?;
            tx.execute(
                "INSERT INTO sledctl_schema (version) VALUES ($1)",
                &[&SCHEMA_VERSION],
            )
            .map_err(self.err("writing the schema version"))?;
        }
        tx.commit().map_err(self.err("creating the tables"))
    }

    /// Adds many rows in one transaction (the benchmark's synthetic catalog).
    pub fn upsert_all(&mut self, rows: &[Row]) -> Result<()> {
        let mut c = self.client.borrow_mut();
        let mut tx = c
            .transaction()
            .map_err(self.err("starting a transaction"))?;
        let del = tx
            .prepare("DELETE FROM sledctl_records WHERE dir = $1 AND path = $2")
            .map_err(self.err("writing a record's row"))?;
        let ins = tx
            .prepare(
                "INSERT INTO sledctl_records (dir, path, file_bytes, mtime_ns, test_id, started_utc, date, rig, seat, dummy, pulse, outcome, reason, lost_messages, ratings, sensors)
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16)",
            )
            .map_err(self.err("writing a record's row"))?;
        let peak = tx
            .prepare(
                "INSERT INTO sledctl_peaks (dir, path, seq, kind, channel, value, unit, value_si, time_s) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9)",
            )
            .map_err(self.err("writing a record's peaks"))?;
        for r in rows {
            tx.execute(&del, &[&self.dir, &r.path])
                .map_err(self.err("writing a record's row"))?;
            let bytes = r.file_bytes as i64;
            let lost = r.lost_messages.map(|n| n as i64);
            let (ratings, sensors) = (ratings_text(r), sensors_text(r));
            tx.execute(
                &ins,
                &[
                    &self.dir,
                    &r.path,
                    &bytes,
                    &r.mtime_ns,
                    &r.test_id,
                    &r.started_utc,
                    &r.date,
                    &r.rig,
                    &r.seat,
                    &r.dummy,
                    &r.pulse,
                    &r.outcome,
                    &r.reason,
                    &lost,
                    &ratings,
                    &sensors,
                ],
            )
            .map_err(self.err("writing a record's row"))?;
            for (seq, p) in r.peaks.iter().enumerate() {
                let seq = seq as i32;
                let si = p.value_si.is_finite().then_some(p.value_si);
                tx.execute(
                    &peak,
                    &[
                        &self.dir, &r.path, &seq, &p.kind, &p.channel, &p.value, &p.unit, &si,
                        &p.time_s,
                    ],
                )
                .map_err(self.err("writing a record's peaks"))?;
            }
        }
        tx.commit().map_err(self.err("committing"))
    }
}

impl Store for PgStore {
    fn known(&self) -> Result<Vec<(String, u64, i64)>> {
        let rows = self
            .client
            .borrow_mut()
            .query(
                "SELECT path, file_bytes, mtime_ns FROM sledctl_records WHERE dir = $1",
                &[&self.dir],
            )
            .map_err(self.err("listing the records"))?;
        Ok(rows
            .iter()
            .map(|r| (r.get(0), r.get::<_, i64>(1) as u64, r.get(2)))
            .collect())
    }

    fn upsert(&mut self, row: &Row) -> Result<()> {
        self.upsert_all(std::slice::from_ref(row))
    }

    fn remove(&mut self, path: &str) -> Result<()> {
        self.client
            .borrow_mut()
            .execute(
                "DELETE FROM sledctl_records WHERE dir = $1 AND path = $2",
                &[&self.dir, &path],
            )
            .map(|_| ())
            .map_err(self.err("forgetting a record"))
    }

    fn clear(&mut self) -> Result<()> {
        self.client
            .borrow_mut()
            .execute("DELETE FROM sledctl_records WHERE dir = $1", &[&self.dir])
            .map(|_| ())
            .map_err(self.err("clearing"))
    }

    fn query(&self, f: &Filter) -> Result<Vec<Row>> {
        let mut sql = String::from(
            "SELECT path, file_bytes, mtime_ns, test_id, started_utc, date, rig, seat, dummy, pulse, outcome, reason, lost_messages, ratings, sensors FROM sledctl_records r WHERE r.dir = $1",
        );
        let mut n = 1;
        let (conditions, args) = crate::sql::conditions(
            f,
            "sledctl_peaks",
            "p.dir = r.dir AND p.path = r.path",
            || {
                n += 1;
                format!("${n}")
            },
        );
        sql.push_str(&conditions);
        sql.push_str(ORDER_BY);
        let mut params: Vec<&(dyn ToSql + Sync)> = vec![&self.dir];
        for a in &args {
            params.push(match a {
                Arg::Text(t) => t,
                Arg::Real(v) => v,
            });
        }
        let mut c = self.client.borrow_mut();
        let found = c.query(&sql, &params).map_err(self.err("filtering"))?;
        let mut rows: Vec<Row> = found
            .iter()
            .map(|r| Row {
                path: r.get(0),
                file_bytes: r.get::<_, i64>(1) as u64,
                mtime_ns: r.get(2),
                test_id: r.get(3),
                started_utc: r.get(4),
                date: r.get(5),
                rig: r.get(6),
                seat: r.get(7),
                dummy: r.get(8),
                pulse: r.get(9),
                outcome: r.get(10),
                reason: r.get(11),
                lost_messages: r.get::<_, Option<i64>>(12).map(|n| n as u64),
                ratings: ratings_of(r.get(13)),
                sensors: sensors_of(r.get(14)),
                peaks: Vec::new(),
            })
            .collect();
        // Every selected record's peaks in one round trip, not one per record.
        let paths: Vec<&str> = rows.iter().map(|r| r.path.as_str()).collect();
        let peaks = c
            .query(
                "SELECT path, kind, channel, value, unit, value_si, time_s FROM sledctl_peaks WHERE dir = $1 AND path = ANY($2) ORDER BY path, seq",
                &[&self.dir, &paths],
            )
            .map_err(self.err("reading peaks"))?;
        let at: HashMap<String, usize> = rows
            .iter()
            .enumerate()
            .map(|(i, r)| (r.path.clone(), i))
            .collect();
        for p in &peaks {
            let path: &str = p.get(0);
            if let Some(&i) = at.get(path) {
                rows[i].peaks.push(PeakRow {
                    kind: p.get(1),
                    channel: p.get(2),
                    value: p.get(3),
                    unit: p.get(4),
                    value_si: p.get::<_, Option<f64>>(5).unwrap_or(f64::NAN),
                    time_s: p.get(6),
                });
            }
        }
        Ok(rows)
    }

    fn location(&self) -> String {
        format!("{} (records of {})", self.url, self.dir)
    }

    fn peak_names(&self) -> Result<Vec<(String, String)>> {
        let rows = self
            .client
            .borrow_mut()
            .query(
                "SELECT kind || ':' || channel, min(unit) FROM sledctl_peaks WHERE dir = $1 GROUP BY kind, channel ORDER BY 1",
                &[&self.dir],
            )
            .map_err(self.err("listing the peaks"))?;
        Ok(rows.iter().map(|r| (r.get(0), r.get(1))).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passwords_are_not_shown() {
        assert_eq!(
            redacted("postgres://sled:s3cret@db.lab:5433/sledctl"),
            "postgres://sled:***@db.lab:5433/sledctl"
        );
        assert_eq!(
            redacted("postgresql://sled@db.lab/sledctl"),
            "postgresql://sled@db.lab/sledctl"
        );
        assert_eq!(
            redacted("postgresql:///sledctl?host=/tmp&password=x&user=y"),
            "postgresql:///sledctl?host=/tmp&password=***&user=y"
        );
    }

    #[test]
    fn a_bad_url_is_an_error_naming_it_without_the_password() {
        let e = PgStore::connect("postgres://u:pw@db:notaport/x", "/r")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("postgres://u:***@db:notaport/x") && e.contains("reading the URL"),
            "{e}"
        );
        assert!(!e.contains("pw"), "{e}");
    }
}
