//! Helpers shared by the integration tests: a record with every channel type, and the
//! Python `mcap` peer reader.
#![allow(clippy::unwrap_used, dead_code)]

use std::collections::BTreeMap;
use std::path::Path;

use sled_record::*;

/// Log time of t = 0 in the test records (an epoch-like clock, as the host uses).
pub const ORIGIN_NS: u64 = 1_800_000_000_000_000_000;

pub fn fast_options() -> RecordOptions {
    RecordOptions {
        sync_chunks: false,
        ..RecordOptions::default()
    }
}

pub fn spec(id: &str) -> RecordSpec {
    RecordSpec {
        test_id: id.to_string(),
        rig: "mock-rig".into(),
        pulse: "fig17:3".into(),
        seat: "B (load limiter 5660 lbf)".into(),
        software: "sledctl test".into(),
        started_unix_ns: 1_797_206_400_123_000_000,
        time_origin_ns: ORIGIN_NS,
    }
}

/// What the Python `mcap` package read from a file.
#[derive(Debug, serde::Deserialize)]
pub struct PyRead {
    pub counts: BTreeMap<String, u64>,
    /// Per-channel counts from the summary's statistics (indexed mode only).
    pub stats: Option<BTreeMap<String, u64>>,
    pub metadata: Vec<String>,
    pub attachments: Vec<String>,
    /// Messages checked against their channel's schema: JSON ones validated by its JSON schema,
    /// protobuf ones decoded with its `FileDescriptorSet` (`mcap-protobuf-support`).
    pub validated: u64,
    /// How the linear read ended, if with an exception.
    pub error: Option<String>,
}

const PY_READ: &str = r#"
import sys, json
from mcap.records import Channel, Message, Metadata, Attachment, Schema
path, mode, validate_every = sys.argv[1], sys.argv[2], int(sys.argv[3])
counts, meta, att, stats, err, validated = {}, [], [], None, None, 0
validators = {}
def check(schema, channel, data, n):
    global validated
    if validate_every <= 0 or n % validate_every != 0:
        return
    v = validators.get(channel.id)
    if channel.message_encoding == "protobuf":
        # Decoded with the FileDescriptorSet in the file, as Foxglove does.
        if v is None:
            from mcap_protobuf.decoder import DecoderFactory
            v = validators[channel.id] = DecoderFactory().decoder_for("protobuf", schema)
        v(data)
    else:
        import jsonschema
        if v is None:
            v = validators[channel.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
        v.validate(json.loads(data))
    validated += 1
if mode == "indexed":
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        r = make_reader(f)
        for schema, channel, message in r.iter_messages(log_time_order=True):
            n = counts.get(channel.topic, 0)
            counts[channel.topic] = n + 1
            check(schema, channel, message.data, n)
        meta = [m.name for m in r.iter_metadata()]
        att = [a.name for a in r.iter_attachments()]
        s = r.get_summary()
        stats = {s.channels[k].topic: v for k, v in s.statistics.channel_message_counts.items()}
else:
    from mcap.stream_reader import StreamReader
    channels, schemas = {}, {}
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels[rec.channel_id]
                    n = counts.get(ch.topic, 0)
                    counts[ch.topic] = n + 1
                    check(schemas[ch.schema_id], ch, rec.data, n)
                elif isinstance(rec, Metadata):
                    meta.append(rec.name)
                elif isinstance(rec, Attachment):
                    att.append(rec.name)
        except Exception as e:
            err = type(e).__name__ + ": " + str(e)
print(json.dumps({"counts": counts, "stats": stats, "metadata": meta, "attachments": att,
                  "validated": validated, "error": err}))
"#;

/// Reads `path` with the Python `mcap` package: `indexed` uses the summary (complete files),
/// otherwise a linear stream read that stops at the first error (truncated files). Every
/// `validate_every`-th message of each topic is checked against its JSON schema (0: none).
pub fn py_read(path: &Path, indexed: bool, validate_every: u64) -> PyRead {
    let out = sled_testkit::run_python(
        PY_READ,
        &[
            path.to_str().unwrap(),
            if indexed { "indexed" } else { "linear" },
            &validate_every.to_string(),
        ],
    );
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("python output {out:?}: {e}"))
}

/// Our reader's per-topic message counts.
pub fn our_counts(rec: &Record) -> BTreeMap<String, u64> {
    rec.topics()
        .iter()
        .filter(|t| t.messages > 0)
        .map(|t| (t.topic.clone(), t.messages))
        .collect()
}

const PY_COUNTS_MANY: &str = r#"
import sys, json
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
out = []
for path in sys.argv[1:]:
    counts = {}
    with open(path, "rb") as f:
        if path.endswith(".partial"):
            channels = {}
            try:
                for rec in StreamReader(f, validate_crcs=True).records:
                    if isinstance(rec, Channel):
                        channels[rec.id] = rec.topic
                    elif isinstance(rec, Message):
                        t = channels[rec.channel_id]
                        counts[t] = counts.get(t, 0) + 1
            except Exception:
                pass
        else:
            for _, channel, _ in make_reader(f).iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    out.append(counts)
print(json.dumps(out))
"#;

/// The Python `mcap` package finds the same per-topic message counts as our reader in every
/// file (an indexed read for finished files, a linear read for `.partial` ones).
pub fn assert_python_agrees(paths: &[&Path]) {
    let args: Vec<&str> = paths.iter().map(|p| p.to_str().unwrap()).collect();
    let py: Vec<BTreeMap<String, u64>> =
        serde_json::from_str(&sled_testkit::run_python(PY_COUNTS_MANY, &args)).unwrap();
    for (path, py_counts) in paths.iter().zip(py) {
        let ours = our_counts(&Record::open(path).unwrap());
        assert_eq!(
            py_counts,
            ours,
            "{}: python vs our per-topic counts",
            path.display()
        );
    }
}
