//! Framing the records of an MCAP byte slice ([`Walker`]), finding where to resume after
//! damage (the summary's index or a scan for the next whole valid record), and decoding a
//! chunk once, CRC first, without a parser panic or a wild allocation.

use std::collections::{BTreeMap, BTreeSet};
use std::panic::{AssertUnwindSafe, catch_unwind};

use mcap::records::{ChunkHeader, Record as McapRecord, op};

use crate::names::*;

pub(super) const MAGIC: &[u8] = mcap::MAGIC;
/// A chunk claiming more than this uncompressed is treated as damaged, not allocated.
const MAX_CHUNK_UNCOMPRESSED: u64 = 1 << 30;

/// The most a chunk of this record may hold uncompressed: the writer's chunk limit (from the
/// identity) plus room for the message that crossed it, or 1 GiB when unknown.
pub(super) fn chunk_limit(
    header: &ChunkHeader,
    metadata: &[(String, BTreeMap<String, String>)],
) -> usize {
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

/// Frames the records of an MCAP byte slice: (offset, opcode, body).
pub(super) struct Walker<'a> {
    pub(super) buf: &'a [u8],
    pub(super) pos: usize,
}

pub(super) enum Step<'a> {
    Record(usize, u8, &'a [u8]),
    End,
    /// The file ends inside a record: what it claimed.
    Cut(String),
}

impl<'a> Walker<'a> {
    pub(super) fn next(&mut self) -> Step<'a> {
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

pub(super) fn opcode_name(op: u8) -> &'static str {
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
pub(super) fn known_opcode(opcode: u8) -> bool {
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
pub(super) fn boundary_ok(buf: &[u8], pos: usize) -> bool {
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
pub(super) struct SummaryMap {
    /// Offsets of the chunks, their message indexes, attachments and metadata records, and of
    /// the data end record: the places to resume at after damage.
    pub(super) starts: BTreeSet<usize>,
    pub(super) chunk_starts: BTreeSet<usize>,
    pub(super) chunks: usize,
    pub(super) messages: Option<u64>,
}

impl SummaryMap {
    /// Reads the footer at the end of the file and the summary it points to. `None` when
    /// either is missing or damaged (then the reader resynchronises by scanning).
    pub(super) fn read(buf: &[u8]) -> Option<SummaryMap> {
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
pub(super) fn resync(buf: &[u8], pos: usize, map: Option<&SummaryMap>) -> Option<usize> {
    if let Some(m) = map {
        return m.starts.range(pos + 1..).next().copied();
    }
    (pos + 1..buf.len().saturating_sub(9)).find(|&p| valid_record_at(buf, p))
}

/// Parses one record body, turning any panic of the parser into an error (a damaged file must
/// never bring the reader down).
pub(super) fn parse(opcode: u8, body: &[u8]) -> std::result::Result<McapRecord<'_>, String> {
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
pub(super) fn for_each_in_chunk(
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
