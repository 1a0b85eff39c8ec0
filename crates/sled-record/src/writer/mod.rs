//! The recorder: the owner's handle ([`Recorder`]) and the writer thread behind it.
//!
//! Life of a record:
//! 1. [`Recorder::create`] opens `<dir>/<test-id>.mcap.partial` (never overwriting anything),
//!    writes the MCAP header and the `sledctl.record` identity, syncs, and starts the writer
//!    thread. From then on the file on disk is always a readable MCAP prefix.
//! 2. The caller registers topics ([`Recorder::add_group`], [`Recorder::add_can_bus`], ...)
//!    and makes one [`Producer`] per thread. Producers push into their own SPSC queues.
//! 3. The writer thread drains the queues, encodes each item (protobuf blocks of rows and
//!    frames, or JSON: [`crate::proto`], [`crate::encode`]) and writes zstd chunks. A chunk is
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
//!
//! The parts: `options` (how a record is written, what it reports), `sink` (where the
//! bytes go when the disk fails), `sync` (the `fdatasync` helper thread), `thread` (the
//! writer thread's loop), `close` (the outcome, summary, rename or fallback) and `tap`
//! (what the writer offers a live view: every topic and message as written).

mod close;
mod options;
mod sink;
mod sync;
mod tap;
mod thread;

pub use options::{
    Compression, DEFAULT_MAX_MEMORY_BYTES, Encoding, FinishedRecord, LossReport, QueueStats,
    RecordOptions, Status,
};
pub use tap::{RecordTap, SharedTap, TapTopic};

use std::collections::{BTreeMap, HashSet};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, OnceLock};

use mcap::records::Metadata;
use mcap::write::NoSeek;
use serde::Serialize;

use crate::encode;
use crate::error::{RecordError, Result};
use crate::names::{self, *};
use crate::queue::*;
use crate::types::*;
use sink::Sink;
use sled_worker::{Worker, WorkerError};
use sync::Syncer;
use thread::{ChunkState, DRAIN_BATCH, WriterState};

pub(crate) enum TopicBody {
    Can {
        binary: bool,
    },
    Group {
        fields: Vec<String>,
    },
    /// A group written in protobuf blocks ([`crate::proto`]).
    Block {
        width: usize,
    },
    Log,
    State,
    Loss,
    Outcome,
}

pub(crate) struct TopicDef {
    name: String,
    schema_name: String,
    /// The schema's bytes in `encoding`'s terms: JSON schema text, or a `FileDescriptorSet`.
    schema: Vec<u8>,
    /// `json` (schema encoding `jsonschema`) or `protobuf` (schema encoding `protobuf`).
    encoding: &'static str,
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

/// The target of the writer's `tracing` events: the module it was before the writer was split
/// into files, so `SLEDCTL_LOG=sled_record::writer=debug` and the lines users see stay the same.
const LOG_TARGET: &str = "sled_record::writer";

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
    thread: Option<Worker<Result<FinishedRecord>>>,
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
        if let Some(tap) = &state.options.tap {
            tap.begin(&spec.test_id);
        }
        for (id, name, schema_name, schema, body, kind) in builtins {
            let def = TopicDef {
                name: name.to_string(),
                schema_name: schema_name.to_string(),
                schema: schema.into_bytes(),
                encoding: "json",
                metadata: BTreeMap::from([("sledctl.kind".to_string(), kind.to_string())]),
                body,
            };
            state.add_topic(id, def)?;
            rec.topic_names.insert(name.to_string());
        }
        if state.options.sync_chunks {
            state.syncer = Some(Syncer::start(&partial, state.sync_file.take())?);
        }
        // The writer's stop is its `Finish` message (it carries the
        // outcome the file is closed with), or its control channel gone.
        let thread = Worker::spawn(format!("rec-{}", spec.test_id), move |_stop| {
            state.run(control_rx)
        })
        .map_err(|e| match e {
            WorkerError::Start { cause, .. } => {
                RecordError::io(&partial, "starting the writer thread", cause)
            }
            other => RecordError::Writer {
                path: partial.clone(),
                detail: other.to_string(),
            },
        })?;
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
        let binary = self.options.encoding == Encoding::Protobuf;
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
        if binary
            && let Some(f) = fields
                .iter()
                .find(|f| *f == crate::proto::BLOCK_T0_FIELD || *f == crate::proto::BLOCK_DT_FIELD)
        {
            return Err(RecordError::BadName {
                what: "signal name",
                name: f.clone(),
                why: "is reserved for the times of a block of samples".into(),
            });
        }
        let topic = format!("{}/{group}", kind.topic_prefix());
        let id = self.claim_topic(&topic)?;
        for s in signals {
            self.signal_names.insert((kind, s.name.clone()));
        }
        let (schema_name, schema, encoding, body) = if binary {
            let name = crate::proto::block_schema_name(kind.name(), group);
            let schema = crate::proto::block_descriptor(&name, &fields);
            let body = TopicBody::Block {
                width: fields.len(),
            };
            (name, schema, crate::proto::ENCODING, body)
        } else {
            let name = format!("sledctl.{}.{}", kind.name(), group.replace('/', "."));
            let schema = encode::group_schema(kind, &topic, &name, signals, &fields);
            let body = TopicBody::Group {
                fields: fields.clone(),
            };
            (name, schema.into_bytes(), "json", body)
        };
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
                encoding,
                metadata,
                body,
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
        let binary = self.options.encoding == Encoding::Protobuf;
        let (schema, encoding) = if binary {
            (crate::proto::can_frame_descriptor(), crate::proto::ENCODING)
        } else {
            (encode::can_frame_schema().into_bytes(), "json")
        };
        self.send(Control::AddTopic(
            id,
            TopicDef {
                name: topic,
                schema_name: "sledctl.CanFrame".into(),
                schema,
                encoding,
                metadata: BTreeMap::from([
                    ("sledctl.kind".to_string(), "can".to_string()),
                    ("bus".to_string(), name.to_string()),
                ]),
                body: TopicBody::Can { binary },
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
            Err(e) => Err(RecordError::Writer {
                path: self.partial.clone(),
                detail: format!("{e}; the partial file is left for recovery"),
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

#[allow(dead_code)]
fn _assert_send() {
    fn is_send<T: Send>() {}
    is_send::<Recorder>();
    is_send::<Producer>();
    let _ = names::is_partial;
}
