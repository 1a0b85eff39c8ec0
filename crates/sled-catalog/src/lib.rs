//! The catalog of every recorded test: one row per MCAP record (test id, date,
//! rig, seat, dummy, pulse, outcome, ratings, sensors used) and its peaks
//! (measured and simulated), in an SQLite database next to the records
//! (`<dir>/catalog.sqlite`) or on a PostgreSQL server shared by a lab's rigs
//! and analysts, for `sledctl log list` to filter quickly.
//!
//! The MCAP files stay the source of truth: [`Catalog::sync`] indexes every
//! record that is new or changed since it was indexed (by file size and
//! modification time) and forgets those that are gone, so a crash between
//! writing a record and indexing it never leaves the catalog wrong for
//! longer than the next `log list`; [`Catalog::rebuild`] starts again from
//! the files. Filters ([`Filter`]) compare peaks in SI, so `belt_load > 22 kN`
//! and `belt_load > 5000 lbf` both work on a peak stored in lbf.
//!
//! The storage is behind the small [`Store`] trait: [`SqliteStore`] (the
//! default, a file beside the records) and [`PgStore`] (a server; each
//! directory of records is its own catalog there). Both give the same rows
//! for the same filter: the filter's SQL is written once (`sql`), and one
//! test suite runs against both (`tests/stores.rs`).

mod error;
mod filter;
mod pg;
mod row;
mod sql;
mod sqlite;

pub use error::{CatalogError, Result};
pub use filter::{Filter, PeakCondition, parse_condition};
pub use pg::{PgStore, redacted};
pub use row::{PeakRow, Row, row_of};
pub use sqlite::SqliteStore;

use std::path::{Path, PathBuf};

/// The catalog file in a directory of records.
pub const FILE_NAME: &str = "catalog.sqlite";

/// Where a catalog keeps its rows.
pub trait Store {
    /// Every indexed record: path, file size and modification time (ns since the epoch).
    fn known(&self) -> Result<Vec<(String, u64, i64)>>;
    /// Adds a record, or replaces the row of the same path.
    fn upsert(&mut self, row: &Row) -> Result<()>;
    /// Forgets a record.
    fn remove(&mut self, path: &str) -> Result<()>;
    /// Forgets every record.
    fn clear(&mut self) -> Result<()>;
    /// The records that pass `filter`, by date then test id.
    fn query(&self, filter: &Filter) -> Result<Vec<Row>>;
    /// The peaks indexed: `kind:channel` and a unit each is stored in.
    fn peak_names(&self) -> Result<Vec<(String, String)>>;
    /// Where the rows are, for messages (a file, or a URL without its password).
    fn location(&self) -> String;
}

/// A store chosen at run time (`--catalog`).
impl<S: Store + ?Sized> Store for Box<S> {
    fn known(&self) -> Result<Vec<(String, u64, i64)>> {
        (**self).known()
    }
    fn upsert(&mut self, row: &Row) -> Result<()> {
        (**self).upsert(row)
    }
    fn remove(&mut self, path: &str) -> Result<()> {
        (**self).remove(path)
    }
    fn clear(&mut self) -> Result<()> {
        (**self).clear()
    }
    fn query(&self, filter: &Filter) -> Result<Vec<Row>> {
        (**self).query(filter)
    }
    fn peak_names(&self) -> Result<Vec<(String, String)>> {
        (**self).peak_names()
    }
    fn location(&self) -> String {
        (**self).location()
    }
}

/// What a [`Catalog::sync`] did.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct SyncReport {
    /// Records indexed (new or changed).
    pub indexed: usize,
    /// Records forgotten (their files are gone).
    pub removed: usize,
    /// Records left as they were.
    pub unchanged: usize,
    /// Files that could not be read, and why (a message naming the file; not
    /// indexed, tried again next time).
    pub unreadable: Vec<(PathBuf, String)>,
}

/// A directory of records and its catalog.
#[derive(Debug)]
pub struct Catalog<S: Store> {
    dir: PathBuf,
    store: S,
}

impl Catalog<SqliteStore> {
    /// The SQLite catalog of `dir` (`dir/catalog.sqlite`, created if missing).
    pub fn open_sqlite(dir: &Path) -> Result<Self> {
        let store = SqliteStore::open(&dir.join(FILE_NAME))?;
        Ok(Catalog {
            dir: dir.to_path_buf(),
            store,
        })
    }

    /// A catalog of `dir` held in memory only (for a directory the catalog
    /// file cannot be written to: a read-only archive).
    pub fn in_memory(dir: &Path) -> Result<Self> {
        Ok(Catalog {
            dir: dir.to_path_buf(),
            store: SqliteStore::open(Path::new(":memory:"))?,
        })
    }
}

impl Catalog<PgStore> {
    /// The catalog of `dir` on the PostgreSQL server at `url`. The
    /// directory's absolute path is its key on the server, and the rows'
    /// paths are absolute.
    pub fn open_postgres(dir: &Path, url: &str) -> Result<Self> {
        let abs = std::fs::canonicalize(dir).map_err(|source| CatalogError::Io {
            path: dir.to_path_buf(),
            action: "finding the directory of records",
            source,
        })?;
        let store = PgStore::connect(url, &abs.to_string_lossy())?;
        Ok(Catalog { dir: abs, store })
    }
}

/// The catalog of `dir`: on the PostgreSQL server at `url` when one is
/// given, else the SQLite file beside the records.
pub fn open(dir: &Path, url: Option<&str>) -> Result<Catalog<Box<dyn Store>>> {
    Ok(match url {
        Some(u) => Catalog::open_postgres(dir, u)?.boxed(),
        None => Catalog::open_sqlite(dir)?.boxed(),
    })
}

fn file_stamp(path: &Path) -> std::io::Result<(u64, i64)> {
    let m = std::fs::metadata(path)?;
    let mtime = m
        .modified()?
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64);
    Ok((m.len(), mtime))
}

impl<S: Store> Catalog<S> {
    /// A catalog of `dir` in `store`.
    pub fn new(dir: &Path, store: S) -> Self {
        Catalog {
            dir: dir.to_path_buf(),
            store,
        }
    }

    /// The store.
    pub fn store(&self) -> &S {
        &self.store
    }

    /// The directory of records.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The same catalog, its store chosen at run time.
    pub fn boxed(self) -> Catalog<Box<dyn Store>>
    where
        S: 'static,
    {
        Catalog {
            dir: self.dir,
            store: Box::new(self.store),
        }
    }

    /// The record files of the directory, sorted.
    fn record_files(&self) -> Result<Vec<PathBuf>> {
        let entries = std::fs::read_dir(&self.dir).map_err(|source| CatalogError::Io {
            path: self.dir.clone(),
            action: "listing the records",
            source,
        })?;
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.is_file() && sled_record::names::is_record_file(p))
            .collect();
        paths.sort();
        Ok(paths)
    }

    /// Indexes one record of the directory (after it was written), under
    /// the path [`Catalog::sync`] gives it (the directory as the catalog
    /// names it, absolute on a server).
    pub fn index(&mut self, path: &Path) -> Result<()> {
        let keyed = path.file_name().map(|n| self.dir.join(n));
        let path = keyed.as_deref().unwrap_or(path);
        let (bytes, mtime) = file_stamp(path).map_err(|source| CatalogError::Io {
            path: path.to_path_buf(),
            action: "reading the record's size and time",
            source,
        })?;
        let row = row_of(path, bytes, mtime)?;
        self.store.upsert(&row)
    }

    /// Indexes every new or changed record and forgets the missing ones.
    pub fn sync(&mut self) -> Result<SyncReport> {
        let files = self.record_files()?;
        let known = self.store.known()?;
        let mut report = SyncReport::default();
        for (path, _, _) in &known {
            if !files.iter().any(|f| f.to_string_lossy() == *path) {
                self.store.remove(path)?;
                report.removed += 1;
            }
        }
        for f in files {
            let key = f.to_string_lossy().to_string();
            let stamp = match file_stamp(&f) {
                Ok(s) => s,
                Err(e) => {
                    let why = format!("{}: {e}", f.display());
                    report.unreadable.push((f, why));
                    continue;
                }
            };
            if known.iter().any(|(p, b, m)| *p == key && (*b, *m) == stamp) {
                report.unchanged += 1;
                continue;
            }
            match row_of(&f, stamp.0, stamp.1) {
                Ok(row) => {
                    self.store.upsert(&row)?;
                    report.indexed += 1;
                }
                Err(e) => {
                    // A changed file that no longer reads is not listed as it was.
                    self.store.remove(&key)?;
                    report.unreadable.push((f, e.to_string()));
                }
            }
        }
        Ok(report)
    }

    /// Forgets everything and indexes every record again from the files.
    pub fn rebuild(&mut self) -> Result<SyncReport> {
        self.store.clear()?;
        self.sync()
    }

    /// The records that pass `filter`. Each peak condition must name a peak
    /// some record has (else [`CatalogError::UnknownPeak`]).
    pub fn list(&self, filter: &Filter) -> Result<Vec<Row>> {
        if !filter.peaks.is_empty() {
            let names = self.store.peak_names()?;
            for c in &filter.peaks {
                let name = format!("{}:{}", c.kind, c.channel);
                let Some((_, unit)) = names.iter().find(|(n, _)| *n == name) else {
                    return Err(CatalogError::UnknownPeak {
                        name: c.text.clone(),
                        known: names.into_iter().map(|(n, _)| n).collect(),
                    });
                };
                let stored = sled_units::Unit::parse(unit).map(|u| u.dimension());
                if let Ok(d) = stored
                    && d != c.dimension
                {
                    return Err(CatalogError::BadCondition {
                        text: c.text.clone(),
                        why: format!(
                            "`{}` is {} (stored in {unit}), the value is {}",
                            c.channel,
                            d.describe(),
                            c.dimension.describe()
                        ),
                    });
                }
            }
        }
        self.store.query(filter)
    }
}
