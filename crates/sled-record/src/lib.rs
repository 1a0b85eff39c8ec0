//! Recording tests to MCAP and reading them back, with nothing lost.
//!
//! A shot happens once; its record must be kept whole. This crate writes one MCAP file per
//! test (`<dir>/<test-id>.mcap`), indexed, zstd-compressed in chunks closed at least every
//! 250 ms of data, with the schema of every topic in the file (protobuf for signal blocks and CAN
//! frames, JSON for the rest) so Foxglove plots every channel as it is, and reads any
//! such file back — complete, aborted, or cut short by a crash — for replay, reports and the
//! `sledctl log` commands.
//!
//! - Writing: [`Recorder`] (owner: registration, metadata, attachments, close) and one
//!   [`Producer`] per thread (lock-free, allocation-free pushes of [`CanFrame`]s, signal
//!   rows, [`LoopTiming`], events and state transitions). See [`writer`] for the life of a
//!   record and [`queue`] for the threading.
//! - Reading: [`Record::open`] and [`list_dir`]. See [`reader`].
//! - For people: [`describe`] (what `sledctl log` prints).
//! - Names: the topic scheme and metadata record names are in [`names`].
//!
//! The crate knows nothing of CAN transports or of the host: callers convert their frames,
//! states and decoded channels into the types of [`types`].

pub mod describe;
pub mod encode;
pub mod error;
pub mod names;
pub mod proto;
pub mod queue;
pub mod reader;
pub mod shot;
pub mod space;
pub mod types;
pub mod writer;

pub use error::{RecordError, Result};
pub use queue::{Backpressure, CanBus, Producer, PushError, SignalGroup};
pub use reader::{
    Attachment, Ending, EventRecord, FileState, FrameRecord, Integrity, Listing, Loss, Record,
    Series, SignalInfo, StateRecord, TopicInfo, list_dir, peek,
};
pub use types::{
    CanFrame, EVENT_TEXT_BYTES, FrameFlags, Level, LoopTiming, MAX_CAN_DATA, MAX_GROUP_WIDTH,
    Outcome, Peak, RecordSpec, RecordSummary, Signal, SignalKind,
};
pub use writer::{
    Compression, Encoding, FinishedRecord, LossReport, QueueStats, RecordOptions, RecordTap,
    Recorder, SharedTap, Status, TapTopic, flatten_metadata,
};
