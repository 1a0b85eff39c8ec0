//! How a record is written ([`RecordOptions`], [`Compression`]) and what the writer reports
//! back: its progress ([`Status`], [`QueueStats`]) and the closed record ([`FinishedRecord`],
//! [`LossReport`]).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use serde::Serialize;

use crate::types::Outcome;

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

/// How signal groups and CAN frames are encoded (the built-in topics — events, states,
/// losses, the outcome — are JSON either way: few, and read by people).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Encoding {
    /// Protobuf with its `FileDescriptorSet` in the file ([`crate::proto`]): signal rows
    /// gathered into blocks, CAN frames one message each. What a crash DAQ needs.
    #[default]
    Protobuf,
    /// JSON with a JSON schema: one message per row and per frame (records before
    /// 2026-12-20 are all JSON; the reader reads both).
    Json,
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
    /// How signal groups and CAN frames are encoded.
    pub encoding: Encoding,
    /// With [`Encoding::Protobuf`]: a group's rows within this much log time of a block's
    /// first row go in that block (one message). 0.5 ms keeps every row of a 1 kHz group in
    /// a message of its own even with up to 0.5 ms of jitter in its times (Foxglove then plots
    /// each sample at its own time), and puts 10 rows of a 20 kHz DAQ in one.
    pub block_interval: Duration,
    /// With [`Encoding::Protobuf`]: the most rows one block holds.
    pub max_block_rows: usize,
    /// Offered every topic and message as written (the live view, [`super::RecordTap`]);
    /// `None`: nothing is.
    pub tap: Option<super::SharedTap>,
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
            encoding: Encoding::Protobuf,
            block_interval: Duration::from_micros(500),
            max_block_rows: 1024,
            tap: None,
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

/// What [`Recorder::finish`](super::Recorder::finish) hands back.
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
