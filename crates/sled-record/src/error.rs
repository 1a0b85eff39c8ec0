//! The one error type of the recorder and the reader.
//!
//! Each message holds its cause's text, and the cause is not also handed out as a `source`:
//! a chain printer (anyhow's `{:#}`) would print it a second time.

use std::path::PathBuf;

/// Everything that can go wrong recording a test or reading one back.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file system refused something (create, write, sync, rename, read).
    #[error("{}: {action}: {cause}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        cause: std::io::Error,
    },
    /// A recorded test is never overwritten, and neither is the partial file a crash left behind.
    #[error("{} already exists: a recorded test is never overwritten (choose another test id or move the file)", path.display())]
    Exists { path: PathBuf },
    /// The file is not MCAP at all (a random file, a PNG, an empty file, ...).
    #[error("{}: not an MCAP file: {detail}", path.display())]
    NotMcap { path: PathBuf, detail: String },
    /// The file is MCAP, but another tool wrote it: it has no sledctl record identity.
    #[error("{}: not a sledctl record: {detail}", path.display())]
    NotSledctlRecord { path: PathBuf, detail: String },
    /// A name given to the recorder (test id, topic, signal, unit) cannot be used.
    #[error("bad {what} {name:?}: {why}")]
    BadName {
        what: &'static str,
        name: String,
        why: String,
    },
    /// A fixed limit of the recorder was reached.
    #[error("too many {what}: at most {max}")]
    Limit { what: &'static str, max: usize },
    /// The MCAP library refused a write.
    #[error("{}: writing MCAP ({action}): {cause}", path.display())]
    Mcap {
        path: PathBuf,
        action: &'static str,
        cause: mcap::McapError,
    },
    /// A value could not be turned into JSON (metadata from a struct).
    #[error("{context}: {cause}")]
    Json {
        context: String,
        cause: serde_json::Error,
    },
    /// The requested channel is not in the record.
    #[error("{}: no channel {name:?}; the record has: {available}", path.display())]
    NoSuchChannel {
        path: PathBuf,
        name: String,
        available: String,
    },
    /// The channel name matches more than one channel.
    #[error("{}: channel name {name:?} is ambiguous; say which: {candidates}", path.display())]
    AmbiguousChannel {
        path: PathBuf,
        name: String,
        candidates: String,
    },
    /// The record's directory has not the room for the record: refused before arming.
    #[error(
        "{}: not enough free space for the record: {} free, {} needed (three times the record's estimated {})",
        dir.display(),
        crate::space::human_bytes(*free_bytes),
        crate::space::human_bytes(*needed_bytes),
        crate::space::human_bytes(*estimate_bytes)
    )]
    NoRoom {
        dir: PathBuf,
        free_bytes: u64,
        needed_bytes: u64,
        estimate_bytes: u64,
    },
    /// Writing the record failed and so did writing it to the fallback directory: the record
    /// as far as the disk took it is in `partial`.
    #[error(
        "{}: writing the record failed ({primary}), and so did writing it to the fallback directory ({fallback}); what the disk took is in {}",
        path.display(),
        path.display()
    )]
    Fallback {
        path: PathBuf,
        primary: String,
        fallback: String,
    },
    /// The writer thread stopped (it failed earlier, or panicked).
    #[error("recorder for {}: {detail}", path.display())]
    Writer { path: PathBuf, detail: String },
}

pub type Result<T, E = RecordError> = std::result::Result<T, E>;

impl RecordError {
    pub(crate) fn io(
        path: impl Into<PathBuf>,
        action: &'static str,
        source: std::io::Error,
    ) -> Self {
        RecordError::Io {
            path: path.into(),
            action,
            cause: source,
        }
    }
}
