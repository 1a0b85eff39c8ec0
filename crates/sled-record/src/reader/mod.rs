//! Reading a record back: complete, aborted, or cut short.
//!
//! [`Record::open`] reads the whole file (records are compressed; a shot is megabytes) and
//! walks its records itself, framing each by its length, so it knows exactly how far the file
//! is readable. Every chunk is decompressed once and checked against its CRC: an intact chunk
//! counts, a damaged one is skipped and reported, and a record that runs past the end of the
//! file is where a crash cut it. The footer and closing magic make a record complete; without
//! them it is truncated, whatever its name, and the reader says how much it recovered.
//!
//! Time series ([`Record::series`]) are decoded on demand from the chunks that hold the
//! channel, in engineering units, on a time axis in seconds from the record's time origin,
//! sorted by time (the writer does not merge producers into time order).
//!
//! The parts: `frame` (framing MCAP records, resynchronising after damage, decoding chunks),
//! `open` ([`Record::open`]: the walk over the file that builds a [`Record`]), `query` (what a
//! [`Record`] answers: series, frames, events, metadata) and `list` ([`peek`] and
//! [`list_dir`], for `log list`).

mod frame;
mod list;
mod open;
mod query;

pub use list::{Listing, list_dir, peek};

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::ops::Range;
use std::path::PathBuf;

use serde::Serialize;

use crate::types::{CanFrame, Level, RecordSpec, SignalKind};

/// How the test ended, as read from the record.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "ending", rename_all = "lowercase")]
pub enum Ending {
    /// Closed by the recorder: the test ran to its end.
    Completed,
    /// Closed by the recorder: the test was stopped early, for `reason`.
    Aborted { reason: String },
    /// Never closed: the writer crashed or was killed, or the file was cut. Everything up to
    /// the last intact chunk is there; [`Integrity`] says how much.
    Truncated,
}

impl Ending {
    pub fn word(&self) -> &'static str {
        match self {
            Ending::Completed => "completed",
            Ending::Aborted { .. } => "aborted",
            Ending::Truncated => "truncated",
        }
    }
}

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ending::Completed => f.write_str("completed"),
            Ending::Aborted { reason } => write!(f, "aborted: {reason}"),
            Ending::Truncated => f.write_str("truncated"),
        }
    }
}

/// What state a record's file is in, as `log info` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FileState {
    /// Closed by the recorder and every record in it intact.
    Complete,
    /// Never closed (a crash, a kill, a cut copy): everything up to where it ends was read.
    Truncated,
    /// Closed by the recorder, but some of its records are unreadable: they were skipped and
    /// everything else was read.
    Damaged,
}

impl FileState {
    pub fn word(self) -> &'static str {
        match self {
            FileState::Complete => "complete",
            FileState::Truncated => "truncated",
            FileState::Damaged => "damaged",
        }
    }
}

/// How much of the file could be read.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Integrity {
    /// `complete`, `truncated` or `damaged`.
    pub state: FileState,
    /// The recorder closed this file (a footer, or a data end record and the closing magic
    /// when the footer itself is damaged).
    pub complete: bool,
    pub file_bytes: u64,
    /// Bytes from the start up to the end of the last record that could be framed.
    pub readable_bytes: u64,
    /// Chunks read intact.
    pub chunks: usize,
    /// Chunks the record holds, as far as known: from the summary's chunk index when it is
    /// intact, else the chunks found (intact and damaged).
    pub total_chunks: usize,
    /// Chunks whose data failed its CRC or decompression, or could not be found (skipped).
    pub damaged_chunks: usize,
    /// Other records skipped as damaged (attachments, metadata, summary records, a record
    /// whose length field is damaged).
    pub damaged_records: usize,
    /// Messages recovered (in intact chunks).
    pub messages: u64,
    /// Messages estimated lost in the damaged chunks: exact from the summary's statistics
    /// when they are intact, else counted from the damaged chunks' message indexes, else the
    /// mean of the intact chunks times the damaged ones.
    pub lost_messages_estimate: u64,
    /// Log time span of the recovered messages, s from the time origin.
    pub first_s: Option<f64>,
    pub last_s: Option<f64>,
    /// The name says partial (`.mcap.partial`): the recorder never renamed it into place.
    pub partial_name: bool,
    /// What stopped the reading, or what was damaged; `None` for a pristine record.
    pub problem: Option<String>,
}

impl Integrity {
    /// One sentence for a person: "complete", what was lost of a damaged record, or what was
    /// recovered of a truncated one.
    pub fn describe(&self) -> String {
        let span = match (self.first_s, self.last_s) {
            (Some(a), Some(b)) => format!(", t = {a:.3} s to {b:.3} s"),
            _ => String::new(),
        };
        let head = match self.state {
            FileState::Complete => format!(
                "complete: {} messages in {} chunks{span}",
                self.messages, self.chunks
            ),
            FileState::Damaged => format!(
                "damaged: {} of {} chunks unreadable, about {} messages lost; recovered {} messages in {} intact chunks{span}",
                self.damaged_chunks,
                self.total_chunks,
                self.lost_messages_estimate,
                self.messages,
                self.chunks
            ),
            FileState::Truncated => {
                let skipped = if self.damaged_chunks > 0 {
                    format!(
                        "; {} damaged chunks skipped, about {} messages lost",
                        self.damaged_chunks, self.lost_messages_estimate
                    )
                } else {
                    String::new()
                };
                format!(
                    "truncated: recovered {} messages in {} intact chunks{span}; {} of {} bytes readable{skipped}",
                    self.messages, self.chunks, self.readable_bytes, self.file_bytes
                )
            }
        };
        match &self.problem {
            Some(p) => format!("{head} ({p})"),
            None => head,
        }
    }

    /// Everything the recorder wrote is here: closed and nothing damaged.
    pub fn is_whole(&self) -> bool {
        self.state == FileState::Complete
    }
}

/// One topic of the record.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopicInfo {
    pub topic: String,
    /// Schema name (`sledctl.CanFrame`, `foxglove.Log`, `sledctl.measured.sled`, ...).
    pub schema: String,
    /// `can`, `signals`, `log`, `state`, `loss`, `outcome` (empty for a foreign topic).
    pub kind: String,
    /// MCAP messages (a signal block is one message of many samples: see
    /// [`SignalInfo::messages`] for the samples).
    pub messages: u64,
    pub first_s: Option<f64>,
    pub last_s: Option<f64>,
    /// The signals it carries (for `signals` topics).
    pub signals: Vec<SignalInfo>,
    pub metadata: BTreeMap<String, String>,
}

/// One channel in engineering units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SignalInfo {
    pub name: String,
    pub unit: String,
    pub kind: SignalKind,
    pub topic: String,
    /// The field on the topic (`value` for a signal on its own topic): a JSON key, or the
    /// name of a protobuf block's `repeated double`.
    pub field: String,
    /// Samples recorded (one per JSON message; a protobuf block holds several).
    pub messages: u64,
    pub first_s: Option<f64>,
    pub last_s: Option<f64>,
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub metadata: BTreeMap<String, String>,
}

impl SignalInfo {
    /// `<topic>.<field>`: the name that is never ambiguous.
    pub fn path(&self) -> String {
        format!("{}.{}", self.topic, self.field)
    }
}

/// A channel as a time series.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub unit: String,
    pub kind: SignalKind,
    pub topic: String,
    /// s from the record's time origin, ascending.
    pub time_s: Vec<f64>,
    /// In `unit`; NaN where the recorded value was NaN, and in JSON records, where it was
    /// not a finite number (JSON has no infinities).
    pub values: Vec<f64>,
}

/// One raw CAN frame as read back.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRecord {
    /// The bus (the topic is `/can/<bus>`).
    pub bus: String,
    pub log_time_ns: u64,
    pub frame: CanFrame,
}

/// One line of `/events`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventRecord {
    pub time_s: f64,
    pub log_time_ns: u64,
    pub level: Option<Level>,
    pub source: String,
    pub text: String,
}

/// One state machine transition.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StateRecord {
    pub time_s: f64,
    pub from: String,
    pub to: String,
}

/// Messages lost to a full queue, per topic and producer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Loss {
    pub topic: String,
    pub producer: String,
    pub lost: u64,
    pub first_s: f64,
    pub last_s: f64,
}

/// A file attached to the record (a config file or the DBC as it was at the shot).
#[derive(Clone, PartialEq, Eq)]
pub struct Attachment {
    pub name: String,
    pub media_type: String,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

impl std::fmt::Debug for Attachment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Attachment")
            .field("name", &self.name)
            .field("media_type", &self.media_type)
            .field("bytes", &self.data.len())
            .finish()
    }
}

struct ChunkLoc {
    /// The whole chunk record (opcode, length, body) in the file.
    record: Range<usize>,
    /// The largest inner record it may hold.
    limit: usize,
    channels: BTreeSet<u16>,
}

struct TopicAcc {
    info: TopicInfo,
    first_ns: Option<u64>,
    last_ns: Option<u64>,
    /// Samples of each of its signals (the rows of its messages).
    rows: u64,
}

/// A record opened for reading.
pub struct Record {
    path: PathBuf,
    bytes: Vec<u8>,
    library: String,
    spec: RecordSpec,
    has_identity: bool,
    ending: Ending,
    integrity: Integrity,
    topics: Vec<TopicInfo>,
    /// channel id -> index into `topics`
    channel_topic: HashMap<u16, usize>,
    /// The channels whose messages are protobuf ([`crate::proto`]); the others are JSON.
    binary_channels: std::collections::HashSet<u16>,
    chunks: Vec<ChunkLoc>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    attachments: Vec<Attachment>,
    losses: Vec<Loss>,
}

impl std::fmt::Debug for Record {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Record")
            .field("path", &self.path)
            .field("test_id", &self.spec.test_id)
            .field("ending", &self.ending)
            .field("integrity", &self.integrity)
            .finish()
    }
}
