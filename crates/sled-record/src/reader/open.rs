//! [`Record::open`]: one walk over the file that frames every record, decodes each chunk
//! once, skips and counts what is damaged, and builds the [`Record`] with its topics, signals,
//! losses, ending and integrity.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use mcap::records::{Record as McapRecord, op};
use serde::Deserialize;

use super::frame::{
    MAGIC, Step, SummaryMap, Walker, boundary_ok, chunk_limit, for_each_in_chunk, known_opcode,
    opcode_name, parse, resync,
};
use super::{
    Attachment, ChunkLoc, Ending, FileState, Integrity, Loss, Record, SignalInfo, TopicAcc,
    TopicInfo,
};
use crate::encode::{LossJson, OutcomeJson};
use crate::error::{RecordError, Result};
use crate::names::*;
use crate::types::{RecordSpec, SignalKind};

/// A block message's rows: how many, and the first and last row's log time (ns).
type BlockRows = (u64, u64, u64);

struct ChannelDef {
    topic: String,
    schema_id: u16,
    metadata: BTreeMap<String, String>,
    /// Signal blocks in protobuf ([`crate::proto`]): one message holds several rows.
    blocks: bool,
    /// Protobuf messages of any kind (blocks, CAN frames).
    binary: bool,
}

impl ChannelDef {
    fn of(c: mcap::records::Channel) -> ChannelDef {
        let binary = c.message_encoding == crate::proto::ENCODING;
        let blocks =
            binary && c.metadata.get("sledctl.kind").map(String::as_str) == Some("signals");
        ChannelDef {
            topic: c.topic,
            schema_id: c.schema_id,
            metadata: c.metadata,
            blocks,
            binary,
        }
    }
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
        // Rows in the signal blocks of each block channel (a block is one message of many).
        let mut block_rows: HashMap<u16, u64> = HashMap::new();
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
                    channels.entry(c.id).or_insert(ChannelDef::of(c));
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
                    let mut msgs: Vec<(u16, u64, Option<BlockRows>)> = Vec::new();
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
                                McapRecord::Channel(c) => {
                                    found_channels.push((c.id, ChannelDef::of(c)))
                                }
                                McapRecord::Message { header, data } => {
                                    let id = header.channel_id;
                                    let blocks = channels
                                        .get(&id)
                                        .or_else(|| {
                                            found_channels
                                                .iter()
                                                .find(|(i, _)| *i == id)
                                                .map(|(_, c)| c)
                                        })
                                        .is_some_and(|c| c.blocks);
                                    // A block's rows span from its first to its last row time;
                                    // a damaged block counts as a message without rows.
                                    let rows = blocks.then(|| {
                                        crate::proto::block_times(&data).unwrap_or((
                                            0,
                                            header.log_time,
                                            header.log_time,
                                        ))
                                    });
                                    msgs.push((id, header.log_time, rows));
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
                    for (id, t, rows) in msgs {
                        in_chunk.insert(id);
                        let (first, last) = match rows {
                            Some((n, a, b)) if n > 0 => (a.min(t), b.max(t)),
                            _ => (t, t),
                        };
                        let c = counts.entry(id).or_insert((0, first, last));
                        c.0 += 1;
                        c.1 = c.1.min(first);
                        c.2 = c.2.max(last);
                        if let Some((n, _, _)) = rows {
                            *block_rows.entry(id).or_default() += n;
                        }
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
                    rows: 0,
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
                // A signal's samples: one per message, or the rows of its blocks.
                acc.rows += block_rows.get(id).copied().unwrap_or(*n);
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
                    s.messages = acc.rows;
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
        let binary_channels = channels
            .iter()
            .filter(|(_, c)| c.binary)
            .map(|(id, _)| *id)
            .collect();
        Ok(Record {
            path,
            binary_channels,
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
}
