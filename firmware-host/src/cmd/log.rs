//! `sledctl log info|list|index|export`: the recorded tests, one record's contents, the
//! catalog, a channel to CSV. What is printed is `sled_record::describe`'s; the catalog is
//! `sled_catalog`'s (`<dir>/catalog.sqlite`, or a PostgreSQL server named by `--catalog URL`
//! or the `[catalog] url` of the rig file `--rig` names; kept in step with the records by
//! `log list`); here are the arguments and the files. [`index_record`] adds a shot's record
//! to its catalog.
//!
//! Works on complete, aborted and truncated records alike (a crash leaves a
//! `<test-id>.mcap.partial` file, which is all the lab has of that shot).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use sled_record::{Listing, Record, describe};

use super::common;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// What one record holds: the test, how it ended, its channels with message counts and
    /// time ranges, and anything lost.
    Info {
        /// The record (`logs/<test-id>.mcap`, or a `.mcap.partial` left by a crash).
        log: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// One line per recorded test: id, date, pulse, seat, outcome, peak values; from the
    /// catalog, which is brought up to date with the records first.
    List {
        /// The directory of records.
        #[arg(default_value = "logs")]
        dir: PathBuf,
        /// Print one JSON array instead of text.
        #[arg(long)]
        json: bool,
        /// Only this seat (as recorded, e.g. `B`).
        #[arg(long)]
        seat: Option<String>,
        /// Only this pulse (`fig17:3`).
        #[arg(long)]
        pulse: Option<String>,
        /// Only records started on or after this day (UTC, `2026-01-01`).
        #[arg(long, value_name = "YYYY-MM-DD")]
        since: Option<String>,
        /// Only this outcome: completed, aborted or truncated.
        #[arg(long, value_parser = ["completed", "aborted", "truncated"])]
        outcome: Option<String>,
        /// A comparison on a peak, `[KIND:]CHANNEL OP VALUE UNIT` (`belt_load > 5000 lbf`,
        /// `sim.lockstep:belt_load <= 22 kN`, `|pelvis_accel_x| > 20 g`); repeat for more.
        #[arg(long = "where", value_name = "CONDITION")]
        conditions: Vec<String>,
        #[command(flatten)]
        catalog: CatalogArgs,
    },
    /// The catalog of a directory of records: bring it up to date, or `--rebuild` it from
    /// the records (the MCAP files are the source of truth).
    Index {
        /// The directory of records.
        #[arg(default_value = "logs")]
        dir: PathBuf,
        /// Forget everything and index every record again.
        #[arg(long)]
        rebuild: bool,
        #[command(flatten)]
        catalog: CatalogArgs,
    },
    /// One channel as CSV: `time_s,value [unit]`, time in s from the record's time origin.
    Export {
        /// The record.
        log: PathBuf,
        /// The channel: its name (`belt_load`) or `<topic>.<field>`
        /// (`/sim/lockstep/loads.belt_load`); see `sledctl log info`.
        #[arg(long)]
        channel: String,
        /// Where to write the CSV (`-` for standard output).
        #[arg(long)]
        csv: PathBuf,
    },
}

/// Where the catalog is kept (default: `DIR/catalog.sqlite`).
#[derive(Debug, clap::Args)]
struct CatalogArgs {
    /// The catalog on a PostgreSQL server instead of the SQLite file beside the records
    /// (`postgres://USER[:PASSWORD]@HOST[:PORT]/DATABASE`; each directory of records is its
    /// own catalog there).
    #[arg(long, value_name = "URL", value_parser = catalog_url, conflicts_with = "rig")]
    catalog: Option<String>,
    /// Use this rig file's `[catalog] url` (a file, or a shipped rig); SQLite when it has none.
    #[arg(long, value_name = "RIG")]
    rig: Option<PathBuf>,
}

impl CatalogArgs {
    /// The server's URL, if the catalog is on one.
    fn url(&self) -> anyhow::Result<Option<String>> {
        if let Some(u) = &self.catalog {
            return Ok(Some(u.clone()));
        }
        match &self.rig {
            Some(r) => Ok(sled_host::setup::rig(r)?.catalog.url),
            None => Ok(None),
        }
    }
}

/// `--catalog URL`: the rig file's rule (`sled_config::catalog::check_url`).
fn catalog_url(text: &str) -> std::result::Result<String, String> {
    sled_config::catalog::check_url(text).map(|()| text.to_string())
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    match args.command {
        Command::Info { log, json } => info(&log, json),
        Command::List {
            dir,
            json,
            seat,
            pulse,
            since,
            outcome,
            conditions,
            catalog,
        } => {
            let mut filter = sled_catalog::Filter {
                seat,
                pulse,
                outcome,
                ..Default::default()
            };
            if let Some(d) = since {
                filter = filter.since(&d)?;
            }
            for c in &conditions {
                filter.peaks.push(sled_catalog::parse_condition(c)?);
            }
            list(&dir, catalog.url()?.as_deref(), json, &filter)
        }
        Command::Index {
            dir,
            rebuild,
            catalog,
        } => index(&dir, catalog.url()?.as_deref(), rebuild),
        Command::Export { log, channel, csv } => export(&log, &channel, &csv),
    }
}

fn info(path: &Path, as_json: bool) -> anyhow::Result<ExitCode> {
    let rec = Record::open(path)?;
    if as_json {
        let doc = describe::info_json(&rec);
        common::print(&(serde_json::to_string_pretty(&doc)? + "\n"))?;
    } else {
        common::print(&describe::info_text(&rec))?;
    }
    Ok(ExitCode::SUCCESS)
}

type AnyCatalog = sled_catalog::Catalog<Box<dyn sled_catalog::Store>>;

/// The catalog of `dir`: on the server `url`, else the SQLite file beside the records.
fn open_catalog(dir: &Path, url: Option<&str>) -> anyhow::Result<AnyCatalog> {
    if !dir.is_dir() {
        anyhow::bail!("{}: no such directory of records", dir.display());
    }
    if url.is_some() {
        // Asked for the server: no quiet fallback to another catalog.
        return Ok(sled_catalog::open(dir, url)?);
    }
    match sled_catalog::open(dir, None) {
        Ok(c) => Ok(c),
        Err(e) => {
            // A read-only archive is still listed, from a catalog in memory.
            eprintln!("warning: {e:#}; listing from a catalog in memory");
            Ok(sled_catalog::Catalog::in_memory(dir)?.boxed())
        }
    }
}

/// Adds a finished record to its directory's catalog (on the server `url`, else the
/// SQLite file). A failure only warns: the record is the source of truth and the next
/// `log list` indexes it.
pub fn index_record(record: &Path, url: Option<&str>) {
    let dir = match record.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Err(e) = sled_catalog::open(dir, url).and_then(|mut c| c.index(record)) {
        eprintln!(
            "warning: the record is not in the catalog yet ({e:#}); `sledctl log list` adds it"
        );
    }
}

/// A catalog row as `sled_record::describe` lists it.
fn listing(r: &sled_catalog::Row) -> Listing {
    let ending = match r.outcome.as_str() {
        "completed" => sled_record::Ending::Completed,
        "aborted" => sled_record::Ending::Aborted {
            reason: r.reason.clone(),
        },
        _ => sled_record::Ending::Truncated,
    };
    Listing {
        path: PathBuf::from(&r.path),
        test_id: r.test_id.clone(),
        started_utc: r.started_utc.clone(),
        rig: r.rig.clone(),
        pulse: r.pulse.clone(),
        seat: r.seat.clone(),
        ending,
        file_bytes: r.file_bytes,
        lost_messages: r.lost_messages,
        peaks: r
            .peaks
            .iter()
            .filter_map(|p| {
                Some(sled_record::Peak {
                    channel: p.channel.clone(),
                    kind: sled_record::SignalKind::from_name(&p.kind)?,
                    value: p.value,
                    unit: p.unit.clone(),
                    time_s: p.time_s,
                })
            })
            .collect(),
    }
}

fn list(
    dir: &Path,
    url: Option<&str>,
    as_json: bool,
    filter: &sled_catalog::Filter,
) -> anyhow::Result<ExitCode> {
    let mut cat = open_catalog(dir, url)?;
    // Records written since the last look (or by a run that crashed before indexing).
    let sync = cat.sync()?;
    let rows = cat.list(filter)?;
    let entries: Vec<sled_record::Result<Listing>> = rows.iter().map(|r| Ok(listing(r))).collect();
    if as_json {
        let mut doc = describe::list_json(&entries);
        for (v, r) in doc.iter_mut().zip(&rows) {
            if let Some(obj) = v.as_object_mut() {
                obj.insert("dummy".into(), r.dummy.clone().into());
                obj.insert("sensors".into(), serde_json::json!(r.sensors));
                obj.insert("ratings".into(), serde_json::json!(r.ratings));
            }
        }
        for (_, why) in &sync.unreadable {
            doc.push(serde_json::json!({ "error": why }));
        }
        common::print(&(serde_json::to_string_pretty(&doc)? + "\n"))?;
    } else {
        let mut text = describe::list_text(dir, &entries);
        for (_, why) in &sync.unreadable {
            text.push_str(&format!("not listed: {why}\n"));
        }
        common::print(&text)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn index(dir: &Path, url: Option<&str>, rebuild: bool) -> anyhow::Result<ExitCode> {
    let mut cat = open_catalog(dir, url)?;
    let r = if rebuild { cat.rebuild()? } else { cat.sync()? };
    for (_, why) in &r.unreadable {
        eprintln!("not indexed: {why}");
    }
    common::print(&format!(
        "{}: {} record(s) indexed, {} unchanged, {} forgotten, {} unreadable ({})\n",
        dir.display(),
        r.indexed,
        r.unchanged,
        r.removed,
        r.unreadable.len(),
        cat.store().location()
    ))?;
    Ok(ExitCode::SUCCESS)
}

fn export(path: &Path, channel: &str, csv: &Path) -> anyhow::Result<ExitCode> {
    let rec = Record::open(path)?;
    let series = rec.series(channel)?;
    let text = describe::series_csv(&series);
    if csv.as_os_str() == "-" {
        common::print(&text).context("writing the CSV to standard output")?;
    } else {
        std::fs::write(csv, &text).with_context(|| format!("writing {}", csv.display()))?;
        eprintln!(
            "wrote {} samples of {} [{}] ({}) to {}",
            series.values.len(),
            series.name,
            series.unit,
            series.topic,
            csv.display()
        );
    }
    if !rec.integrity().is_whole() {
        eprintln!("note: {}", rec.integrity().describe());
    }
    Ok(ExitCode::SUCCESS)
}
