//! Closing a record on the writer thread: the last drain, the outcome (message, log line and
//! metadata), the MCAP summary and footer, then the rename into place — or, when the file
//! failed, the whole record written to the fallback directory.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::mpsc;

use mcap::records::Metadata;

use super::thread::WriterState;
use super::{Control, FinishedRecord, LossReport, mcap_err};
use crate::encode::{self, TimeJson};
use crate::error::{RecordError, Result};
use crate::names::*;
use crate::queue::TOPIC_ID_OUTCOME;
use crate::types::*;

impl WriterState {
    pub(super) fn finish(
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
        // The blocks being filled are written before the outcome counts the messages.
        self.write_blocks()?;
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
