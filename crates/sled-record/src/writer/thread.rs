//! The writer thread ([`WriterState`]): drains the producer queues, encodes each item,
//! writes the messages into chunks and closes them on time, size or request, reports losses
//! and publishes its [`Status`].

use std::collections::BTreeMap;
use std::fs::File;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

use mcap::records::MessageHeader;

use super::LOG_TARGET;
use super::sink::McapWriter;
use super::sync::Syncer;
use super::tap::TapTopic;
use super::{
    Control, FinishedRecord, QueueStats, RecordOptions, Status, TopicBody, TopicDef, mcap_err,
};
use crate::encode::{self, RowKeys, TimeJson};
use crate::error::{RecordError, Result};
use crate::proto::{self, Block};
use crate::queue::*;
use crate::types::*;

enum WBody {
    Can {
        binary: bool,
    },
    Group {
        keys: RowKeys,
    },
    /// Rows gathered into protobuf blocks: the block being filled.
    Block {
        block: Block,
    },
    Fixed,
}

pub(super) struct WTopic {
    name: String,
    mcap_id: u16,
    body: WBody,
    seq: u32,
    written: u64,
    durable: u64,
}

pub(super) struct Queue {
    consumer: rtrb::Consumer<Item>,
    pub(super) shared: Arc<ProducerShared>,
    worst_fill: usize,
    items: u64,
    lost_seen: u64,
}

#[derive(Default)]
pub(super) struct ChunkState {
    open: bool,
    bytes: u64,
    min_ns: u64,
    max_ns: u64,
    opened: Option<Instant>,
}

#[derive(Default, Clone, Copy)]
pub(super) struct LossSeen {
    pub(super) count: u64,
    pub(super) first_ns: u64,
    pub(super) last_ns: u64,
}

pub(super) struct WriterState {
    pub(super) path: PathBuf,
    pub(super) final_path: PathBuf,
    pub(super) mcap: Option<McapWriter>,
    pub(super) sync_file: Option<File>,
    /// The file itself, to give back its reservation and sync it at close.
    pub(super) file: Option<File>,
    /// Why writing the file failed, once it did (the sink sets it).
    pub(super) file_failed: Arc<OnceLock<String>>,
    pub(super) options: RecordOptions,
    pub(super) time_origin_ns: u64,
    pub(super) buf: Vec<u8>,
    pub(super) topics: Vec<Option<WTopic>>,
    pub(super) queues: Vec<Queue>,
    pub(super) chunk: ChunkState,
    pub(super) messages: u64,
    pub(super) chunks_closed: u64,
    pub(super) min_time: Option<u64>,
    pub(super) max_time: Option<u64>,
    pub(super) status: Arc<Mutex<Status>>,
    pub(super) closed: Arc<AtomicBool>,
    pub(super) syncer: Option<Syncer>,
    /// (topic, queue index) -> what has been reported so far.
    pub(super) losses: BTreeMap<(u16, usize), LossSeen>,
    /// A Finish met while looking for a registration; acted on by the main loop.
    pub(super) pending_finish: Option<Outcome>,
    /// Items copied out of one queue, being written.
    pub(super) scratch: Vec<Item>,
}

/// Items taken from one queue per pass.
pub(super) const DRAIN_BATCH: usize = 4096;

impl Drop for WriterState {
    fn drop(&mut self) {
        // Not finished (an error, a panic): hand the file back without a summary or footer,
        // so it reads as what it is, a record cut short, and never as a complete one.
        if let Some(w) = self.mcap.take() {
            let _ = w.into_inner();
        }
        if let Some(tap) = &self.options.tap {
            tap.end();
        }
    }
}

impl WriterState {
    pub(super) fn mcap(&mut self) -> Result<&mut McapWriter> {
        self.mcap.as_mut().ok_or_else(|| RecordError::Writer {
            path: self.path.clone(),
            detail: "the MCAP writer is gone".into(),
        })
    }

    pub(super) fn run(mut self, control: mpsc::Receiver<Control>) -> Result<FinishedRecord> {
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

    pub(super) fn handle(&mut self, c: Control) -> Result<()> {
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

    pub(super) fn add_topic(&mut self, id: u16, def: TopicDef) -> Result<()> {
        let path = self.path.clone();
        let mcap = self.mcap()?;
        let schema_encoding = if def.encoding == proto::ENCODING {
            proto::ENCODING
        } else {
            "jsonschema"
        };
        let schema_id = mcap
            .add_schema(&def.schema_name, schema_encoding, &def.schema)
            .map_err(mcap_err(&path, "schema"))?;
        let mcap_id = mcap
            .add_channel(schema_id, &def.name, def.encoding, &def.metadata)
            .map_err(mcap_err(&path, "channel"))?;
        if let Some(tap) = &self.options.tap {
            tap.topic(&TapTopic {
                channel_id: mcap_id,
                topic: &def.name,
                encoding: def.encoding,
                schema_name: &def.schema_name,
                schema_encoding,
                schema: &def.schema,
            });
        }
        let body = match def.body {
            TopicBody::Can { binary } => WBody::Can { binary },
            TopicBody::Block { width } => WBody::Block {
                block: Block::new(width),
            },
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

    pub(super) fn topic_name(&self, id: u16) -> String {
        self.topics
            .get(usize::from(id))
            .and_then(|t| t.as_ref())
            .map(|t| t.name.clone())
            .unwrap_or_else(|| format!("#{id}"))
    }

    /// Drains every queue once (at most [`DRAIN_BATCH`] items from each, so control messages
    /// and chunk ages are looked at often); returns the number of items written.
    pub(super) fn drain_all(&mut self, control: &mpsc::Receiver<Control>) -> Result<usize> {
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
                let binary = matches!(
                    self.topics.get(usize::from(*topic)),
                    Some(Some(WTopic {
                        body: WBody::Can { binary: true },
                        ..
                    }))
                );
                if binary {
                    proto::frame(&mut buf, frame);
                } else {
                    encode::frame(&mut buf, frame);
                }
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
                if self.append_to_block(*topic, *log_time_ns, &values[..usize::from(*width)])? {
                    return Ok(());
                }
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

    /// Adds a row to its group's block when the group is written in blocks (writing the block
    /// it closes first); `false` when the group is not.
    fn append_to_block(&mut self, topic: u16, t_ns: u64, values: &[f64]) -> Result<bool> {
        let interval_ns = self.options.block_interval.as_nanos() as u64;
        let max_rows = self.options.max_block_rows.max(1);
        let mut buf = std::mem::take(&mut self.buf);
        let full = match self.topics.get_mut(usize::from(topic)) {
            Some(Some(WTopic {
                body: WBody::Block { block },
                ..
            })) if block.width() == values.len() => {
                if block.is_full_for(t_ns, interval_ns, max_rows) {
                    let t0 = block.t0_ns();
                    block.take_into(&mut buf);
                    Some(t0)
                } else {
                    None
                }
            }
            _ => {
                self.buf = buf;
                return Ok(false);
            }
        };
        let r = match full {
            Some(t0) => self.write_msg(topic, t0, &buf),
            None => Ok(()),
        };
        self.buf = buf;
        r?;
        // The row joins the (possibly new) block; it counts toward the open chunk's age and
        // span like a written message, so a block is never older than the chunk rule allows.
        if let Some(Some(WTopic {
            body: WBody::Block { block },
            ..
        })) = self.topics.get_mut(usize::from(topic))
        {
            block.push(t_ns, values);
        }
        self.chunk_touched(0);
        self.chunk.min_ns = self.chunk.min_ns.min(t_ns);
        self.chunk.max_ns = self.chunk.max_ns.max(t_ns);
        Ok(true)
    }

    /// Writes every block being filled (before a chunk closes, so it holds all rows pushed).
    pub(super) fn write_blocks(&mut self) -> Result<()> {
        let mut buf = std::mem::take(&mut self.buf);
        let mut result = Ok(());
        for id in 0..self.topics.len() {
            let t0 = match self.topics.get_mut(id) {
                Some(Some(WTopic {
                    body: WBody::Block { block },
                    ..
                })) if !block.is_empty() => {
                    let t0 = block.t0_ns();
                    block.take_into(&mut buf);
                    t0
                }
                _ => continue,
            };
            if let Err(e) = self.write_raw(id as u16, t0, &buf) {
                result = Err(e);
                break;
            }
        }
        self.buf = buf;
        result
    }

    pub(super) fn write_log(
        &mut self,
        t_ns: u64,
        level: Level,
        source: &str,
        text: &str,
    ) -> Result<()> {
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

    pub(super) fn write_msg(&mut self, topic: u16, t_ns: u64, data: &[u8]) -> Result<()> {
        let interval_ns = self.options.flush_interval.as_nanos() as u64;
        if self.chunk.open
            && self.chunk.min_ns != u64::MAX
            && t_ns.max(self.chunk.max_ns) - t_ns.min(self.chunk.min_ns) >= interval_ns
        {
            self.close_chunk()?;
        }
        self.write_raw(topic, t_ns, data)?;
        if self.chunk.bytes >= self.options.max_chunk_bytes {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes one message into the open chunk, without closing it.
    fn write_raw(&mut self, topic: u16, t_ns: u64, data: &[u8]) -> Result<()> {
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
        // After the file has it: the live view sees only what the record holds.
        if let Some(tap) = &self.options.tap {
            tap.message(header.channel_id, t_ns, data);
        }
        self.messages += 1;
        self.min_time = Some(self.min_time.map_or(t_ns, |m| m.min(t_ns)));
        self.max_time = Some(self.max_time.map_or(t_ns, |m| m.max(t_ns)));
        // 31 bytes of message record header besides the data.
        self.chunk_touched(31 + data.len() as u64);
        self.chunk.min_ns = self.chunk.min_ns.min(t_ns);
        self.chunk.max_ns = self.chunk.max_ns.max(t_ns);
        Ok(())
    }

    /// Closes the open chunk (writes it whole and flushes to the OS): the crash-safe point.
    pub(super) fn close_chunk(&mut self) -> Result<()> {
        self.write_blocks()?;
        let path = self.path.clone();
        self.mcap()?
            .flush()
            .map_err(mcap_err(&path, "closing a chunk"))?;
        if self.chunk.open {
            self.chunk.open = false;
            self.chunks_closed += 1;
            tracing::debug!(
                target: LOG_TARGET,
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

    pub(super) fn publish_status(&mut self) {
        let Ok(mut st) = self.status.lock() else {
            return;
        };
        st.messages_written = self.messages;
        if st.in_memory.is_none()
            && let Some(why) = self.file_failed.get()
        {
            tracing::info!(target: LOG_TARGET, record = %self.path.display(), %why, "writing the record failed: kept in memory");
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

    pub(super) fn check_losses(&mut self) -> Result<()> {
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
}
