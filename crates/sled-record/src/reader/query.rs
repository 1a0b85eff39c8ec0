//! What an opened [`Record`] answers: its identity, ending and integrity, its topics and
//! signals, time series in engineering units, raw CAN frames, events, state transitions,
//! metadata and attachments.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use mcap::records::Record as McapRecord;

use super::frame::for_each_in_chunk;
use super::{
    Attachment, Ending, EventRecord, FrameRecord, Integrity, Listing, Loss, Record, Series,
    SignalInfo, StateRecord, TopicInfo,
};
use crate::encode::{self, FrameJson, LogJson, StateJson};
use crate::error::{RecordError, Result};
use crate::names::*;
use crate::proto;
use crate::types::{Level, RecordSpec, RecordSummary, SignalKind};

impl Record {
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

    /// Calls `f(log_time_ns, data, binary)` for each message of `topic` in the intact chunks
    /// (`binary`: the message is protobuf, else JSON).
    fn for_each_message(&self, topic: &str, mut f: impl FnMut(u64, &[u8], bool)) {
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
                    f(
                        header.log_time,
                        &data,
                        self.binary_channels.contains(&header.channel_id),
                    );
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
        let samples = info.signals.first().map_or(info.messages, |s| s.messages);
        let mut rows: Vec<(u64, Vec<f64>)> = Vec::with_capacity(samples as usize);
        let mut out = vec![f64::NAN; fields.len()];
        self.for_each_message(topic, |t, data, binary| {
            if binary {
                // A damaged block is skipped whole: how many rows it held is unknown.
                let _ = proto::parse_block(data, fields.len(), |t, v| rows.push((t, v.to_vec())));
                return;
            }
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
            self.for_each_message(&t.topic, |log_time_ns, data, binary| {
                let frame = if binary {
                    proto::parse_frame(data).ok()
                } else {
                    serde_json::from_slice::<FrameJson>(data)
                        .ok()
                        .map(|f| f.to_frame())
                };
                if let Some(frame) = frame {
                    out.push(FrameRecord {
                        bus: name.clone(),
                        log_time_ns,
                        frame,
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
        self.for_each_message(TOPIC_EVENTS, |t, data, _| {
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
        self.for_each_message(TOPIC_STATE, |t, data, _| {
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
