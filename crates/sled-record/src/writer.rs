//! The recorder: the owner's handle ([`Recorder`]) and the writer thread behind it.
//!
//! Life of a record:
//! 1. [`Recorder::create`] opens `<dir>/<test-id>.mcap.partial` (never overwriting anything),
//!    writes the MCAP header and the `sledctl.record` identity, syncs, and starts the writer
//!    thread. From then on the file on disk is always a readable MCAP prefix.
//! 2. The caller registers topics ([`Recorder::add_group`], [`Recorder::add_can_bus`], ...)
//!    and makes one [`Producer`] per thread. Producers push into their own SPSC queues.
//! 3. The writer thread drains the queues, encodes JSON, and writes zstd chunks. A chunk is
//!    closed (written whole, then flushed to the OS) when it spans `flush_interval` of log
//!    time, or is `flush_interval` old by the wall clock, or holds `max_chunk_bytes`: that is
//!    the crash-safe point. A helper thread then `fdatasync`s, so power loss loses at most the
//!    chunks not yet synced and the writer never waits on the disk.
//! 4. [`Recorder::finish`] (or [`Recorder::abort`]) drains everything, writes the outcome (a
//!    `/record/outcome` message, a line on `/events`, and the `sledctl.outcome` metadata
//!    record), the MCAP summary and footer, syncs, and renames the file to `<test-id>.mcap`.
//!
//! A record dropped without being closed is closed as aborted ("record dropped without being
//! closed"); a process that dies leaves the `.mcap.partial` file, which the reader reads up to
//! its last closed chunk and reports as truncated.

use std::collections::{BTreeMap, HashSet};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use serde::Serialize;

use crate::encode::{self, RowKeys, TimeJson};
use crate::error::{RecordError, Result};
use crate::names::{self, *};
use crate::queue::*;
use crate::types::*;

type McapWriter = mcap::Writer<NoSeek<BufWriter<Sink>>>;

/// Where the record's bytes go: the `.mcap.partial` file until a write to it fails (a full
/// disk, a failing drive), then memory, up to a bound. A record kept in memory is written
/// whole to the fallback directory when it closes ([`RecordOptions::fallback_dir`]).
struct Sink {
    out: Box<dyn Write + Send>,
    /// Bytes the file took.
    written: u64,
    /// Everything after `written`, once the file failed.
    spill: Option<Vec<u8>>,
    limit: usize,
    /// Why the file failed (set once; read by the writer's status).
    why: Arc<OnceLock<String>>,
}

impl Sink {
    fn spill(&mut self, e: &std::io::Error) -> &mut Vec<u8> {
        let _ = self.why.set(e.to_string());
        self.spill.get_or_insert_with(Vec::new)
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let limit = self.limit;
        let spill = match &mut self.spill {
            Some(s) => s,
            None => match self.out.write(buf) {
                Ok(n) => {
                    self.written += n as u64;
                    return Ok(n);
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => return Err(e),
                Err(e) => self.spill(&e),
            },
        };
        if spill.len() + buf.len() > limit {
            return Err(std::io::Error::other(format!(
                "the file failed and the {} of memory the record may use instead are full",
                crate::space::human_bytes(limit as u64)
            )));
        }
        spill.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.spill.is_none()
            && let Err(e) = self.out.flush()
        {
            self.spill(&e);
        }
        Ok(())
    }
}

/// Chunk compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    /// zstd at the given level (1 is fastest; the MCAP default is 3).
    Zstd {
        level: u32,
    },
    Lz4,
    None,
}

/// How a record is written. The defaults suit a shot at the example rig's rates.
#[derive(Clone, Debug)]
pub struct RecordOptions {
    /// Close a chunk once it spans this much log time, or is this old by the wall clock.
    pub flush_interval: Duration,
    /// Close a chunk once it holds this many (uncompressed) bytes.
    pub max_chunk_bytes: u64,
    pub compression: Compression,
    /// Items each producer queue holds (each item is about 150 bytes).
    pub queue_capacity: usize,
    /// `fdatasync` each closed chunk (from a helper thread), so power loss loses at most the
    /// chunk being synced; a killed process loses only the open chunk either way.
    pub sync_chunks: bool,
    /// How long the writer sleeps when every queue is empty.
    pub idle_sleep: Duration,
    /// Reserve this many bytes for the file when it is created (the record's estimated size,
    /// [`crate::space`]), so a disk filled by something else during the shot cannot cost it;
    /// 0: no reservation. Given back when the record closes.
    pub reserve_bytes: u64,
    /// Where the whole record is written when writing its file fails; `None`: nowhere (the
    /// record then fails at close with what the disk took left in the partial file).
    pub fallback_dir: Option<PathBuf>,
    /// The most memory the record's data may take once its file failed.
    pub max_memory_bytes: usize,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            flush_interval: Duration::from_millis(250),
            max_chunk_bytes: 4 << 20,
            compression: Compression::Zstd { level: 1 },
            queue_capacity: 1 << 16,
            sync_chunks: true,
            idle_sleep: Duration::from_millis(1),
            reserve_bytes: 0,
            fallback_dir: None,
            max_memory_bytes: DEFAULT_MAX_MEMORY_BYTES,
        }
    }
}

/// The default bound on the memory a record may use once its file failed: a shot's record is
/// megabytes (docs/performance.md), so this holds many times a long shot.
pub const DEFAULT_MAX_MEMORY_BYTES: usize = 256 << 20;

/// One producer queue's statistics.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct QueueStats {
    pub name: String,
    pub capacity: usize,
    /// The most items found waiting when the writer came to drain it.
    pub worst_fill: usize,
    /// Items drained from it.
    pub items: u64,
    /// Items it lost to a full queue.
    pub lost: u64,
}

/// Messages lost on one topic from one producer.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct LossReport {
    pub topic: String,
    pub producer: String,
    pub lost: u64,
    pub first_lost_ns: u64,
    pub last_lost_ns: u64,
}

/// The writer's progress, for the host's watchdogs and for tests.
#[derive(Clone, Debug, Default)]
pub struct Status {
    pub messages_written: u64,
    /// Messages in closed chunks: these survive the process being killed.
    pub messages_durable: u64,
    pub durable_by_topic: BTreeMap<String, u64>,
    pub chunks_closed: u64,
    /// Chunks `fdatasync`ed (power-loss safe), when `sync_chunks` is on.
    pub chunks_synced: u64,
    pub lost_messages: u64,
    pub queues: Vec<QueueStats>,
    /// Set when the writer failed (disk full, ...): nothing more is being recorded.
    pub failed: Option<String>,
    /// Set when writing the file failed and the record is being kept in memory, for the
    /// fallback directory: why the file failed.
    pub in_memory: Option<String>,
}

/// What [`Recorder::finish`] hands back.
#[derive(Clone, Debug)]
pub struct FinishedRecord {
    /// The finished file, `<dir>/<test-id>.mcap`.
    pub path: PathBuf,
    pub outcome: Outcome,
    pub messages: u64,
    pub chunks: u64,
    pub bytes: u64,
    pub lost_messages: u64,
    pub losses: Vec<LossReport>,
    pub queues: Vec<QueueStats>,
    /// Set when the record's directory failed and the record was written to the fallback
    /// directory instead (`path` is there): why the directory failed.
    pub fallback: Option<String>,
}

pub(crate) enum TopicBody {
    Can,
    Group { fields: Vec<String> },
    Log,
    State,
    Loss,
    Outcome,
}

pub(crate) struct TopicDef {
    name: String,
    schema_name: String,
    schema: String,
    metadata: BTreeMap<String, String>,
    body: TopicBody,
}

enum Control {
    AddTopic(u16, TopicDef),
    AddQueue {
        consumer: rtrb::Consumer<Item>,
        shared: Arc<ProducerShared>,
    },
    Metadata(Metadata),
    Attachment(mcap::Attachment<'static>),
    Flush(mpsc::Sender<()>),
    Finish(Outcome),
}

static NEXT_RECORDER: AtomicU32 = AtomicU32::new(1);

/// The owner's handle on one record being written. Register topics and make producers
/// before or during the test; close it with [`Recorder::finish`] or [`Recorder::abort`].
pub struct Recorder {
    nonce: u32,
    partial: PathBuf,
    final_path: PathBuf,
    options: RecordOptions,
    control: mpsc::Sender<Control>,
    closed: Arc<AtomicBool>,
    status: Arc<Mutex<Status>>,
    thread: Option<JoinHandle<Result<FinishedRecord>>>,
    topic_names: HashSet<String>,
    signal_names: HashSet<(SignalKind, String)>,
    next_topic: u16,
    producer_names: HashSet<String>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.partial)
            .field("topics", &self.topic_names.len())
            .finish()
    }
}

fn mcap_err<'a>(
    path: &'a Path,
    action: &'static str,
) -> impl FnOnce(mcap::McapError) -> RecordError + 'a {
    move |cause| RecordError::Mcap {
        path: path.to_path_buf(),
        action,
        cause,
    }
}

/// Turns a serialisable value into a flat metadata map (`a.b.c` keys, scalars as text, arrays
/// as JSON text) plus its exact JSON under [`META_JSON_KEY`].
pub fn flatten_metadata(value: &impl Serialize, context: &str) -> Result<BTreeMap<String, String>> {
    let v = serde_json::to_value(value).map_err(|cause| RecordError::Json {
        context: format!("metadata {context}"),
        cause,
    })?;
    let mut map = BTreeMap::new();
    fn walk(prefix: &str, v: &serde_json::Value, map: &mut BTreeMap<String, String>) {
        match v {
            serde_json::Value::Object(obj) => {
                for (k, child) in obj {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, child, map);
                }
            }
            serde_json::Value::String(s) => {
                map.insert(prefix.to_string(), s.clone());
            }
            serde_json::Value::Null => {
                map.insert(prefix.to_string(), String::new());
            }
            other => {
                map.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let root = if v.is_object() { "" } else { "value" };
    walk(root, &v, &mut map);
    map.insert(META_JSON_KEY.to_string(), v.to_string());
    Ok(map)
}

impl Recorder {
    /// Starts the record of one test in `dir` (created if missing): `<test-id>.mcap.partial`
    /// until it is closed. Refuses to overwrite a finished or partial record of the same id.
    pub fn create(dir: &Path, spec: &RecordSpec, options: RecordOptions) -> Result<Recorder> {
        Recorder::create_with_sink(dir, spec, options, |f| Box::new(f))
    }

    /// [`Recorder::create`], with the file's writes going through `wrap` (tests put a sink
    /// there that fails after so many bytes, as a full disk does).
    pub fn create_with_sink(
        dir: &Path,
        spec: &RecordSpec,
        options: RecordOptions,
        wrap: impl FnOnce(File) -> Box<dyn Write + Send>,
    ) -> Result<Recorder> {
        check_test_id(&spec.test_id)?;
        if options.queue_capacity == 0 {
            return Err(RecordError::Limit {
                what: "queue items (queue_capacity must be at least 1)",
                max: 0,
            });
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| RecordError::io(dir, "creating the log directory", e))?;
        let final_path = record_path(dir, &spec.test_id);
        let partial = partial_path(dir, &spec.test_id);
        if final_path.exists() {
            return Err(RecordError::Exists { path: final_path });
        }
        let file = match OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&partial)
        {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                return Err(RecordError::Exists { path: partial });
            }
            Err(e) => return Err(RecordError::io(&partial, "creating the record", e)),
        };
        if options.reserve_bytes > 0
            && let Err(e) = crate::space::reserve(&file, options.reserve_bytes)
        {
            drop(file);
            let _ = std::fs::remove_file(&partial);
            return Err(RecordError::io(
                &partial,
                "reserving the record's estimated size",
                e,
            ));
        }
        let sync_file = file
            .try_clone()
            .map_err(|e| RecordError::io(&partial, "opening the record for syncing", e))?;
        let own_file = file
            .try_clone()
            .map_err(|e| RecordError::io(&partial, "opening the record", e))?;
        let why = Arc::new(OnceLock::new());
        let sink = Sink {
            out: wrap(file),
            written: 0,
            spill: None,
            limit: options.max_memory_bytes,
            why: why.clone(),
        };
        let (compression, level) = match options.compression {
            Compression::Zstd { level } => (Some(mcap::Compression::Zstd), level),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            Compression::None => (None, 0),
        };
        let mut mcap = mcap::WriteOptions::new()
            .compression(compression)
            .compression_level(level)
            // Compress on the writer thread itself: the benchmark's "one core".
            .compression_threads(0)
            // Chunks close only when this crate says so (it knows when, and tells Status).
            .chunk_size(None)
            // Buffer each chunk in memory and write it whole: the file only ever ends in a
            // complete record or a partial one, never a chunk header awaiting its length.
            .disable_seeking(true)
            .library(format!(
                "{LIBRARY_PREFIX} {}; mcap-rs 0.26",
                env!("CARGO_PKG_VERSION")
            ))
            .create(NoSeek::new(BufWriter::with_capacity(1 << 18, sink)))
            .map_err(mcap_err(&partial, "header"))?;

        let mut identity = flatten_metadata(spec, META_RECORD)?;
        identity.insert("format".into(), FORMAT.into());
        identity.insert("started_utc".into(), utc_rfc3339(spec.started_unix_ns));
        identity.insert(
            "flush_interval_ms".into(),
            options.flush_interval.as_millis().to_string(),
        );
        identity.insert(
            "max_chunk_bytes".into(),
            options.max_chunk_bytes.to_string(),
        );
        mcap.write_metadata(&Metadata {
            name: META_RECORD.into(),
            metadata: identity,
        })
        .map_err(mcap_err(&partial, "identity metadata"))?;
        mcap.flush()
            .map_err(mcap_err(&partial, "identity metadata"))?;
        sync_file
            .sync_data()
            .map_err(|e| RecordError::io(&partial, "syncing the new record", e))?;

        let status = Arc::new(Mutex::new(Status::default()));
        let closed = Arc::new(AtomicBool::new(false));
        let (control, control_rx) = mpsc::channel();
        let nonce = NEXT_RECORDER.fetch_add(1, Ordering::Relaxed);

        let mut rec = Recorder {
            nonce,
            partial: partial.clone(),
            final_path: final_path.clone(),
            options: options.clone(),
            control,
            closed: closed.clone(),
            status: status.clone(),
            thread: None,
            topic_names: HashSet::new(),
            signal_names: HashSet::new(),
            next_topic: FIRST_USER_TOPIC,
            producer_names: HashSet::new(),
        };
        let builtins = [
            (
                TOPIC_ID_EVENTS,
                TOPIC_EVENTS,
                "foxglove.Log",
                encode::log_schema(),
                TopicBody::Log,
                "log",
            ),
            (
                TOPIC_ID_STATE,
                TOPIC_STATE,
                "sledctl.StateTransition",
                encode::state_schema(),
                TopicBody::State,
                "state",
            ),
            (
                TOPIC_ID_LOSS,
                TOPIC_LOSS,
                "sledctl.Loss",
                encode::loss_schema(),
                TopicBody::Loss,
                "loss",
            ),
            (
                TOPIC_ID_OUTCOME,
                TOPIC_OUTCOME,
                "sledctl.Outcome",
                encode::outcome_schema(),
                TopicBody::Outcome,
                "outcome",
            ),
        ];
        let mut state = WriterState {
            path: partial.clone(),
            final_path,
            mcap: Some(mcap),
            sync_file: Some(sync_file),
            file: Some(own_file),
            file_failed: why,
            options,
            time_origin_ns: spec.time_origin_ns,
            buf: Vec::with_capacity(1024),
            topics: Vec::new(),
            queues: Vec::new(),
            chunk: ChunkState::default(),
            messages: 0,
            chunks_closed: 0,
            min_time: None,
            max_time: None,
            status,
            closed,
            syncer: None,
            losses: BTreeMap::new(),
            pending_finish: None,
            scratch: Vec::with_capacity(DRAIN_BATCH),
        };
        for (id, name, schema_name, schema, body, kind) in builtins {
            let def = TopicDef {
                name: name.to_string(),
                schema_name: schema_name.to_string(),
                schema,
                metadata: BTreeMap::from([("sledctl.kind".to_string(), kind.to_string())]),
                body,
            };
            state.add_topic(id, def)?;
            rec.topic_names.insert(name.to_string());
        }
        if state.options.sync_chunks {
            state.syncer = Some(Syncer::start(&partial, state.sync_file.take())?);
        }
        let thread = std::thread::Builder::new()
            .name(format!("rec-{}", spec.test_id))
            .spawn(move || state.run(control_rx))
            .map_err(|e| RecordError::io(&partial, "starting the writer thread", e))?;
        rec.thread = Some(thread);
        Ok(rec)
    }

    /// The file being written now (`.mcap.partial`).
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Where the file will be once closed (`.mcap`).
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    fn send(&self, c: Control) -> Result<()> {
        self.control.send(c).map_err(|_| RecordError::Writer {
            path: self.partial.clone(),
            detail: self.failure_detail(),
        })
    }

    fn failure_detail(&self) -> String {
        self.status
            .lock()
            .ok()
            .and_then(|s| s.failed.clone())
            .unwrap_or_else(|| "the writer thread has stopped".into())
    }

    fn claim_topic(&mut self, name: &str) -> Result<u16> {
        if self.topic_names.contains(name) {
            return Err(RecordError::BadName {
                what: "topic",
                name: name.to_string(),
                why: "is already registered".into(),
            });
        }
        if usize::from(self.next_topic) >= MAX_TOPICS {
            return Err(RecordError::Limit {
                what: "topics in one record",
                max: MAX_TOPICS,
            });
        }
        let id = self.next_topic;
        self.next_topic += 1;
        self.topic_names.insert(name.to_string());
        Ok(id)
    }

    /// Registers a group of signals sampled together: topic `<kind prefix>/<group>`, one
    /// message per sample time with one number per signal (field = signal name). Signal names
    /// must be unique within a kind, so `log export --channel NAME` can find each.
    pub fn add_group(
        &mut self,
        kind: SignalKind,
        group: &str,
        signals: &[Signal],
    ) -> Result<SignalGroup> {
        check_group_name("signal group", group)?;
        let fields: Vec<String> = signals.iter().map(|s| s.name.clone()).collect();
        self.add_group_with_fields(kind, group, signals, fields)
    }

    /// Registers one signal on its own topic `<kind prefix>/<name>` (field `value`).
    pub fn add_signal(&mut self, kind: SignalKind, signal: Signal) -> Result<SignalGroup> {
        check_signal_name(&signal.name)?;
        let name = signal.name.clone();
        self.add_group_with_fields(kind, &name, &[signal], vec!["value".to_string()])
    }

    /// Registers the control loop's timing topic `/control/timing` (period, jitter, compute
    /// in s; overruns as a count), for [`Producer::push_timing`].
    pub fn add_loop_timing(&mut self) -> Result<SignalGroup> {
        let signals: Vec<Signal> = LoopTiming::FIELDS
            .iter()
            .map(|(n, u)| Signal::new(*n, *u))
            .collect();
        self.add_group(SignalKind::Control, "timing", &signals)
    }

    fn add_group_with_fields(
        &mut self,
        kind: SignalKind,
        group: &str,
        signals: &[Signal],
        fields: Vec<String>,
    ) -> Result<SignalGroup> {
        if signals.is_empty() || signals.len() > MAX_GROUP_WIDTH {
            return Err(RecordError::BadName {
                what: "signal group",
                name: group.to_string(),
                why: format!(
                    "must have 1 to {MAX_GROUP_WIDTH} signals, not {}",
                    signals.len()
                ),
            });
        }
        let mut seen = HashSet::new();
        for s in signals {
            check_signal_name(&s.name)?;
            check_unit(&s.name, &s.unit)?;
            if !seen.insert(s.name.as_str()) || self.signal_names.contains(&(kind, s.name.clone()))
            {
                return Err(RecordError::BadName {
                    what: "signal name",
                    name: s.name.clone(),
                    why: format!("is already registered among the {kind} signals"),
                });
            }
        }
        let topic = format!("{}/{group}", kind.topic_prefix());
        let id = self.claim_topic(&topic)?;
        for s in signals {
            self.signal_names.insert((kind, s.name.clone()));
        }
        let schema_name = format!("sledctl.{}.{}", kind.name(), group.replace('/', "."));
        let schema = encode::group_schema(kind, &topic, &schema_name, signals, &fields);
        let described: Vec<serde_json::Value> = signals
            .iter()
            .zip(&fields)
            .map(|(s, f)| serde_json::json!({"name": s.name, "field": f, "unit": s.unit, "metadata": s.metadata}))
            .collect();
        let mut metadata = BTreeMap::from([
            ("sledctl.kind".to_string(), "signals".to_string()),
            ("sledctl.signal_kind".to_string(), kind.name().to_string()),
            (
                "sledctl.signals".to_string(),
                serde_json::Value::Array(described).to_string(),
            ),
        ]);
        for (s, f) in signals.iter().zip(&fields) {
            metadata.insert(format!("unit.{f}"), s.unit.clone());
        }
        self.send(Control::AddTopic(
            id,
            TopicDef {
                name: topic,
                schema_name,
                schema,
                metadata,
                body: TopicBody::Group { fields },
            },
        ))?;
        Ok(SignalGroup {
            recorder: self.nonce,
            topic: id,
            width: signals.len() as u8,
        })
    }

    /// Registers a CAN bus: topic `/can/<name>` with every raw frame on it.
    pub fn add_can_bus(&mut self, name: &str) -> Result<CanBus> {
        check_group_name("CAN bus name", name)?;
        let topic = format!("{CAN_PREFIX}/{name}");
        let id = self.claim_topic(&topic)?;
        self.send(Control::AddTopic(
            id,
            TopicDef {
                name: topic,
                schema_name: "sledctl.CanFrame".into(),
                schema: encode::can_frame_schema(),
                metadata: BTreeMap::from([
                    ("sledctl.kind".to_string(), "can".to_string()),
                    ("bus".to_string(), name.to_string()),
                ]),
                body: TopicBody::Can,
            },
        ))?;
        Ok(CanBus {
            recorder: self.nonce,
            topic: id,
        })
    }

    /// A producer handle with its own queue of `RecordOptions::queue_capacity` items that
    /// drops (and counts) on overflow. `name` names the queue in loss reports (`control`,
    /// `can-rx`, `sim`); each name once.
    pub fn producer(&mut self, name: &str) -> Result<Producer> {
        let capacity = self.options.queue_capacity;
        self.producer_with(name, capacity, Backpressure::Drop)
    }

    /// A producer handle with a queue of `capacity` items and the given overflow behaviour.
    pub fn producer_with(
        &mut self,
        name: &str,
        capacity: usize,
        backpressure: Backpressure,
    ) -> Result<Producer> {
        if capacity == 0 {
            return Err(RecordError::Limit {
                what: "queue items (capacity must be at least 1)",
                max: 0,
            });
        }
        if !self.producer_names.insert(name.to_string()) {
            return Err(RecordError::BadName {
                what: "producer name",
                name: name.to_string(),
                why: "is already used by another producer of this record".into(),
            });
        }
        let (tx, rx) = rtrb::RingBuffer::new(capacity);
        let shared = Arc::new(ProducerShared::new(name.to_string(), capacity));
        self.send(Control::AddQueue {
            consumer: rx,
            shared: shared.clone(),
        })?;
        Ok(Producer {
            recorder: self.nonce,
            queue: tx,
            shared,
            closed: self.closed.clone(),
            backpressure,
        })
    }

    /// Writes a metadata record (`name`, string key/values), e.g. [`META_RIG`].
    pub fn add_metadata(&self, name: &str, map: BTreeMap<String, String>) -> Result<()> {
        self.send(Control::Metadata(Metadata {
            name: name.to_string(),
            metadata: map,
        }))
    }

    /// Writes a metadata record from any serialisable value: flattened keys (`a.b.c`) that
    /// plain MCAP tools show, plus the exact JSON under the key `json` for
    /// [`crate::Record::metadata_as`].
    pub fn add_metadata_from(&self, name: &str, value: &impl Serialize) -> Result<()> {
        self.add_metadata(name, flatten_metadata(value, name)?)
    }

    /// Writes the record's summary (`sledctl.summary`: peaks for `log list`). Call it after the
    /// shot, before closing; a later call adds a newer summary, and the reader takes the last.
    pub fn set_summary(&self, summary: &RecordSummary) -> Result<()> {
        self.add_metadata_from(META_SUMMARY, summary)
    }

    /// Attaches a file as it was at the shot (a config file, the DBC): `name` is its path or
    /// name, `media_type` e.g. `application/toml`, `text/plain`.
    pub fn attach(&self, name: &str, media_type: &str, data: Vec<u8>) -> Result<()> {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        self.send(Control::Attachment(mcap::Attachment {
            log_time: now,
            create_time: now,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Owned(data),
        }))
    }

    /// Writes everything pushed so far, closes the chunk and waits until it is written, so that
    /// all of it survives a crash from here on (e.g. just before firing).
    pub fn flush(&self) -> Result<()> {
        let (tx, rx) = mpsc::channel();
        self.send(Control::Flush(tx))?;
        rx.recv().map_err(|_| RecordError::Writer {
            path: self.partial.clone(),
            detail: self.failure_detail(),
        })
    }

    /// The writer's progress now.
    pub fn status(&self) -> Status {
        match self.status.lock() {
            Ok(s) => s.clone(),
            Err(poisoned) => poisoned.into_inner().clone(),
        }
    }

    /// Closes the record: drains every queue, writes the outcome and the summary section,
    /// syncs, and renames the file into place. Returns where it is and what it holds.
    pub fn finish(mut self, outcome: Outcome) -> Result<FinishedRecord> {
        self.close(outcome)
    }

    /// Closes the record as aborted: `abort("operator Ctrl-C")` (the host's Ctrl-C handler,
    /// limits and watchdogs end here).
    pub fn abort(self, reason: &str) -> Result<FinishedRecord> {
        self.finish(Outcome::aborted(reason))
    }

    fn close(&mut self, outcome: Outcome) -> Result<FinishedRecord> {
        let Some(thread) = self.thread.take() else {
            return Err(RecordError::Writer {
                path: self.partial.clone(),
                detail: "the record was already closed".into(),
            });
        };
        // If the writer already stopped, the send fails and join() returns its error.
        let _ = self.control.send(Control::Finish(outcome));
        match thread.join() {
            Ok(result) => result,
            Err(_) => Err(RecordError::Writer {
                path: self.partial.clone(),
                detail: "the writer thread panicked; the partial file is left for recovery".into(),
            }),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.close(Outcome::aborted("record dropped without being closed"));
        }
    }
}

/// `fdatasync`s the record after chunks close, off the writer thread.
struct Syncer {
    shared: Arc<(Mutex<SyncState>, Condvar)>,
    thread: Option<JoinHandle<()>>,
}

#[derive(Default)]
struct SyncState {
    requested: u64,
    done: u64,
    stop: bool,
    error: Option<String>,
}

impl Syncer {
    fn start(path: &Path, file: Option<File>) -> Result<Syncer> {
        let shared = Arc::new((Mutex::new(SyncState::default()), Condvar::new()));
        let inner = shared.clone();
        let thread = std::thread::Builder::new()
            .name("rec-sync".into())
            .spawn(move || {
                let (lock, cv) = &*inner;
                loop {
                    let target = {
                        let Ok(mut st) = lock.lock() else { return };
                        while st.requested == st.done && !st.stop {
                            st = match cv.wait(st) {
                                Ok(st) => st,
                                Err(_) => return,
                            };
                        }
                        if st.requested == st.done && st.stop {
                            return;
                        }
                        st.requested
                    };
                    let result = file.as_ref().map(|f| f.sync_data());
                    let Ok(mut st) = lock.lock() else { return };
                    st.done = target;
                    if let Some(Err(e)) = result {
                        st.error.get_or_insert_with(|| e.to_string());
                    }
                }
            })
            .map_err(|e| RecordError::io(path, "starting the sync thread", e))?;
        Ok(Syncer {
            shared,
            thread: Some(thread),
        })
    }

    fn request(&self) {
        let (lock, cv) = &*self.shared;
        if let Ok(mut st) = lock.lock() {
            st.requested += 1;
            cv.notify_one();
        }
    }

    fn done(&self) -> u64 {
        self.shared.0.lock().map(|s| s.done).unwrap_or(0)
    }

    fn stop(&mut self) {
        let (lock, cv) = &*self.shared;
        if let Ok(mut st) = lock.lock() {
            st.stop = true;
            cv.notify_one();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Syncer {
    fn drop(&mut self) {
        self.stop();
    }
}

enum WBody {
    Can,
    Group { keys: RowKeys },
    Fixed,
}

struct WTopic {
    name: String,
    mcap_id: u16,
    body: WBody,
    seq: u32,
    written: u64,
    durable: u64,
}

struct Queue {
    consumer: rtrb::Consumer<Item>,
    shared: Arc<ProducerShared>,
    worst_fill: usize,
    items: u64,
    lost_seen: u64,
}

#[derive(Default)]
struct ChunkState {
    open: bool,
    bytes: u64,
    min_ns: u64,
    max_ns: u64,
    opened: Option<Instant>,
}

#[derive(Default, Clone, Copy)]
struct LossSeen {
    count: u64,
    first_ns: u64,
    last_ns: u64,
}

struct WriterState {
    path: PathBuf,
    final_path: PathBuf,
    mcap: Option<McapWriter>,
    sync_file: Option<File>,
    /// The file itself, to give back its reservation and sync it at close.
    file: Option<File>,
    /// Why writing the file failed, once it did (the sink sets it).
    file_failed: Arc<OnceLock<String>>,
    options: RecordOptions,
    time_origin_ns: u64,
    buf: Vec<u8>,
    topics: Vec<Option<WTopic>>,
    queues: Vec<Queue>,
    chunk: ChunkState,
    messages: u64,
    chunks_closed: u64,
    min_time: Option<u64>,
    max_time: Option<u64>,
    status: Arc<Mutex<Status>>,
    closed: Arc<AtomicBool>,
    syncer: Option<Syncer>,
    /// (topic, queue index) -> what has been reported so far.
    losses: BTreeMap<(u16, usize), LossSeen>,
    /// A Finish met while looking for a registration; acted on by the main loop.
    pending_finish: Option<Outcome>,
    /// Items copied out of one queue, being written.
    scratch: Vec<Item>,
}

/// Items taken from one queue per pass.
const DRAIN_BATCH: usize = 4096;

impl Drop for WriterState {
    fn drop(&mut self) {
        // Not finished (an error, a panic): hand the file back without a summary or footer,
        // so it reads as what it is, a record cut short, and never as a complete one.
        if let Some(w) = self.mcap.take() {
            let _ = w.into_inner();
        }
    }
}

impl WriterState {
    fn mcap(&mut self) -> Result<&mut McapWriter> {
        self.mcap.as_mut().ok_or_else(|| RecordError::Writer {
            path: self.path.clone(),
            detail: "the MCAP writer is gone".into(),
        })
    }

    fn run(mut self, control: mpsc::Receiver<Control>) -> Result<FinishedRecord> {
        let result = self.run_inner(&control);
        if let Err(e) = &result {
            self.closed.store(true, Ordering::Release);
            if let Ok(mut st) = self.status.lock() {
                st.failed = Some(e.to_string());
            }
        }
        result
    }

    fn run_inner(&mut self, control: &mpsc::Receiver<Control>) -> Result<FinishedRecord> {
        loop {
            if let Some(outcome) = self.pending_finish.take() {
                return self.finish(outcome, control);
            }
            loop {
                match control.try_recv() {
                    Ok(Control::Finish(outcome)) => return self.finish(outcome, control),
                    Ok(Control::Flush(done)) => {
                        // Everything pushed before the call is in a closed chunk on return.
                        self.drain_all(control)?;
                        self.close_chunk()?;
                        let _ = done.send(());
                    }
                    Ok(c) => self.handle(c)?,
                    Err(mpsc::TryRecvError::Empty) => break,
                    // The Recorder always sends Finish before going away.
                    Err(mpsc::TryRecvError::Disconnected) => {
                        return self.finish(Outcome::aborted("recorder handle vanished"), control);
                    }
                }
            }
            let drained = self.drain_all(control)?;
            self.check_losses()?;
            if self.chunk.open
                && self
                    .chunk
                    .opened
                    .is_some_and(|t| t.elapsed() >= self.options.flush_interval)
            {
                self.close_chunk()?;
            }
            if drained == 0 {
                std::thread::sleep(self.options.idle_sleep);
            }
        }
    }

    fn handle(&mut self, c: Control) -> Result<()> {
        match c {
            Control::AddTopic(id, def) => self.add_topic(id, def),
            Control::AddQueue { consumer, shared } => {
                self.queues.push(Queue {
                    consumer,
                    shared,
                    worst_fill: 0,
                    items: 0,
                    lost_seen: 0,
                });
                self.publish_status();
                Ok(())
            }
            Control::Metadata(m) => {
                self.close_chunk()?;
                let path = self.path.clone();
                self.mcap()?
                    .write_metadata(&m)
                    .map_err(mcap_err(&path, "metadata"))?;
                self.close_chunk()
            }
            Control::Attachment(a) => {
                self.close_chunk()?;
                let path = self.path.clone();
                self.mcap()?
                    .attach(&a)
                    .map_err(mcap_err(&path, "attachment"))?;
                self.close_chunk()
            }
            Control::Flush(done) => {
                self.close_chunk()?;
                let _ = done.send(());
                Ok(())
            }
            Control::Finish(_) => Ok(()),
        }
    }

    fn add_topic(&mut self, id: u16, def: TopicDef) -> Result<()> {
        let path = self.path.clone();
        let mcap = self.mcap()?;
        let schema_id = mcap
            .add_schema(&def.schema_name, "jsonschema", def.schema.as_bytes())
            .map_err(mcap_err(&path, "schema"))?;
        let mcap_id = mcap
            .add_channel(schema_id, &def.name, "json", &def.metadata)
            .map_err(mcap_err(&path, "channel"))?;
        let body = match def.body {
            TopicBody::Can => WBody::Can,
            TopicBody::Group { fields } => WBody::Group {
                keys: RowKeys::new(&fields),
            },
            TopicBody::Log | TopicBody::State | TopicBody::Loss | TopicBody::Outcome => {
                WBody::Fixed
            }
        };
        let idx = usize::from(id);
        if self.topics.len() <= idx {
            self.topics.resize_with(idx + 1, || None);
        }
        self.topics[idx] = Some(WTopic {
            name: def.name,
            mcap_id,
            body,
            seq: 0,
            written: 0,
            durable: 0,
        });
        self.chunk_touched(0);
        Ok(())
    }

    fn topic_name(&self, id: u16) -> String {
        self.topics
            .get(usize::from(id))
            .and_then(|t| t.as_ref())
            .map(|t| t.name.clone())
            .unwrap_or_else(|| format!("#{id}"))
    }

    /// Drains every queue once (at most [`DRAIN_BATCH`] items from each, so control messages
    /// and chunk ages are looked at often); returns the number of items written.
    fn drain_all(&mut self, control: &mpsc::Receiver<Control>) -> Result<usize> {
        let mut total = 0;
        // Items are copied out of the ring first, so writing them can borrow `self` freely
        // (including registering queues that arrive meanwhile).
        let mut scratch = std::mem::take(&mut self.scratch);
        let mut result = Ok(());
        for qi in 0..self.queues.len() {
            scratch.clear();
            let q = &mut self.queues[qi];
            let waiting = q.consumer.slots();
            if waiting == 0 {
                continue;
            }
            q.worst_fill = q.worst_fill.max(waiting);
            let n = waiting.min(DRAIN_BATCH);
            if let Ok(chunk) = q.consumer.read_chunk(n) {
                let (a, b) = chunk.as_slices();
                scratch.extend_from_slice(a);
                scratch.extend_from_slice(b);
                chunk.commit_all();
            }
            q.items += scratch.len() as u64;
            total += scratch.len();
            for item in &scratch {
                if let Err(e) = self.write_item(item, control) {
                    result = Err(e);
                    break;
                }
            }
            if result.is_err() {
                break;
            }
        }
        self.scratch = scratch;
        result.map(|()| total)
    }

    fn write_item(&mut self, item: &Item, control: &mpsc::Receiver<Control>) -> Result<()> {
        let topic = item.topic();
        if self
            .topics
            .get(usize::from(topic))
            .is_none_or(|t| t.is_none())
        {
            // The registration was sent before the item was pushed, so it is in the control
            // channel now; take the registrations (only) and retry.
            let pending: Vec<Control> = control.try_iter().collect();
            let mut finish = None;
            for c in pending {
                match c {
                    Control::Finish(o) => finish = Some(o),
                    c => self.handle(c)?,
                }
            }
            if let Some(o) = finish {
                // Put it back for the main loop (it must come after this drain).
                self.pending_finish = Some(o);
            }
        }
        match item {
            Item::Frame {
                topic,
                log_time_ns,
                frame,
            } => {
                let mut buf = std::mem::take(&mut self.buf);
                encode::frame(&mut buf, frame);
                let r = self.write_msg(*topic, *log_time_ns, &buf);
                self.buf = buf;
                r
            }
            Item::Row {
                topic,
                width,
                log_time_ns,
                values,
            } => {
                let mut buf = std::mem::take(&mut self.buf);
                let ok = match self
                    .topics
                    .get(usize::from(*topic))
                    .and_then(|t| t.as_ref())
                {
                    Some(WTopic {
                        body: WBody::Group { keys },
                        ..
                    }) if keys.width() == usize::from(*width) => {
                        encode::row(&mut buf, keys, &values[..usize::from(*width)]);
                        true
                    }
                    _ => false,
                };
                let r = if ok {
                    self.write_msg(*topic, *log_time_ns, &buf)
                } else {
                    Ok(())
                };
                self.buf = buf;
                r
            }
            Item::Event {
                log_time_ns,
                level,
                source,
                text,
            } => self.write_log(*log_time_ns, *level, source, text.as_str()),
            Item::State {
                log_time_ns,
                from,
                to,
            } => {
                let json = serde_json::to_vec(&encode::StateJson {
                    from: from.to_string(),
                    to: to.to_string(),
                })
                .unwrap_or_default();
                self.write_msg(TOPIC_ID_STATE, *log_time_ns, &json)?;
                self.write_log(
                    *log_time_ns,
                    Level::Info,
                    "state",
                    &format!("{from} -> {to}"),
                )
            }
        }
    }

    fn write_log(&mut self, t_ns: u64, level: Level, source: &str, text: &str) -> Result<()> {
        let mut buf = std::mem::take(&mut self.buf);
        encode::log(&mut buf, t_ns, level, source, text);
        let r = self.write_msg(TOPIC_ID_EVENTS, t_ns, &buf);
        self.buf = buf;
        r
    }

    fn chunk_touched(&mut self, bytes: u64) {
        if !self.chunk.open {
            self.chunk.open = true;
            self.chunk.bytes = 0;
            self.chunk.min_ns = u64::MAX;
            self.chunk.max_ns = 0;
            self.chunk.opened = Some(Instant::now());
        }
        self.chunk.bytes += bytes;
    }

    fn write_msg(&mut self, topic: u16, t_ns: u64, data: &[u8]) -> Result<()> {
        let interval_ns = self.options.flush_interval.as_nanos() as u64;
        if self.chunk.open
            && self.chunk.min_ns != u64::MAX
            && t_ns.max(self.chunk.max_ns) - t_ns.min(self.chunk.min_ns) >= interval_ns
        {
            self.close_chunk()?;
        }
        let Some(Some(t)) = self.topics.get_mut(usize::from(topic)) else {
            return Ok(());
        };
        let header = MessageHeader {
            channel_id: t.mcap_id,
            sequence: t.seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        t.seq = t.seq.wrapping_add(1);
        t.written += 1;
        let path = &self.path;
        let Some(mcap) = self.mcap.as_mut() else {
            return Err(RecordError::Writer {
                path: path.clone(),
                detail: "the MCAP writer is gone".into(),
            });
        };
        mcap.write_to_known_channel(&header, data)
            .map_err(mcap_err(path, "message"))?;
        self.messages += 1;
        self.min_time = Some(self.min_time.map_or(t_ns, |m| m.min(t_ns)));
        self.max_time = Some(self.max_time.map_or(t_ns, |m| m.max(t_ns)));
        // 31 bytes of message record header besides the data.
        self.chunk_touched(31 + data.len() as u64);
        self.chunk.min_ns = self.chunk.min_ns.min(t_ns);
        self.chunk.max_ns = self.chunk.max_ns.max(t_ns);
        if self.chunk.bytes >= self.options.max_chunk_bytes {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Closes the open chunk (writes it whole and flushes to the OS): the crash-safe point.
    fn close_chunk(&mut self) -> Result<()> {
        let path = self.path.clone();
        self.mcap()?
            .flush()
            .map_err(mcap_err(&path, "closing a chunk"))?;
        if self.chunk.open {
            self.chunk.open = false;
            self.chunks_closed += 1;
            tracing::debug!(
                record = %path.display(),
                chunks = self.chunks_closed,
                messages = self.messages,
                "chunk closed and flushed to the OS"
            );
        }
        for t in self.topics.iter_mut().flatten() {
            t.durable = t.written;
        }
        if let Some(s) = &self.syncer {
            s.request();
        }
        self.publish_status();
        Ok(())
    }

    fn publish_status(&mut self) {
        let Ok(mut st) = self.status.lock() else {
            return;
        };
        st.messages_written = self.messages;
        if st.in_memory.is_none()
            && let Some(why) = self.file_failed.get()
        {
            tracing::info!(record = %self.path.display(), %why, "writing the record failed: kept in memory");
            st.in_memory = Some(match &self.options.fallback_dir {
                Some(dir) => format!(
                    "writing {} failed ({why}); the record is kept in memory (up to {}) and will be written to {} when it closes",
                    self.path.display(),
                    crate::space::human_bytes(self.options.max_memory_bytes as u64),
                    dir.display()
                ),
                None => format!(
                    "writing {} failed ({why}); the record is kept in memory (up to {}), but no fallback directory is set",
                    self.path.display(),
                    crate::space::human_bytes(self.options.max_memory_bytes as u64)
                ),
            });
        }
        st.messages_durable = self.topics.iter().flatten().map(|t| t.durable).sum();
        st.durable_by_topic = self
            .topics
            .iter()
            .flatten()
            .map(|t| (t.name.clone(), t.durable))
            .collect();
        st.chunks_closed = self.chunks_closed;
        st.chunks_synced = self.syncer.as_ref().map_or(0, |s| s.done());
        st.lost_messages = self.losses.values().map(|l| l.count).sum();
        st.queues = self
            .queues
            .iter()
            .map(|q| QueueStats {
                name: q.shared.name.clone(),
                capacity: q.shared.capacity,
                worst_fill: q.worst_fill,
                items: q.items,
                lost: q.shared.lost_any.load(Ordering::Relaxed),
            })
            .collect();
    }

    fn check_losses(&mut self) -> Result<()> {
        let mut new = Vec::new();
        for (qi, q) in self.queues.iter_mut().enumerate() {
            let any = q.shared.lost_any.load(Ordering::Acquire);
            if any == q.lost_seen {
                continue;
            }
            q.lost_seen = any;
            for (tid, cell) in q.shared.cells.iter().enumerate().take(self.topics.len()) {
                let count = cell.count.load(Ordering::Relaxed);
                let seen = self.losses.get(&(tid as u16, qi)).map_or(0, |l| l.count);
                if count > seen {
                    let first_ns = cell.first_ns.load(Ordering::Relaxed);
                    let last_ns = cell.last_ns.load(Ordering::Relaxed);
                    new.push((
                        tid as u16,
                        qi,
                        q.shared.name.clone(),
                        LossSeen {
                            count,
                            first_ns: if first_ns == u64::MAX {
                                last_ns
                            } else {
                                first_ns
                            },
                            last_ns,
                        },
                        count - seen,
                    ));
                }
            }
        }
        for (tid, qi, producer, seen, lost_new) in new {
            self.losses.insert((tid, qi), seen);
            let topic = self.topic_name(tid);
            let msg = encode::LossJson {
                topic: topic.clone(),
                producer: producer.clone(),
                lost_total: seen.count,
                lost_new,
                first_lost_time: TimeJson::from_ns(seen.first_ns),
                last_lost_time: TimeJson::from_ns(seen.last_ns),
            };
            let json = serde_json::to_vec(&msg).unwrap_or_default();
            self.write_msg(TOPIC_ID_LOSS, seen.last_ns, &json)?;
            let rel = |ns: u64| (ns as f64 - self.time_origin_ns as f64) / 1e9;
            let text = format!(
                "recorder queue '{producer}' overflowed: {lost_new} messages lost on {topic} (t = {:.4} s to {:.4} s), {} in all",
                rel(seen.first_ns),
                rel(seen.last_ns),
                seen.count
            );
            self.write_log(seen.last_ns, Level::Error, "recorder", &text)?;
        }
        Ok(())
    }

    fn finish(
        &mut self,
        outcome: Outcome,
        control: &mpsc::Receiver<Control>,
    ) -> Result<FinishedRecord> {
        self.closed.store(true, Ordering::SeqCst);
        // Registrations and metadata sent before Finish were handled; take any that raced it.
        while let Ok(c) = control.try_recv() {
            self.handle(c)?;
        }
        while self.drain_all(control)? > 0 {}
        self.check_losses()?;
        let lost: u64 = self.losses.values().map(|l| l.count).sum();
        let end_ns = self.max_time.unwrap_or(self.time_origin_ns);
        let (word, reason) = match &outcome {
            Outcome::Completed => ("completed", String::new()),
            Outcome::Aborted { reason } => ("aborted", reason.clone()),
        };
        let out = encode::OutcomeJson {
            outcome: word.to_string(),
            reason: reason.clone(),
            lost_messages: lost,
            messages: self.messages,
            closed_time: TimeJson::from_ns(end_ns),
        };
        let json = serde_json::to_vec(&out).unwrap_or_default();
        self.write_msg(TOPIC_ID_OUTCOME, end_ns, &json)?;
        let mut line = match &outcome {
            Outcome::Completed => "test completed".to_string(),
            Outcome::Aborted { reason } => format!("test aborted: {reason}"),
        };
        if lost > 0 {
            line.push_str(&format!(
                " ({lost} messages lost to recorder queue overflow)"
            ));
        }
        let level = match (&outcome, lost) {
            (Outcome::Completed, 0) => Level::Info,
            (Outcome::Completed, _) => Level::Warning,
            (Outcome::Aborted { .. }, _) => Level::Error,
        };
        self.write_log(end_ns, level, "recorder", &line)?;
        self.close_chunk()?;

        let losses: Vec<LossReport> = self
            .losses
            .iter()
            .map(|((tid, qi), l)| LossReport {
                topic: self.topic_name(*tid),
                producer: self
                    .queues
                    .get(*qi)
                    .map(|q| q.shared.name.clone())
                    .unwrap_or_default(),
                lost: l.count,
                first_lost_ns: l.first_ns,
                last_lost_ns: l.last_ns,
            })
            .collect();
        self.publish_status();
        let queues = self
            .status
            .lock()
            .map(|s| s.queues.clone())
            .unwrap_or_default();
        let mut meta = BTreeMap::from([
            ("outcome".to_string(), word.to_string()),
            ("reason".to_string(), reason),
            ("lost_messages".to_string(), lost.to_string()),
            ("messages".to_string(), self.messages.to_string()),
            ("chunks".to_string(), (self.chunks_closed).to_string()),
            ("closed_time_ns".to_string(), end_ns.to_string()),
        ]);
        let mut lost_by_topic: BTreeMap<&str, u64> = BTreeMap::new();
        for l in &losses {
            *lost_by_topic.entry(l.topic.as_str()).or_default() += l.lost;
        }
        for (topic, n) in lost_by_topic {
            meta.insert(format!("lost.{topic}"), n.to_string());
        }
        for q in &queues {
            meta.insert(format!("queue.{}.capacity", q.name), q.capacity.to_string());
            meta.insert(
                format!("queue.{}.worst_fill", q.name),
                q.worst_fill.to_string(),
            );
            meta.insert(format!("queue.{}.lost", q.name), q.lost.to_string());
        }
        let path = self.path.clone();
        self.mcap()?
            .write_metadata(&Metadata {
                name: META_OUTCOME.into(),
                metadata: meta,
            })
            .map_err(mcap_err(&path, "outcome metadata"))?;
        let Some(mut mcap) = self.mcap.take() else {
            return Err(RecordError::Writer {
                path,
                detail: "the MCAP writer is gone".into(),
            });
        };
        mcap.finish()
            .map_err(mcap_err(&path, "summary and footer"))?;
        let buffered = mcap.into_inner().into_inner();
        let sink = buffered
            .into_inner()
            .map_err(|e| RecordError::io(&path, "flushing the record", e.into_error()))?;
        let Some(file) = self.file.take() else {
            return Err(RecordError::Writer {
                path,
                detail: "the record's file is gone".into(),
            });
        };
        // Give back the reservation: the file ends where its data end.
        let released = crate::space::release(&file, sink.written);
        if let Some(mut s) = self.syncer.take() {
            s.stop();
        }
        let mut finished = FinishedRecord {
            path: self.final_path.clone(),
            outcome,
            messages: self.messages,
            chunks: self.chunks_closed,
            bytes: sink.written,
            lost_messages: lost,
            losses,
            queues,
            fallback: None,
        };
        if let Some(spill) = &sink.spill {
            drop(file);
            let why = self.file_failed.get().cloned().unwrap_or_default();
            let to = self
                .write_fallback(sink.written, spill)
                .map_err(|fallback| RecordError::Fallback {
                    path: path.clone(),
                    primary: why.clone(),
                    fallback,
                })?;
            // The whole record is safe elsewhere: the cut copy only takes the full disk's room.
            let _ = std::fs::remove_file(&path);
            finished.bytes = sink.written + spill.len() as u64;
            finished.path = to;
            finished.fallback = Some(why);
            return Ok(finished);
        }
        released.map_err(|e| RecordError::io(&path, "giving back the reserved space", e))?;
        file.sync_all()
            .map_err(|e| RecordError::io(&path, "syncing the record", e))?;
        drop(file);
        if self.final_path.exists() {
            return Err(RecordError::Exists {
                path: self.final_path.clone(),
            });
        }
        std::fs::rename(&path, &self.final_path)
            .map_err(|e| RecordError::io(&path, "renaming the finished record into place", e))?;
        if let Some(dir) = self.final_path.parent() {
            // The rename is durable once the directory is synced.
            if let Ok(d) = File::open(if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            }) {
                let _ = d.sync_all();
            }
        }
        Ok(finished)
    }

    /// Writes the whole record (what the file took, then what memory kept) to the fallback
    /// directory as `<test-id>.mcap`, synced. Returns where, or why it could not.
    fn write_fallback(&self, written: u64, spill: &[u8]) -> std::result::Result<PathBuf, String> {
        let dir = self
            .options
            .fallback_dir
            .as_ref()
            .ok_or_else(|| "no fallback directory is set".to_string())?;
        let name = self
            .final_path
            .file_name()
            .ok_or_else(|| "the record has no file name".to_string())?;
        let to = dir.join(name);
        let what =
            |action: &str, p: &Path, e: std::io::Error| format!("{}: {action}: {e}", p.display());
        std::fs::create_dir_all(dir).map_err(|e| what("creating the directory", dir, e))?;
        let mut head = std::fs::read(&self.path).map_err(|e| what("reading", &self.path, e))?;
        head.truncate(written as usize);
        let mut out = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&to)
            .map_err(|e| what("creating", &to, e))?;
        out.write_all(&head)
            .and_then(|()| out.write_all(spill))
            .and_then(|()| out.sync_all())
            .map_err(|e| what("writing", &to, e))?;
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(to)
    }
}

#[allow(dead_code)]
fn _assert_send() {
    fn is_send<T: Send>() {}
    is_send::<Recorder>();
    is_send::<Producer>();
    let _ = names::is_partial;
}
