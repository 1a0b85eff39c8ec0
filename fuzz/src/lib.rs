//! What the fuzz targets do with their input, one function per target
//! (`fuzz_targets/<name>.rs` calls `sled_fuzz::<name>`): everything sledctl
//! reads from the bus or from a file, fed arbitrary bytes.
//!
//! The property is always "no panic, no hang, no runaway allocation", plus,
//! where a parser has an inverse, that the inverse reads back what was
//! parsed. Input that is not UTF-8 is read lossily, as a user's editor might
//! have written it. Seeds: `fuzz/seeds/<name>/`; run with `scripts/fuzz`.
//! A crash found here becomes a plain `#[test]` in the crate at fault.

use std::sync::{Once, OnceLock};

use sled_analysis::cfc::{Cfc, EndTreatment, FilterOptions, filter_cfc};
use sled_analysis::channel_csv;
use sled_config::{ConfigError, RigConfig};
use sled_protocol::{CanId, Database, Decoder, Frame, Message, candump};
use sled_pulse::{Catalog, Pulse, Tabulated};
use sled_record::Record;

fn db() -> &'static Database {
    sled_protocol::builtin().expect("the built-in DBC parses")
}

/// The frame decoder on every DBC message. Input: `[message index, shape,
/// payload…]`. The index picks a message of `rig-config/sled.dbc` (so every
/// message is reached from the first byte), the shape byte picks the
/// frame's format (as the DBC says, classic, FD, remote) and, with its top
/// bit, a foreign identifier from the payload's first four bytes. Checked:
/// the generated codec and the run-time decoder accept the same frames for
/// the same reason; what they accept is the same signal for signal, and it
/// re-encodes to a frame that decodes to the same message.
pub fn frame_decode(data: &[u8]) {
    let [which, shape, payload @ ..] = data else {
        return;
    };
    let db = db();
    let m = &db.messages[usize::from(*which) % db.messages.len()];
    let (id, payload) = if shape & 0x80 != 0 && payload.len() >= 4 {
        let raw = u32::from_le_bytes([payload[0], payload[1], payload[2], payload[3]]);
        let id = if raw & 0x8000_0000 != 0 {
            CanId::extended(raw & 0x1FFF_FFFF)
        } else {
            CanId::standard((raw & 0x7FF) as u16)
        };
        (id.expect("masked identifiers are valid"), &payload[4..])
    } else {
        let id = if m.extended {
            CanId::extended(m.id)
        } else {
            CanId::standard(m.id as u16)
        };
        (id.expect("the DBC's identifiers are valid"), payload)
    };
    let fd = match shape & 0x3 {
        0 => m.fd,
        1 => false,
        _ => true,
    };
    let brs = shape & 0x4 != 0;
    let frame = if shape & 0x3 == 3 && shape & 0x8 != 0 {
        Frame::remote(id, (shape >> 4) & 0x7)
    } else if fd {
        Frame::fd_padded(id, &payload[..payload.len().min(64)], brs)
            .map(|f| f.with_esi(shape & 0x10 != 0))
    } else {
        Frame::classic(id, &payload[..payload.len().min(8)])
    };
    let Ok(frame) = frame else {
        return;
    };

    let mut decoder = Decoder::new();
    let typed = decoder.decode_result(&frame);
    let dynamic = db.decode(&frame);
    match (&typed, &dynamic) {
        (Ok(msg), Ok(d)) => {
            assert_eq!(msg.name(), d.message.name.as_str());
            let mut values = Vec::new();
            msg.visit_signals(&mut |name, v| values.push((name, v)));
            assert_eq!(values.len(), d.signals.len(), "{frame}");
            for ((name, v), s) in values.iter().zip(&d.signals) {
                assert_eq!(*name, s.signal.name.as_str());
                assert!(
                    (v - s.value).abs() <= 1e-9 * s.value.abs().max(1.0),
                    "{frame}: {name} typed {v}, run-time {}",
                    s.value
                );
            }
            let again = msg.to_frame().unwrap_or_else(|e| {
                panic!("{frame}: a decoded {} does not encode: {e}", msg.name())
            });
            let back = Message::decode(&again)
                .unwrap_or_else(|e| panic!("{frame}: re-encoded as {again}, which fails: {e}"));
            assert_eq!(&back, msg, "{frame} → {again}");
        }
        (Err(a), Err(b)) => assert_eq!(
            std::mem::discriminant(a),
            std::mem::discriminant(b),
            "{frame}: the codec says {a}, the run-time decoder {b}"
        ),
        _ => panic!("{frame}: the codec says {typed:?}, the run-time decoder {dynamic:?}"),
    }
    let stats = decoder.stats();
    assert_eq!(stats.decoded + stats.refused(), 1);
    let _ = stats.to_string();
}

/// The candump-log parser, line by line, and the `cansend` frame syntax,
/// word by word. What parses formats back to text that parses to the same.
pub fn candump(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    for line in text.lines() {
        if let Ok(l) = candump::parse_line(line) {
            let shown = candump::format_line(l.secs, l.micros, &l.iface, &l.frame);
            let back = candump::parse_line(&shown)
                .unwrap_or_else(|e| panic!("{line:?} → {shown:?}, which fails: {e}"));
            assert_eq!(back, l, "{line:?} → {shown:?}");
            let _ = l.seconds();
        }
        for word in line.split_whitespace() {
            if let Ok(f) = candump::parse_frame(word) {
                let shown = f.to_string();
                let back = candump::parse_frame(&shown)
                    .unwrap_or_else(|e| panic!("{word:?} → {shown:?}, which fails: {e}"));
                assert_eq!(back, f, "{word:?} → {shown:?}");
            }
        }
    }
}

fn catalog() -> &'static Catalog {
    static CATALOG: OnceLock<Catalog> = OnceLock::new();
    CATALOG.get_or_init(|| sled_config::builtin::catalog().expect("the shipped catalog loads"))
}

fn mock_rig() -> &'static RigConfig {
    static RIG: OnceLock<RigConfig> = OnceLock::new();
    RIG.get_or_init(|| sled_config::builtin::mock_rig().expect("the shipped mock rig loads"))
}

/// A refusal must say where and what.
fn check_refusal(name: &str, e: &ConfigError) {
    if let ConfigError::Invalid(d) = e {
        assert!(!d.is_empty(), "{name}: refused without a reason");
        for x in d {
            assert_eq!(x.file, name);
            assert!(x.line >= 1 && x.column >= 1, "{x:?}");
            assert!(!x.message.is_empty(), "{x:?}");
        }
    }
    let _ = e.to_string();
}

/// What is done with a pulse once it is loaded: its numbers, and, with
/// `fly`, the profile the mock rig would fly (for pulses short enough to be
/// a crash pulse: the profiler samples the whole pulse at the control rate).
fn use_pulse(p: &Pulse, fly: bool) {
    let s = p.summary();
    let _ = p.shape.accel_g(s.duration_s * 0.5);
    if fly && p.shape.validate().is_ok() && s.duration_s.is_finite() && s.duration_s <= 2.0 {
        let _ = sled_pulse::profile(&p.shape, &mock_rig().rig_limits());
    }
}

/// The configuration loader: the text as `config check` reads it (the
/// kind detected from its tables, then that kind's parser), as one more
/// kind picked by the input's length (so a file of one kind is also read
/// as another, as a user's wrong `--rig` would), and as a tabulated-pulse
/// CSV; then what is done with what loads.
pub fn config(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let name = "fuzz.toml";
    if let Err(e) = sled_config::check(name, &text, catalog()) {
        check_refusal(name, &e);
    }
    let refused = match data.len() % 4 {
        0 => sled_config::parse_rig(name, &text).map(|rig| {
            let _ = rig.rig_limits();
        }),
        1 => sled_config::parse_seat(name, &text).map(|seat| {
            let _ = seat.occupied_weight_lb();
        }),
        2 => sled_config::parse_test(name, &text, catalog()).map(|test| {
            if let sled_config::PulseRef::Catalog(id) = &test.pulse
                && let Ok(p) = catalog().resolve(id)
            {
                use_pulse(&p, true);
            }
        }),
        _ => sled_config::parse_pulses(name, &text).map(|cat| {
            // Fly only a file's own pulse, not a whole shipped catalog per input.
            let fly = cat.pulses().len() <= 2;
            cat.pulses().iter().for_each(|p| use_pulse(p, fly));
        }),
    };
    if let Err(e) = refused {
        check_refusal(name, &e);
    }
    if let Ok(t) = Tabulated::from_csv(&text) {
        let p = Pulse::from_shape(
            "file:fuzz.csv",
            "fuzzed table",
            sled_pulse::Shape::Tabulated(t),
        );
        use_pulse(&p, true);
    }
}

/// Lets a panic raised inside the `mcap` crate unwind instead of aborting.
/// mcap 0.26 panics on some malformed chunks (an overflowing subtraction in
/// `sans_io/linear_reader.rs` with overflow checks on, found by this
/// target: `fuzz/seeds/record/mcap-chunk-length-overflow.mcap`);
/// `sled-record`'s reader runs mcap's reader under `catch_unwind` and
/// reports such a record as malformed. libFuzzer's panic hook aborts on
/// every panic, caught or not, so without this the target would stop on a
/// panic the product handles. Any other panic still aborts, and so does an
/// mcap panic the reader does not catch (libfuzzer-sys catches it around
/// the target and aborts).
fn let_mcap_panics_unwind() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let fuzzer_hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let in_mcap = info.location().is_some_and(|l| l.file().contains("/mcap-"));
            if !in_mcap {
                fuzzer_hook(info);
            }
        }));
    });
}

/// The MCAP reader through its public API: open the bytes as a record (as
/// a finished `.mcap` or, for inputs of odd length, a `.partial` one) and
/// read everything a command would.
pub fn record(data: &[u8]) {
    let_mcap_panics_unwind();
    let name = if data.len() % 2 == 0 {
        "fuzz.mcap"
    } else {
        "fuzz.mcap.partial"
    };
    let Ok(r) = Record::from_bytes(name, data.to_vec()) else {
        return;
    };
    let _ = (r.spec(), r.has_identity(), r.library(), r.ending().word());
    let _ = r.integrity().describe();
    let _ = (r.losses().len(), r.lost_messages(), r.time_s(0));
    for t in r.topics() {
        let _ = r.group_series(&t.topic);
        let _ = r.topic(&t.topic);
    }
    let names: Vec<String> = r.signals().iter().map(|s| s.name.clone()).collect();
    for n in &names {
        let _ = r.find_signal(n);
        let _ = r.series(n);
    }
    let _ = r.can_frames(None).len();
    let _ = (r.events().len(), r.state_transitions().len());
    for (meta, _) in r.metadata_records() {
        let _ = r.metadata(meta);
    }
    let _ = r.summary();
    for a in r.attachments() {
        let _ = r.attachment(&a.name);
    }
    let _ = format!("{r:?}");
}

/// `sledctl filter`'s input: the `time_s,value` table, its sample rate, and
/// the filter at the default end treatment and at ISO 6487's, CFC 60 and
/// 1000 (what the command does with a table before writing it).
pub fn filter_csv(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let Ok(channel) = channel_csv::parse(&text) else {
        return;
    };
    let Ok((rate_hz, _)) = channel.sample_rate_hz() else {
        return;
    };
    for class in [60.0, 1000.0] {
        let cfc = Cfc::new(class).expect("a standard class");
        for options in [
            FilterOptions::default(),
            FilterOptions {
                ends: EndTreatment::iso6487_annex_a(),
                ..FilterOptions::default()
            },
        ] {
            if let Ok(f) = filter_cfc(&channel.values, rate_hz, cfc, &options) {
                assert_eq!(f.values.len(), channel.values.len());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! The committed seeds (and any crash artifacts kept beside them) run
    //! clean through the same functions, without libFuzzer: a quick check
    //! on a stable toolchain that the targets and their seeds still fit.
    use std::path::Path;

    fn each_seed(target: &str, f: fn(&[u8])) -> usize {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("seeds")
            .join(target);
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = e.expect("a directory entry").path();
            f(&std::fs::read(&path).expect("a seed file"));
            n += 1;
        }
        n
    }

    #[test]
    fn every_seed_runs_clean() {
        for (target, f) in [
            ("frame_decode", super::frame_decode as fn(&[u8])),
            ("candump", super::candump),
            ("config", super::config),
            ("record", super::record),
            ("filter_csv", super::filter_csv),
        ] {
            assert!(each_seed(target, f) > 0, "{target}: no seeds");
        }
    }

    /// Writes the record seeds: one small record of every channel type,
    /// zstd-compressed and uncompressed, and a record cut short. Run after
    /// a change of the record format:
    /// `cargo test --manifest-path fuzz/Cargo.toml -- --ignored write_record_seeds`.
    #[test]
    #[ignore = "writes fuzz/seeds/record/"]
    fn write_record_seeds() {
        use sled_record::*;
        use std::collections::BTreeMap;

        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("seeds/record");
        std::fs::create_dir_all(&out).expect("the seed directory");
        let origin_ns = 1_800_000_000_000_000_000u64;
        for (name, compression) in [
            ("small-zstd", Compression::Zstd { level: 3 }),
            ("small-uncompressed", Compression::None),
        ] {
            let dir = tempfile::tempdir().expect("a scratch directory");
            let mut spec = RecordSpec::new(name, origin_ns);
            spec.rig = "mock-rig".into();
            let options = RecordOptions {
                compression,
                sync_chunks: false,
                ..RecordOptions::default()
            };
            let mut rec = Recorder::create(dir.path(), &spec, options).expect("a recorder");
            let bus = rec.add_can_bus("can0").expect("a bus");
            let sled = rec
                .add_group(
                    SignalKind::Measured,
                    "sled",
                    &[
                        Signal::new("sled_accel", "m/s^2").with("cfc", "60"),
                        Signal::new("sled_velocity", "m/s"),
                    ],
                )
                .expect("a group");
            let belt = rec
                .add_signal(SignalKind::Measured, Signal::new("belt_load", "lbf"))
                .expect("a signal");
            let timing = rec.add_loop_timing().expect("timing");
            rec.add_metadata(
                names::META_RIG,
                BTreeMap::from([("name".into(), "mock-rig".into())]),
            )
            .expect("metadata");
            rec.attach(
                "rig-config/mock-rig.toml",
                "application/toml",
                b"[rig]\nname = \"mock-rig\"\n".to_vec(),
            )
            .expect("an attachment");
            let mut p = rec.producer("seed").expect("a producer");
            p.push_state(origin_ns, "Idle", "Armed").expect("state");
            for k in 0..12u64 {
                let t_ns = origin_ns + k * 1_000_000;
                let flags = if k % 3 == 0 {
                    FrameFlags::FD | FrameFlags::BRS
                } else {
                    FrameFlags::empty()
                };
                let len = if k % 3 == 0 { 12 } else { 8 };
                let data: Vec<u8> = (0..len).map(|j| (k as u8) ^ j).collect();
                p.push_frame(
                    bus,
                    t_ns,
                    &CanFrame::new(0x100 + k as u32, flags, &data, t_ns),
                )
                .expect("a frame");
                p.push_row(sled, t_ns, &[k as f64 * 9.8, k as f64 * 0.01])
                    .expect("a row");
                p.push_timing(
                    timing,
                    t_ns,
                    &LoopTiming {
                        period_s: 1e-3,
                        jitter_s: 1e-6,
                        compute_s: 5e-5,
                        overruns: 0,
                    },
                )
                .expect("timing");
            }
            p.push_samples(belt, origin_ns, 500_000, &[1.0, 2.0, 3.0, 4.0])
                .expect("samples");
            p.push_event(origin_ns + 5_000_000, Level::Warning, "seed", "an event")
                .expect("an event");
            p.push_state(origin_ns + 12_000_000, "Armed", "Safe")
                .expect("state");
            drop(p);
            rec.set_summary(&RecordSummary::default())
                .expect("a summary");
            let done = rec.finish(Outcome::Completed).expect("finished");
            let bytes = std::fs::read(&done.path).expect("the record");
            std::fs::write(out.join(format!("{name}.mcap")), &bytes).expect("a seed");
            if name == "small-uncompressed" {
                std::fs::write(out.join("cut-short.mcap"), &bytes[..bytes.len() * 2 / 3])
                    .expect("a seed");
            }
        }
    }

    /// Writes the frame seeds: for every message of the DBC, a frame of its
    /// own format with each signal at the low end of its valid range (the
    /// first value-table entry for enumerations). Run after a DBC change:
    /// `cargo test --manifest-path fuzz/Cargo.toml -- --ignored write_frame_seeds`.
    #[test]
    #[ignore = "writes fuzz/seeds/frame_decode/"]
    fn write_frame_seeds() {
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("seeds/frame_decode");
        std::fs::create_dir_all(&out).expect("the seed directory");
        for (k, m) in super::db().messages.iter().enumerate() {
            let mut payload = vec![0u8; m.len];
            for s in &m.signals {
                let raw = match s.values.first() {
                    Some((v, _)) => i128::from(*v),
                    None => {
                        let (mut lo, hi) = s.raw_limits();
                        if let Some(min) = s.min.filter(|_| s.factor > 0.0) {
                            lo = lo.max(((min - s.offset) / s.factor).ceil() as i128);
                        }
                        (lo..=hi)
                            .take(1000)
                            .find(|r| s.raw_is_valid(*r))
                            .expect("a signal has a valid raw value")
                    }
                };
                s.insert(&mut payload, raw);
            }
            let mut seed = vec![k as u8, 0];
            seed.extend_from_slice(&payload);
            std::fs::write(out.join(format!("{:02}-{}", k, m.name)), seed).expect("a seed");
        }
    }
}
