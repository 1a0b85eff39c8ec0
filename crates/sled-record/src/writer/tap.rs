//! The record's tap ([`RecordTap`]): the writer thread offers every topic it defines and every
//! message it writes, exactly as they go into the file (same channel ids, schemas and encoded
//! bytes), to an optional observer — the live view (`sled-live`) — so a live client sees
//! what the record holds and nothing else.
//!
//! The writer thread is the only caller, after the message is in the file: a tap can never
//! cost the record a message. The control thread never calls it (it pushes to its queue as
//! without a tap), so a tap cannot slow the control loop by construction.

use std::fmt;
use std::sync::Arc;

/// One topic as the record defines it (its MCAP schema and channel).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TapTopic<'a> {
    /// The record's MCAP channel id (the [`RecordTap::message`] calls carry it).
    pub channel_id: u16,
    pub topic: &'a str,
    /// The message encoding (`protobuf` or `json`).
    pub encoding: &'a str,
    pub schema_name: &'a str,
    /// The schema encoding (`protobuf`: a `FileDescriptorSet`; `jsonschema`: JSON text).
    pub schema_encoding: &'a str,
    /// The schema as the file holds it (bytes).
    pub schema: &'a [u8],
}

/// An observer of what the writer thread writes.
///
/// Every method is called on the writer thread and must return at once: never block, never
/// wait on a client, never grow without bound. A slow observer drops (and counts) what it
/// cannot take; the record is written whatever it does.
pub trait RecordTap: Send + Sync + fmt::Debug {
    /// A new record begins (its topics follow): what an earlier record defined is gone.
    fn begin(&self, record_id: &str);
    /// A topic is defined (before any of its messages).
    fn topic(&self, topic: &TapTopic<'_>);
    /// A message was written to the file on `channel_id` at `log_time_ns`.
    fn message(&self, channel_id: u16, log_time_ns: u64, data: &[u8]);
    /// The record ended (closed, aborted or failed): nothing more comes from it.
    fn end(&self);
}

/// A tap shared by the recorder options that carry it.
pub type SharedTap = Arc<dyn RecordTap>;
