//! Listing records quickly (`log list`): [`peek`] reads a record's identity, summary and
//! outcome without decompressing its chunks; [`list_dir`] does it for a directory.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::{Record as McapRecord, op};
use serde::Serialize;

use super::frame::{MAGIC, known_opcode, parse};
use super::{Ending, Record};
use crate::error::{RecordError, Result};
use crate::names::*;
use crate::types::{Peak, RecordSummary};

/// One line of `log list`: a record's identity and ending, read without decoding its data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Listing {
    pub path: PathBuf,
    pub test_id: String,
    pub started_utc: String,
    pub rig: String,
    pub pulse: String,
    pub seat: String,
    pub ending: Ending,
    pub file_bytes: u64,
    /// Messages lost to queue overflow, when the record says (closed records do).
    pub lost_messages: Option<u64>,
    pub peaks: Vec<Peak>,
}

/// Reads a record's identity, summary and outcome without decompressing its chunks (it seeks
/// over them), for listing many records quickly.
pub fn peek(path: &Path) -> Result<Listing> {
    let mut f = File::open(path).map_err(|e| RecordError::io(path, "opening the record", e))?;
    let file_bytes = f
        .metadata()
        .map_err(|e| RecordError::io(path, "reading the record's size", e))?
        .len();
    let io = |e| RecordError::io(path, "reading the record", e);
    let mut magic = [0u8; 8];
    if file_bytes < 8 || f.read_exact(&mut magic).is_err() || magic != MAGIC {
        // Let the full reader word the error the same way for every kind of foreign file.
        let mut head = Vec::new();
        let _ = File::open(path).and_then(|g| g.take(16).read_to_end(&mut head));
        return Err(match Record::from_bytes(path, head) {
            Err(e) => e,
            Ok(_) => RecordError::NotMcap {
                path: path.to_path_buf(),
                detail: "it does not start with the MCAP magic bytes".into(),
            },
        });
    }
    let mut pos = 8u64;
    let mut library: Option<String> = None;
    let mut meta: Vec<(String, BTreeMap<String, String>)> = Vec::new();
    let mut complete = false;
    let mut first = true;
    let mut stopped_early = false;
    while pos + 9 <= file_bytes {
        let mut head = [0u8; 9];
        f.read_exact(&mut head).map_err(io)?;
        let opcode = head[0];
        let mut lb = [0u8; 8];
        lb.copy_from_slice(&head[1..]);
        let len = u64::from_le_bytes(lb);
        if len > file_bytes - pos - 9 || (!first && !known_opcode(opcode) && opcode < 0x80) {
            stopped_early = true;
            break;
        }
        if first && opcode != op::HEADER {
            return Err(RecordError::NotMcap {
                path: path.to_path_buf(),
                detail: "it has the MCAP magic bytes but no readable header record after them"
                    .into(),
            });
        }
        first = false;
        let wanted = matches!(
            opcode,
            op::HEADER | op::METADATA | op::FOOTER | op::DATA_END
        );
        if wanted && len <= 64 << 20 {
            let mut body = vec![0u8; len as usize];
            f.read_exact(&mut body).map_err(io)?;
            match parse(opcode, &body) {
                Ok(McapRecord::Header(h)) => library = Some(h.library),
                Ok(McapRecord::Metadata(m)) => meta.push((m.name, m.metadata)),
                Ok(McapRecord::Footer(_)) => {
                    let mut rest = Vec::new();
                    f.by_ref().take(9).read_to_end(&mut rest).map_err(io)?;
                    complete = rest == MAGIC;
                    break;
                }
                Ok(_) => {}
                Err(_) => {
                    stopped_early = true;
                    break;
                }
            }
        } else {
            f.seek(SeekFrom::Current(len as i64)).map_err(io)?;
        }
        pos += 9 + len;
    }
    if stopped_early && library.is_some() {
        // A damaged record, or one cut short: the full reader skips the damage and finds the
        // outcome written after it (or says the file is truncated).
        return Record::open(path).map(|r| r.listing());
    }
    let Some(library) = library else {
        return Err(RecordError::NotMcap {
            path: path.to_path_buf(),
            detail: "it has the MCAP magic bytes but no readable header record after them".into(),
        });
    };
    let get = |name: &str| meta.iter().rev().find(|(n, _)| n == name).map(|(_, m)| m);
    let identity = get(META_RECORD);
    if identity.is_none() && !library.starts_with(LIBRARY_PREFIX) {
        return Err(RecordError::NotSledctlRecord {
            path: path.to_path_buf(),
            detail: format!(
                "written by {:?}, and it has no {META_RECORD} metadata",
                if library.is_empty() {
                    "an unnamed tool"
                } else {
                    library.as_str()
                }
            ),
        });
    }
    let field = |k: &str| identity.and_then(|m| m.get(k)).cloned().unwrap_or_default();
    let outcome = get(META_OUTCOME);
    let ending = match (
        complete,
        outcome.and_then(|m| m.get("outcome")).map(String::as_str),
    ) {
        (false, _) => Ending::Truncated,
        (true, Some("completed")) => Ending::Completed,
        (true, Some("aborted")) => Ending::Aborted {
            reason: outcome
                .and_then(|m| m.get("reason"))
                .cloned()
                .unwrap_or_default(),
        },
        (true, _) => Ending::Aborted {
            reason: "the record was closed without an outcome".into(),
        },
    };
    let summary: Option<RecordSummary> = get(META_SUMMARY)
        .and_then(|m| m.get(META_JSON_KEY))
        .and_then(|j| serde_json::from_str(j).ok());
    Ok(Listing {
        path: path.to_path_buf(),
        test_id: identity
            .and_then(|m| m.get("test_id"))
            .cloned()
            .unwrap_or_else(|| test_id_from_path(path)),
        started_utc: field("started_utc"),
        rig: field("rig"),
        pulse: field("pulse"),
        seat: field("seat"),
        ending,
        file_bytes,
        lost_messages: outcome
            .and_then(|m| m.get("lost_messages"))
            .and_then(|v| v.parse().ok()),
        peaks: summary.map(|s| s.peaks).unwrap_or_default(),
    })
}

/// Every record in `dir` (`*.mcap` and `*.mcap.partial`), by file name. A file that cannot
/// be listed (foreign, unreadable) is an `Err` in its place, not the end of the listing.
pub fn list_dir(dir: &Path) -> Result<Vec<Result<Listing>>> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| RecordError::io(dir, "listing the directory", e))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file() && is_record_file(p))
        .collect();
    paths.sort();
    Ok(paths.iter().map(|p| peek(p)).collect())
}
