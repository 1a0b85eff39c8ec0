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

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use mcap::records::{ChunkHeader, Record as McapRecord, op};
use serde::{Deserialize, Serialize};

use crate::encode::{self, FrameJson, LogJson, LossJson, OutcomeJson, StateJson};
use crate::error::{RecordError, Result};
use crate::names::*;
use crate::types::{CanFrame, Level, Peak, RecordSpec, RecordSummary, SignalKind};

const MAGIC: &[u8] = mcap::MAGIC;
/// A chunk claiming more than this uncompressed is treated as damaged, not allocated.
const MAX_CHUNK_UNCOMPRESSED: u64 = 1 << 30;

/// The most a chunk of this record may hold uncompressed: the writer's chunk limit (from the
/// identity) plus room for the message that crossed it, or 1 GiB when unknown.
fn chunk_limit(header: &ChunkHeader, metadata: &[(String, BTreeMap<String, String>)]) -> usize {
    let from_identity = metadata
        .iter()
        .find(|(n, _)| n == META_RECORD)
        .and_then(|(_, m)| m.get("max_chunk_bytes"))
        .and_then(|v| v.parse::<u64>().ok())
        .map(|max| max.saturating_add(16 << 20));
    let cap = from_identity
        .unwrap_or(MAX_CHUNK_UNCOMPRESSED)
        .min(MAX_CHUNK_UNCOMPRESSED);
    // Small chunks: no inner record can be larger than the chunk itself.
    cap.min(header.uncompressed_size.max(64)) as usize
}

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
    /// The JSON field on the topic (`value` for a signal on its own topic).
    pub field: String,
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
    /// In `unit`; NaN where the recorded value was not a finite number.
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

/// Frames the records of an MCAP byte slice: (offset, opcode, body).
struct Walker<'a> {
    buf: &'a [u8],
    pos: usize,
}

enum Step<'a> {
    Record(usize, u8, &'a [u8]),
    End,
    /// The file ends inside a record: what it claimed.
    Cut(String),
}

impl<'a> Walker<'a> {
    fn next(&mut self) -> Step<'a> {
        let rest = &self.buf[self.pos..];
        if rest.is_empty() {
            return Step::End;
        }
        if rest.len() < 9 {
            return Step::Cut(format!(
                "the file ends inside a record header at byte {}",
                self.pos
            ));
        }
        let opcode = rest[0];
        let mut len_bytes = [0u8; 8];
        len_bytes.copy_from_slice(&rest[1..9]);
        let len = u64::from_le_bytes(len_bytes);
        let available = (rest.len() - 9) as u64;
        if len > available {
            return Step::Cut(format!(
                "the file ends inside {} at byte {} ({} of its {} bytes are there)",
                opcode_name(opcode),
                self.pos,
                available,
                len
            ));
        }
        let start = self.pos;
        let body = &rest[9..9 + len as usize];
        self.pos += 9 + len as usize;
        Step::Record(start, opcode, body)
    }
}

fn opcode_name(op: u8) -> &'static str {
    match op {
        op::HEADER => "the header",
        op::FOOTER => "the footer",
        op::SCHEMA => "a schema record",
        op::CHANNEL => "a channel record",
        op::MESSAGE => "a message record",
        op::CHUNK => "a chunk",
        op::MESSAGE_INDEX => "a message index",
        op::CHUNK_INDEX => "a chunk index",
        op::ATTACHMENT => "an attachment",
        op::METADATA => "a metadata record",
        op::DATA_END => "the data end record",
        _ => "a record",
    }
}

/// An opcode this reader knows (the MCAP spec's 0x01..=0x0F). Anything else where a record
/// should start, below the range reserved for private records, means the framing is lost.
fn known_opcode(opcode: u8) -> bool {
    (op::HEADER..=op::DATA_END).contains(&opcode)
}

/// Whether a record header at `pos` frames: a known opcode and a length that fits the file.
fn header_fits(buf: &[u8], pos: usize) -> Option<usize> {
    let head = buf.get(pos..pos.checked_add(9)?)?;
    if !known_opcode(head[0]) {
        return None;
    }
    let len = u64::from_le_bytes(head[1..9].try_into().ok()?);
    let end = (pos as u64 + 9).checked_add(len)?;
    (end <= buf.len() as u64).then_some(end as usize)
}

/// Whether `pos` is where a record may end: the end of the file, the closing magic, or the
/// start of another record that frames.
fn boundary_ok(buf: &[u8], pos: usize) -> bool {
    pos == buf.len() || &buf[pos..] == MAGIC || header_fits(buf, pos).is_some()
}

/// Whether a whole valid record starts at `pos`: it frames, the next one frames too, and it
/// parses (a chunk: its data decompress and match their CRC; an attachment: its CRC).
fn valid_record_at(buf: &[u8], pos: usize) -> bool {
    let Some(end) = header_fits(buf, pos) else {
        return false;
    };
    if !boundary_ok(buf, end) {
        return false;
    }
    let opcode = buf[pos];
    if opcode == op::HEADER {
        return false; // only ever at the start
    }
    if opcode == op::CHUNK {
        return for_each_in_chunk(&buf[pos..end], MAX_CHUNK_UNCOMPRESSED as usize, |_| {}).is_ok();
    }
    parse(opcode, &buf[pos + 9..end]).is_ok()
}

/// What an intact summary section says about the data section: where every record it indexes
/// starts (checked against the file), how many chunks and messages there are.
#[derive(Default)]
struct SummaryMap {
    /// Offsets of the chunks, their message indexes, attachments and metadata records, and of
    /// the data end record: the places to resume at after damage.
    starts: BTreeSet<usize>,
    chunk_starts: BTreeSet<usize>,
    chunks: usize,
    messages: Option<u64>,
}

impl SummaryMap {
    /// Reads the footer at the end of the file and the summary it points to. `None` when
    /// either is missing or damaged (then the reader resynchronises by scanning).
    fn read(buf: &[u8]) -> Option<SummaryMap> {
        // The footer record is 9 + 20 bytes, followed by the closing magic.
        let footer_at = buf.len().checked_sub(MAGIC.len() + 29)?;
        if !buf.ends_with(MAGIC) || buf[footer_at] != op::FOOTER {
            return None;
        }
        let McapRecord::Footer(footer) =
            parse(op::FOOTER, &buf[footer_at + 9..footer_at + 29]).ok()?
        else {
            return None;
        };
        let summary_start = usize::try_from(footer.summary_start).ok()?;
        if summary_start <= MAGIC.len() || summary_start >= footer_at {
            return None;
        }
        let section = &buf[..footer_at];
        let mut map = SummaryMap::default();
        let mut pos = summary_start;
        let frames_chunk = |at: u64, len: u64| {
            usize::try_from(at).ok().filter(|&at| {
                header_fits(buf, at)
                    .is_some_and(|end| buf[at] == op::CHUNK && (end - at) as u64 == len)
            })
        };
        while pos < section.len() {
            let end = header_fits(section, pos)?;
            match parse(section[pos], &section[pos + 9..end]).ok()? {
                McapRecord::ChunkIndex(ci) => {
                    let at = frames_chunk(ci.chunk_start_offset, ci.chunk_length)?;
                    map.starts.insert(at);
                    map.chunk_starts.insert(at);
                    for off in ci.message_index_offsets.values() {
                        map.starts.insert(usize::try_from(*off).ok()?);
                    }
                    map.chunks += 1;
                }
                McapRecord::AttachmentIndex(ai) => {
                    map.starts.insert(usize::try_from(ai.offset).ok()?);
                }
                McapRecord::MetadataIndex(mi) => {
                    map.starts.insert(usize::try_from(mi.offset).ok()?);
                }
                McapRecord::Statistics(st) => map.messages = Some(st.message_count),
                _ => {}
            }
            pos = end;
        }
        // The data end record (9 + 4 bytes) sits just before the summary.
        if let Some(de) = summary_start.checked_sub(13)
            && buf[de] == op::DATA_END
        {
            map.starts.insert(de);
        }
        map.starts.insert(summary_start);
        Some(map)
    }
}

/// Where to resume reading after damage at `pos`: the next record the summary indexes, or
/// (without a summary) the next byte where a whole valid record starts.
fn resync(buf: &[u8], pos: usize, map: Option<&SummaryMap>) -> Option<usize> {
    if let Some(m) = map {
        return m.starts.range(pos + 1..).next().copied();
    }
    (pos + 1..buf.len().saturating_sub(9)).find(|&p| valid_record_at(buf, p))
}

/// Parses one record body, turning any panic of the parser into an error (a damaged file must
/// never bring the reader down).
fn parse(opcode: u8, body: &[u8]) -> std::result::Result<McapRecord<'_>, String> {
    match catch_unwind(AssertUnwindSafe(|| mcap::parse_record(opcode, body))) {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("the record is malformed".into()),
    }
}

/// Decompresses one chunk record (`record` is its opcode, length and body) and hands each
/// inner record to `f`. The whole chunk is decompressed and checked against its CRC before any
/// inner record is parsed, and no inner record may claim more than `limit` bytes, so damaged
/// data is an error, never a wild allocation.
fn for_each_in_chunk(
    record: &[u8],
    limit: usize,
    mut f: impl FnMut(McapRecord<'_>),
) -> std::result::Result<(), String> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let run = || -> std::result::Result<(), String> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_validate_chunk_crcs(true)
                .with_record_length_limit(limit),
        );
        let mut rest = record;
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| e.to_string())? {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                LinearReadEvent::Record { data, opcode } => {
                    f(mcap::parse_record(opcode, data).map_err(|e| e.to_string())?)
                }
            }
        }
        Ok(())
    };
    match catch_unwind(AssertUnwindSafe(run)) {
        Ok(r) => r,
        Err(_) => Err("its content is malformed".into()),
    }
}

struct ChannelDef {
    topic: String,
    schema_id: u16,
    metadata: BTreeMap<String, String>,
}

fn signals_of(metadata: &BTreeMap<String, String>, topic: &str) -> Vec<SignalInfo> {
    #[derive(Deserialize)]
    struct Described {
        name: String,
        field: String,
        unit: String,
        #[serde(default)]
        metadata: BTreeMap<String, String>,
    }
    let Some(kind) = metadata
        .get("sledctl.signal_kind")
        .and_then(|k| SignalKind::from_name(k))
    else {
        return Vec::new();
    };
    let Some(list) = metadata
        .get("sledctl.signals")
        .and_then(|s| serde_json::from_str::<Vec<Described>>(s).ok())
    else {
        return Vec::new();
    };
    list.into_iter()
        .map(|d| SignalInfo {
            name: d.name,
            unit: d.unit,
            kind,
            topic: topic.to_string(),
            field: d.field,
            messages: 0,
            first_s: None,
            last_s: None,
            metadata: d.metadata,
        })
        .collect()
}

impl Record {
    /// Opens a record, complete or truncated. A file that is not MCAP, or MCAP without a
    /// sledctl identity, is an error saying so.
    pub fn open(path: impl AsRef<Path>) -> Result<Record> {
        let path = path.as_ref();
        let bytes =
            std::fs::read(path).map_err(|e| RecordError::io(path, "reading the record", e))?;
        Record::from_bytes(path, bytes)
    }

    /// Reads a record from its bytes; `path` is only used in messages and to tell a partial
    /// file by its name.
    pub fn from_bytes(path: impl AsRef<Path>, bytes: Vec<u8>) -> Result<Record> {
        let path = path.as_ref().to_path_buf();
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            let detail = if bytes.is_empty() {
                "the file is empty".to_string()
            } else if bytes.starts_with(b"\x89PNG") {
                "it is a PNG image".to_string()
            } else {
                "it does not start with the MCAP magic bytes".to_string()
            };
            return Err(RecordError::NotMcap { path, detail });
        }
        let file_bytes = bytes.len() as u64;
        let map = SummaryMap::read(&bytes);
        let mut walker = Walker {
            buf: &bytes,
            pos: MAGIC.len(),
        };
        let mut library: Option<String> = None;
        let mut schemas: HashMap<u16, String> = HashMap::new();
        let mut channels: HashMap<u16, ChannelDef> = HashMap::new();
        let mut chunk_locs: Vec<ChunkLoc> = Vec::new();
        let mut metadata: Vec<(String, BTreeMap<String, String>)> = Vec::new();
        let mut attachments = Vec::new();
        let mut counts: HashMap<u16, (u64, u64, u64)> = HashMap::new(); // (count, first, last)
        let mut loss_msgs: BTreeMap<(String, String), LossJson> = BTreeMap::new();
        let mut outcome_msg: Option<OutcomeJson> = None;
        let mut damaged = 0usize;
        let mut damaged_records = 0usize;
        // Messages the damaged chunks held, from their message indexes; and how many damaged
        // chunks had no readable index.
        let mut lost_indexed = 0u64;
        let mut damaged_unindexed = 0usize;
        // The last record was a damaged chunk: `Some(whether an index of it was read)`.
        let mut pending: Option<bool> = None;
        fn settle(pending: &mut Option<bool>, unindexed: &mut usize) {
            if pending.take() == Some(false) {
                *unindexed += 1;
            }
        }
        let mut problems: Vec<String> = Vec::new();
        let mut data_end = false;
        let mut footer_ok = false;
        let mut readable = MAGIC.len() as u64;
        let mut first_record = true;

        loop {
            let at = walker.pos;
            let step = walker.next();
            // The framing is lost at `at` (a damaged length or opcode): resume at the next
            // valid record, or stop there when there is none (a cut file).
            let lost_framing = match &step {
                Step::Cut(_) => !first_record,
                Step::Record(_, c, _) => !first_record && !known_opcode(*c) && *c < 0x80,
                Step::End => false,
            };
            if lost_framing && let Some(next) = resync(&bytes, at, map.as_ref()) {
                if bytes[at] == op::CHUNK
                    || map.as_ref().is_some_and(|m| m.chunk_starts.contains(&at))
                {
                    damaged += 1;
                    settle(&mut pending, &mut damaged_unindexed);
                    pending = Some(false);
                } else {
                    damaged_records += 1;
                }
                problems.push(format!(
                        "the record at byte {at} has a damaged length or type; {} bytes skipped, reading resumed at byte {next}",
                        next - at
                    ));
                walker.pos = next;
                continue;
            }
            let (offset, opcode, body) = match step {
                Step::Record(o, c, b) => (o, c, b),
                Step::End => {
                    if !footer_ok {
                        problems.push(format!(
                            "the file ends after {} bytes without a footer: the recorder never closed it",
                            bytes.len()
                        ));
                    }
                    break;
                }
                Step::Cut(why) => {
                    problems.push(why);
                    break;
                }
            };
            if first_record && opcode != op::HEADER {
                return Err(RecordError::NotMcap {
                    path,
                    detail: "it has the MCAP magic bytes but no readable header record after them"
                        .into(),
                });
            }
            first_record = false;
            let end = walker.pos as u64;
            if opcode == op::MESSAGE_INDEX {
                if pending.is_some()
                    && let Ok(McapRecord::MessageIndex(ix)) = parse(opcode, body)
                {
                    lost_indexed += ix.records.len() as u64;
                    pending = Some(true);
                }
                readable = end;
                continue;
            }
            settle(&mut pending, &mut damaged_unindexed);
            let rec = match parse(opcode, body) {
                Ok(r) => r,
                Err(e) if opcode == op::HEADER => {
                    problems.push(format!(
                        "{} at byte {offset} is unreadable ({e}); reading stopped there",
                        opcode_name(opcode)
                    ));
                    break;
                }
                Err(e) => {
                    // With a sound boundary after it, only this record is damaged: skip it by
                    // its length. Otherwise its length is damaged too: resynchronise.
                    let next = if boundary_ok(&bytes, end as usize) {
                        Some(end as usize)
                    } else {
                        resync(&bytes, offset, map.as_ref())
                    };
                    if opcode == op::CHUNK {
                        damaged += 1;
                        pending = Some(false);
                    } else {
                        damaged_records += 1;
                    }
                    let Some(next) = next else {
                        problems.push(format!(
                            "{} at byte {offset} is unreadable ({e}) and nothing readable follows it; reading stopped there",
                            opcode_name(opcode)
                        ));
                        break;
                    };
                    problems.push(format!(
                        "{} at byte {offset} is damaged ({e}); skipped",
                        opcode_name(opcode)
                    ));
                    readable = next as u64;
                    walker.pos = next;
                    continue;
                }
            };
            readable = end;
            match rec {
                McapRecord::Header(h) => library = Some(h.library),
                McapRecord::Schema { header, .. } => {
                    schemas.insert(header.id, header.name);
                }
                McapRecord::Channel(c) => {
                    channels.entry(c.id).or_insert(ChannelDef {
                        topic: c.topic,
                        schema_id: c.schema_id,
                        metadata: c.metadata,
                    });
                }
                McapRecord::Chunk { header, .. } => {
                    let limit = chunk_limit(&header, &metadata);
                    let record_range = offset..walker.pos;
                    if header.uncompressed_size > limit as u64 {
                        damaged += 1;
                        problems.push(format!(
                            "the chunk at byte {offset} is damaged (it claims {} bytes uncompressed); skipped",
                            header.uncompressed_size
                        ));
                        pending = Some(false);
                        continue;
                    }
                    let mut found_channels: Vec<(u16, ChannelDef)> = Vec::new();
                    let mut found_schemas: Vec<(u16, String)> = Vec::new();
                    let mut msgs: Vec<(u16, u64)> = Vec::new();
                    let mut special: Vec<(u16, Vec<u8>)> = Vec::new();
                    let is_special =
                        |id: u16, chans: &HashMap<u16, ChannelDef>, found: &[(u16, ChannelDef)]| {
                            let topic = chans.get(&id).map(|c| c.topic.as_str()).or_else(|| {
                                found
                                    .iter()
                                    .find(|(i, _)| *i == id)
                                    .map(|(_, c)| c.topic.as_str())
                            });
                            matches!(topic, Some(TOPIC_LOSS) | Some(TOPIC_OUTCOME))
                        };
                    let r =
                        for_each_in_chunk(
                            &bytes[record_range.clone()],
                            limit,
                            |inner| match inner {
                                McapRecord::Schema { header, .. } => {
                                    found_schemas.push((header.id, header.name))
                                }
                                McapRecord::Channel(c) => found_channels.push((
                                    c.id,
                                    ChannelDef {
                                        topic: c.topic,
                                        schema_id: c.schema_id,
                                        metadata: c.metadata,
                                    },
                                )),
                                McapRecord::Message { header, data } => {
                                    msgs.push((header.channel_id, header.log_time));
                                    if is_special(header.channel_id, &channels, &found_channels) {
                                        special.push((header.channel_id, data.into_owned()));
                                    }
                                }
                                _ => {}
                            },
                        );
                    if let Err(e) = r {
                        damaged += 1;
                        problems.push(format!(
                            "the chunk at byte {offset} is damaged ({e}); skipped"
                        ));
                        pending = Some(false);
                        // Its length may be what is damaged: then resume at the next record.
                        if !boundary_ok(&bytes, walker.pos)
                            && let Some(next) = resync(&bytes, offset, map.as_ref())
                        {
                            walker.pos = next;
                        }
                        continue;
                    }
                    for (id, name) in found_schemas {
                        schemas.entry(id).or_insert(name);
                    }
                    for (id, def) in found_channels {
                        channels.entry(id).or_insert(def);
                    }
                    let mut in_chunk = BTreeSet::new();
                    for (id, t) in msgs {
                        in_chunk.insert(id);
                        let c = counts.entry(id).or_insert((0, t, t));
                        c.0 += 1;
                        c.1 = c.1.min(t);
                        c.2 = c.2.max(t);
                    }
                    for (id, data) in special {
                        match channels.get(&id).map(|c| c.topic.as_str()) {
                            Some(TOPIC_LOSS) => {
                                if let Ok(l) = serde_json::from_slice::<LossJson>(&data) {
                                    let key = (l.topic.clone(), l.producer.clone());
                                    let newer = loss_msgs
                                        .get(&key)
                                        .is_none_or(|old| l.lost_total >= old.lost_total);
                                    if newer {
                                        loss_msgs.insert(key, l);
                                    }
                                }
                            }
                            Some(TOPIC_OUTCOME) => {
                                if let Ok(o) = serde_json::from_slice::<OutcomeJson>(&data) {
                                    outcome_msg = Some(o);
                                }
                            }
                            _ => {}
                        }
                    }
                    chunk_locs.push(ChunkLoc {
                        record: record_range,
                        limit,
                        channels: in_chunk,
                    });
                }
                McapRecord::Metadata(m) => metadata.push((m.name, m.metadata)),
                McapRecord::Attachment { header, data, .. } => attachments.push(Attachment {
                    name: header.name,
                    media_type: header.media_type,
                    log_time_ns: header.log_time,
                    data: data.into_owned(),
                }),
                McapRecord::DataEnd(_) => data_end = true,
                McapRecord::Footer(footer) => {
                    let rest = &bytes[walker.pos..];
                    if footer.summary_start != 0 && map.is_none() {
                        damaged_records += 1;
                        problems.push(format!(
                            "the footer at byte {offset}, or the summary it points to (at byte {}), is damaged; the data were read without them",
                            footer.summary_start
                        ));
                    }
                    if rest == MAGIC {
                        footer_ok = data_end;
                        readable = file_bytes;
                    } else {
                        problems.push(format!(
                            "the footer at byte {offset} is not followed by exactly the closing magic"
                        ));
                    }
                    break;
                }
                McapRecord::Message { header, .. } => {
                    // Our writer never writes messages outside chunks; count a foreign one.
                    let t = header.log_time;
                    let c = counts.entry(header.channel_id).or_insert((0, t, t));
                    c.0 += 1;
                }
                _ => {}
            }
        }

        let Some(library) = library else {
            return Err(RecordError::NotMcap {
                path,
                detail: "it has the MCAP magic bytes but no readable header record after them"
                    .into(),
            });
        };
        let identity = metadata
            .iter()
            .rev()
            .find(|(n, _)| n == META_RECORD)
            .map(|(_, m)| m.clone());
        let ours = library.starts_with(LIBRARY_PREFIX);
        if identity.is_none() && !ours {
            return Err(RecordError::NotSledctlRecord {
                path,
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
        let has_identity = identity.is_some();
        let spec = identity
            .as_ref()
            .and_then(|m| m.get(META_JSON_KEY))
            .and_then(|j| serde_json::from_str::<RecordSpec>(j).ok())
            .unwrap_or_else(|| RecordSpec {
                test_id: test_id_from_path(&path),
                rig: String::new(),
                pulse: String::new(),
                seat: String::new(),
                software: String::new(),
                started_unix_ns: 0,
                time_origin_ns: counts.values().map(|c| c.1).min().unwrap_or(0),
            });
        if !has_identity {
            problems.push(format!("the {META_RECORD} identity is missing"));
        }
        let origin = spec.time_origin_ns;
        let to_s = |ns: u64| (ns as i128 - origin as i128) as f64 / 1e9;

        let mut by_topic: BTreeMap<String, TopicAcc> = BTreeMap::new();
        let mut channel_topic_name: HashMap<u16, String> = HashMap::new();
        for (id, def) in &channels {
            channel_topic_name.insert(*id, def.topic.clone());
            by_topic
                .entry(def.topic.clone())
                .or_insert_with(|| TopicAcc {
                    info: TopicInfo {
                        topic: def.topic.clone(),
                        schema: schemas.get(&def.schema_id).cloned().unwrap_or_default(),
                        kind: def
                            .metadata
                            .get("sledctl.kind")
                            .cloned()
                            .unwrap_or_default(),
                        messages: 0,
                        first_s: None,
                        last_s: None,
                        signals: signals_of(&def.metadata, &def.topic),
                        metadata: def.metadata.clone(),
                    },
                    first_ns: None,
                    last_ns: None,
                });
        }
        let mut total = 0u64;
        let (mut all_first, mut all_last) = (None::<u64>, None::<u64>);
        for (id, (n, first, last)) in &counts {
            total += n;
            all_first = Some(all_first.map_or(*first, |a| a.min(*first)));
            all_last = Some(all_last.map_or(*last, |a| a.max(*last)));
            if let Some(acc) = channel_topic_name.get(id).and_then(|t| by_topic.get_mut(t)) {
                acc.info.messages += n;
                acc.first_ns = Some(acc.first_ns.map_or(*first, |a| a.min(*first)));
                acc.last_ns = Some(acc.last_ns.map_or(*last, |a| a.max(*last)));
            }
        }
        let topics: Vec<TopicInfo> = by_topic
            .into_values()
            .map(|mut acc| {
                acc.info.first_s = acc.first_ns.map(to_s);
                acc.info.last_s = acc.last_ns.map(to_s);
                for s in &mut acc.info.signals {
                    s.messages = acc.info.messages;
                    s.first_s = acc.info.first_s;
                    s.last_s = acc.info.last_s;
                }
                acc.info
            })
            .collect();
        let channel_topic = channel_topic_name
            .iter()
            .filter_map(|(id, t)| {
                topics
                    .iter()
                    .position(|ti| &ti.topic == t)
                    .map(|i| (*id, i))
            })
            .collect();

        settle(&mut pending, &mut damaged_unindexed);
        // Closed by the recorder: a footer, or (the footer itself damaged) the data end record
        // and the closing magic.
        let complete = footer_ok || (data_end && bytes.ends_with(MAGIC));
        if complete && !footer_ok {
            damaged_records += 1;
            problems.push(
                "the footer is damaged, but the data end record and the closing magic are there"
                    .into(),
            );
        }
        let total_chunks = map.as_ref().map_or(chunk_locs.len() + damaged, |m| {
            m.chunks.max(chunk_locs.len())
        });
        let damaged_chunks = damaged.max(total_chunks - chunk_locs.len());
        let lost_messages_estimate = match map.as_ref().and_then(|m| m.messages) {
            Some(written) => written.saturating_sub(total),
            None => {
                let mean = total.checked_div(chunk_locs.len() as u64).unwrap_or(0);
                lost_indexed + mean * damaged_unindexed as u64
            }
        };
        let state = if !complete {
            FileState::Truncated
        } else if damaged_chunks > 0 || damaged_records > 0 {
            FileState::Damaged
        } else {
            FileState::Complete
        };
        let outcome_meta = metadata
            .iter()
            .rev()
            .find(|(n, _)| n == META_OUTCOME)
            .map(|(_, m)| m.clone());
        let ending = if !complete {
            Ending::Truncated
        } else {
            let word = outcome_meta
                .as_ref()
                .and_then(|m| m.get("outcome").cloned())
                .or_else(|| outcome_msg.as_ref().map(|o| o.outcome.clone()));
            let reason = outcome_meta
                .as_ref()
                .and_then(|m| m.get("reason").cloned())
                .or_else(|| outcome_msg.as_ref().map(|o| o.reason.clone()))
                .unwrap_or_default();
            match word.as_deref() {
                Some("completed") => Ending::Completed,
                Some("aborted") => Ending::Aborted { reason },
                _ => Ending::Aborted {
                    reason: "the record was closed without an outcome".into(),
                },
            }
        };
        let losses = loss_msgs
            .into_values()
            .map(|l| Loss {
                topic: l.topic,
                producer: l.producer,
                lost: l.lost_total,
                first_s: to_s(l.first_lost_time.to_ns()),
                last_s: to_s(l.last_lost_time.to_ns()),
            })
            .collect();
        let integrity = Integrity {
            state,
            complete,
            file_bytes,
            readable_bytes: readable,
            chunks: chunk_locs.len(),
            total_chunks,
            damaged_chunks,
            damaged_records,
            messages: total,
            lost_messages_estimate,
            first_s: all_first.map(to_s),
            last_s: all_last.map(to_s),
            partial_name: is_partial(&path),
            problem: if problems.is_empty() {
                None
            } else {
                Some(problems.join("; "))
            },
        };
        Ok(Record {
            path,
            bytes,
            library,
            spec,
            has_identity,
            ending,
            integrity,
            topics,
            channel_topic,
            chunks: chunk_locs,
            metadata,
            attachments,
            losses,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The record's identity (test id, rig, pulse, seat, software, start, time origin). For a
    /// record cut before its identity was written, the test id comes from the file name.
    pub fn spec(&self) -> &RecordSpec {
        &self.spec
    }

    /// Whether the `sledctl.record` identity was found.
    pub fn has_identity(&self) -> bool {
        self.has_identity
    }

    /// The MCAP header's `library` field.
    pub fn library(&self) -> &str {
        &self.library
    }

    pub fn ending(&self) -> &Ending {
        &self.ending
    }

    pub fn integrity(&self) -> &Integrity {
        &self.integrity
    }

    /// Messages lost to full queues, per topic and producer (empty when nothing was lost).
    pub fn losses(&self) -> &[Loss] {
        &self.losses
    }

    pub fn lost_messages(&self) -> u64 {
        self.losses.iter().map(|l| l.lost).sum()
    }

    /// `ns` of log time as s on the record's time axis.
    pub fn time_s(&self, log_time_ns: u64) -> f64 {
        (log_time_ns as i128 - self.spec.time_origin_ns as i128) as f64 / 1e9
    }

    /// Every topic, by name.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.topic == name)
    }

    /// Every channel in engineering units, across all signal topics.
    pub fn signals(&self) -> Vec<&SignalInfo> {
        self.topics.iter().flat_map(|t| t.signals.iter()).collect()
    }

    /// Finds a channel by `<topic>.<field>` (`/measured/sled.accel`) or by name
    /// (`belt_load`). A name several kinds share means the measured one when there is exactly
    /// one; otherwise it is ambiguous, and the error lists the full names.
    pub fn find_signal(&self, name: &str) -> Result<&SignalInfo> {
        let all = self.signals();
        if let Some(s) = all.iter().find(|s| s.path() == name) {
            return Ok(s);
        }
        let by_name: Vec<&&SignalInfo> = all.iter().filter(|s| s.name == name).collect();
        match by_name.as_slice() {
            [one] => return Ok(one),
            [] => {}
            many => {
                let measured: Vec<&&&SignalInfo> = many
                    .iter()
                    .filter(|s| s.kind == SignalKind::Measured)
                    .collect();
                if let [one] = measured.as_slice() {
                    return Ok(one);
                }
                return Err(RecordError::AmbiguousChannel {
                    path: self.path.clone(),
                    name: name.to_string(),
                    candidates: many.iter().map(|s| s.path()).collect::<Vec<_>>().join(", "),
                });
            }
        }
        let mut available: Vec<String> = all.iter().map(|s| s.name.clone()).collect();
        available.sort();
        available.dedup();
        Err(RecordError::NoSuchChannel {
            path: self.path.clone(),
            name: name.to_string(),
            available: if available.is_empty() {
                "no signal channels".into()
            } else {
                available.join(", ")
            },
        })
    }

    /// Calls `f(log_time_ns, data)` for each message of `topic` in the intact chunks.
    fn for_each_message(&self, topic: &str, mut f: impl FnMut(u64, &[u8])) {
        let ids: BTreeSet<u16> = self
            .channel_topic
            .iter()
            .filter(|(_, i)| self.topics[**i].topic == topic)
            .map(|(id, _)| *id)
            .collect();
        for c in &self.chunks {
            if c.channels.is_disjoint(&ids) {
                continue;
            }
            // Every chunk kept was decoded once at open, so this cannot fail now.
            let _ = for_each_in_chunk(&self.bytes[c.record.clone()], c.limit, |rec| {
                if let McapRecord::Message { header, data } = rec
                    && ids.contains(&header.channel_id)
                {
                    f(header.log_time, &data);
                }
            });
        }
    }

    /// Every channel of one signal topic, decoded together (each message parsed once).
    pub fn group_series(&self, topic: &str) -> Result<Vec<Series>> {
        let Some(info) = self.topic(topic).filter(|t| !t.signals.is_empty()) else {
            return Err(RecordError::NoSuchChannel {
                path: self.path.clone(),
                name: topic.to_string(),
                available: self
                    .topics
                    .iter()
                    .filter(|t| !t.signals.is_empty())
                    .map(|t| t.topic.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        let fields: Vec<String> = info.signals.iter().map(|s| s.field.clone()).collect();
        let mut rows: Vec<(u64, Vec<f64>)> = Vec::with_capacity(info.messages as usize);
        let mut out = vec![f64::NAN; fields.len()];
        self.for_each_message(topic, |t, data| {
            if encode::parse_row(data, &fields, &mut out).is_err() {
                out.iter_mut().for_each(|v| *v = f64::NAN);
            }
            rows.push((t, out.clone()));
        });
        rows.sort_by_key(|(t, _)| *t);
        let time_s: Vec<f64> = rows.iter().map(|(t, _)| self.time_s(*t)).collect();
        Ok(info
            .signals
            .iter()
            .enumerate()
            .map(|(k, s)| Series {
                name: s.name.clone(),
                unit: s.unit.clone(),
                kind: s.kind,
                topic: s.topic.clone(),
                time_s: time_s.clone(),
                values: rows.iter().map(|(_, v)| v[k]).collect(),
            })
            .collect())
    }

    /// One channel as a time series in its engineering unit (see [`Record::find_signal`] for
    /// the names accepted).
    pub fn series(&self, name: &str) -> Result<Series> {
        let info = self.find_signal(name)?;
        let (topic, field) = (info.topic.clone(), info.field.clone());
        let group = self.group_series(&topic)?;
        let info_signals = &self
            .topic(&topic)
            .map(|t| t.signals.clone())
            .unwrap_or_default();
        let k = info_signals
            .iter()
            .position(|s| s.field == field)
            .unwrap_or(0);
        group
            .into_iter()
            .nth(k)
            .ok_or_else(|| RecordError::NoSuchChannel {
                path: self.path.clone(),
                name: name.to_string(),
                available: String::new(),
            })
    }

    /// Raw CAN frames, of one bus or (with `None`) of all, in log-time order.
    pub fn can_frames(&self, bus: Option<&str>) -> Vec<FrameRecord> {
        let mut out = Vec::new();
        for t in &self.topics {
            if t.kind != "can" {
                continue;
            }
            let name = t
                .topic
                .strip_prefix("/can/")
                .unwrap_or(&t.topic)
                .to_string();
            if bus.is_some_and(|b| b != name) {
                continue;
            }
            self.for_each_message(&t.topic, |log_time_ns, data| {
                if let Ok(f) = serde_json::from_slice::<FrameJson>(data) {
                    out.push(FrameRecord {
                        bus: name.clone(),
                        log_time_ns,
                        frame: f.to_frame(),
                    });
                }
            });
        }
        out.sort_by_key(|f| f.log_time_ns);
        out
    }

    /// The `/events` log, in log-time order.
    pub fn events(&self) -> Vec<EventRecord> {
        let mut out = Vec::new();
        self.for_each_message(TOPIC_EVENTS, |t, data| {
            if let Ok(l) = serde_json::from_slice::<LogJson>(data) {
                out.push(EventRecord {
                    time_s: self.time_s(t),
                    log_time_ns: t,
                    level: Level::from_foxglove(l.level),
                    source: l.name,
                    text: l.message,
                });
            }
        });
        out.sort_by_key(|e| e.log_time_ns);
        out
    }

    /// State machine transitions, in time order.
    pub fn state_transitions(&self) -> Vec<StateRecord> {
        let mut out: Vec<(u64, StateRecord)> = Vec::new();
        self.for_each_message(TOPIC_STATE, |t, data| {
            if let Ok(s) = serde_json::from_slice::<StateJson>(data) {
                out.push((
                    t,
                    StateRecord {
                        time_s: self.time_s(t),
                        from: s.from,
                        to: s.to,
                    },
                ));
            }
        });
        out.sort_by_key(|(t, _)| *t);
        out.into_iter().map(|(_, s)| s).collect()
    }

    /// Every metadata record, in file order.
    pub fn metadata_records(&self) -> &[(String, BTreeMap<String, String>)] {
        &self.metadata
    }

    /// The last metadata record called `name`.
    pub fn metadata(&self, name: &str) -> Option<&BTreeMap<String, String>> {
        self.metadata
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, m)| m)
    }

    /// The last metadata record called `name`, written with
    /// [`crate::Recorder::add_metadata_from`], as the value it was written from.
    pub fn metadata_as<T: serde::de::DeserializeOwned>(&self, name: &str) -> Result<Option<T>> {
        let Some(json) = self.metadata(name).and_then(|m| m.get(META_JSON_KEY)) else {
            return Ok(None);
        };
        serde_json::from_str(json)
            .map(Some)
            .map_err(|cause| RecordError::Json {
                context: format!("{}: metadata {name}", self.path.display()),
                cause,
            })
    }

    /// The host's summary (peaks), when it wrote one.
    pub fn summary(&self) -> Option<RecordSummary> {
        self.metadata_as(META_SUMMARY).ok().flatten()
    }

    /// This record as a line of `log list`.
    pub fn listing(&self) -> Listing {
        let field = |k: &str| {
            self.metadata(META_RECORD)
                .and_then(|m| m.get(k))
                .cloned()
                .unwrap_or_default()
        };
        Listing {
            path: self.path.clone(),
            test_id: self.spec.test_id.clone(),
            started_utc: field("started_utc"),
            rig: self.spec.rig.clone(),
            pulse: self.spec.pulse.clone(),
            seat: self.spec.seat.clone(),
            ending: self.ending.clone(),
            file_bytes: self.integrity.file_bytes,
            lost_messages: self
                .metadata(META_OUTCOME)
                .and_then(|m| m.get("lost_messages"))
                .and_then(|v| v.parse().ok()),
            peaks: self.summary().map(|s| s.peaks).unwrap_or_default(),
        }
    }

    pub fn attachments(&self) -> &[Attachment] {
        &self.attachments
    }

    pub fn attachment(&self, name: &str) -> Option<&Attachment> {
        self.attachments.iter().rev().find(|a| a.name == name)
    }
}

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
