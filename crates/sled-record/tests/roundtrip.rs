//! Every channel type goes in through producers on their own threads and comes back out the
//! same, through our reader and through the Python `mcap` package.
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;
use std::thread;

use common::*;
use sled_record::*;

const MS: u64 = 1_000_000;

fn frame(k: u64) -> CanFrame {
    let (flags, len) = match k % 5 {
        0 => (FrameFlags::FD | FrameFlags::BRS, 64),
        1 => (FrameFlags::empty(), 8),
        2 => (FrameFlags::EXTENDED, 3),
        3 => (FrameFlags::FD | FrameFlags::TX, 12),
        _ => (FrameFlags::ERROR, 0),
    };
    let data: Vec<u8> = (0..len)
        .map(|j| (k as u8).wrapping_mul(31).wrapping_add(j as u8))
        .collect();
    let id = if flags.contains(FrameFlags::EXTENDED) {
        0x18ff_5000 + (k % 3) as u32
    } else {
        0x100 + (k % 7) as u32
    };
    CanFrame::new(id, flags, &data, ORIGIN_NS + k * 250_000 + 17)
}

fn accel(t: f64) -> f64 {
    if t < 0.2 {
        20.0 * sled_units::STANDARD_GRAVITY_MPS2 * (1.0 - (t - 0.1).abs() / 0.1)
    } else {
        0.0
    }
}

#[test]
fn every_channel_type_round_trips_through_our_reader_and_python_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("rt-1"), fast_options()).unwrap();
    assert!(rec.partial_path().exists());

    let bus = rec.add_can_bus("can0").unwrap();
    let sled = rec
        .add_group(
            SignalKind::Measured,
            "sled",
            &[
                Signal::new("sled_accel", "m/s^2").with("cfc", "60"),
                Signal::new("sled_velocity", "m/s"),
                Signal::new("sled_position", "m"),
            ],
        )
        .unwrap();
    let belt = rec
        .add_signal(
            SignalKind::Measured,
            Signal::new("belt_load", "lbf").with("serial", "LC-0042"),
        )
        .unwrap();
    let daq_signals: Vec<Signal> = (0..10)
        .map(|k| Signal::new(format!("ch{k}"), if k < 5 { "kN" } else { "g" }))
        .collect();
    let daq = rec
        .add_group(SignalKind::Measured, "daq/node1", &daq_signals)
        .unwrap();
    let setpoint = rec
        .add_group(
            SignalKind::Command,
            "setpoint",
            &[
                Signal::new("accel_cmd", "m/s^2"),
                Signal::new("valve_cmd", "1"),
            ],
        )
        .unwrap();
    let timing = rec.add_loop_timing().unwrap();
    let pred = rec
        .add_group(
            SignalKind::SimPrediction,
            "loads",
            &[
                Signal::new("belt_load", "lbf"),
                Signal::new("front_leg_z", "lbf"),
            ],
        )
        .unwrap();
    let lock = rec
        .add_group(
            SignalKind::SimLockstep,
            "loads",
            &[
                Signal::new("belt_load", "lbf"),
                Signal::new("front_leg_z", "lbf"),
            ],
        )
        .unwrap();

    rec.add_metadata(
        names::META_RIG,
        BTreeMap::from([
            ("name".into(), "mock-rig".into()),
            ("stroke".into(), "1.8 m".into()),
        ]),
    )
    .unwrap();
    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
    struct Seat {
        preset: String,
        overrides: BTreeMap<String, f64>,
        load_limiter_lbf: Option<f64>,
    }
    let seat = Seat {
        preset: "B".into(),
        overrides: BTreeMap::from([("FLL".into(), 5660.0)]),
        load_limiter_lbf: Some(5660.0),
    };
    rec.add_metadata_from(names::META_SEAT, &seat).unwrap();
    let toml = b"[rig]\nname = \"mock-rig\"\nstroke = \"1.8 m\"\n".to_vec();
    let dbc = b"VERSION \"\"\nBO_ 256 Setpoint: 8 Host\n".to_vec();
    rec.attach("rig-config/mock-rig.toml", "application/toml", toml.clone())
        .unwrap();
    rec.attach("rig-config/sled.dbc", "text/plain", dbc.clone())
        .unwrap();

    // The prediction goes in before the shot from a thread that may wait: a tiny queue with
    // Backpressure::Wait must still lose nothing.
    let mut pre = rec
        .producer_with("prediction", 16, Backpressure::Wait)
        .unwrap();
    for k in 0..300u64 {
        let t = k as f64 * 1e-3;
        pre.push_row(pred, ORIGIN_NS + k * MS, &[1000.0 * accel(t), -50.0 * t])
            .unwrap();
    }

    let mut control = rec.producer("control").unwrap();
    let mut can = rec.producer("can-rx").unwrap();
    let mut sim = rec.producer("sim").unwrap();
    let control_thread = thread::spawn(move || {
        control.push_state(ORIGIN_NS, "Idle", "Armed").unwrap();
        control
            .push_state(ORIGIN_NS + MS, "Armed", "Firing")
            .unwrap();
        for k in 0..400u64 {
            let t_ns = ORIGIN_NS + k * MS;
            let t = k as f64 * 1e-3;
            let a = accel(t);
            control
                .push_row(sled, t_ns, &[a, a * t, 0.5 * a * t * t])
                .unwrap();
            control.push_row(setpoint, t_ns, &[a, a / 200.0]).unwrap();
            control
                .push_timing(
                    timing,
                    t_ns,
                    &LoopTiming {
                        period_s: 1e-3 + k as f64 * 1e-9,
                        jitter_s: 2e-6,
                        compute_s: 5e-5,
                        overruns: k / 100,
                    },
                )
                .unwrap();
        }
        control
            .push_state(ORIGIN_NS + 400 * MS, "Firing", "Braking")
            .unwrap();
        control
            .push_event(
                ORIGIN_NS + 401 * MS,
                Level::Warning,
                "limits",
                "velocity 92 % of the rig's limit",
            )
            .unwrap();
        control
    });
    let can_thread = thread::spawn(move || {
        for k in 0..1600u64 {
            can.push_frame(bus, ORIGIN_NS + k * 250_000, &frame(k))
                .unwrap();
        }
        for block in 0..20u64 {
            let vals: Vec<f64> = (0..40)
                .map(|j| (block * 40 + j) as f64 * 1.25 - 300.0)
                .collect();
            can.push_samples(belt, ORIGIN_NS + block * 40 * 500_000, 500_000, &vals)
                .unwrap();
        }
        for k in 0..800u64 {
            let row: Vec<f64> = (0..10)
                .map(|c| c as f64 * 1000.0 + k as f64 * 0.001)
                .collect();
            can.push_row(daq, ORIGIN_NS + k * 500_000, &row).unwrap();
        }
        can
    });
    let sim_thread = thread::spawn(move || {
        for k in 0..400u64 {
            let t = k as f64 * 1e-3;
            sim.push_row(lock, ORIGIN_NS + k * MS, &[990.0 * accel(t), f64::NAN])
                .unwrap();
        }
        sim
    });
    let _control = control_thread.join().unwrap();
    let _can = can_thread.join().unwrap();
    let _sim = sim_thread.join().unwrap();
    rec.set_summary(&RecordSummary {
        peaks: vec![Peak {
            channel: "belt_load".into(),
            kind: SignalKind::Measured,
            value: 5660.0,
            unit: "lbf".into(),
            time_s: 0.101,
        }],
        notes: BTreeMap::from([("acceptance".into(), "pass".into())]),
    })
    .unwrap();
    let done = rec.finish(Outcome::Completed).unwrap();
    assert_eq!(done.lost_messages, 0);
    assert_eq!(done.path, dir.path().join("rt-1.mcap"));
    assert!(
        !dir.path().join("rt-1.mcap.partial").exists(),
        "the partial file is renamed away"
    );

    // --- our reader
    let r = Record::open(&done.path).unwrap();
    assert_eq!(r.ending(), &Ending::Completed);
    assert!(
        r.integrity().complete && r.integrity().problem.is_none(),
        "{:?}",
        r.integrity()
    );
    assert_eq!(r.integrity().damaged_chunks, 0);
    assert!(r.losses().is_empty());
    assert_eq!(r.spec(), &spec("rt-1"));
    let expected: BTreeMap<String, u64> = [
        ("/can/can0", 1600),
        ("/measured/sled", 400),
        // 800 samples each at 2 kHz: one a block (blocks of 0.5 ms).
        ("/measured/belt_load", 800),
        ("/measured/daq/node1", 800),
        ("/command/setpoint", 400),
        ("/control/timing", 400),
        ("/sim/prediction/loads", 300),
        ("/sim/lockstep/loads", 400),
        ("/host/state", 3),
        // 3 state lines + 1 event + the outcome line
        ("/events", 5),
        ("/record/outcome", 1),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    assert_eq!(our_counts(&r), expected);
    assert_eq!(r.integrity().messages, expected.values().sum::<u64>());
    assert_eq!(done.messages, r.integrity().messages);

    // Signals: names, units, kinds, and exact values on the right time axis.
    let sa = r.series("sled_accel").unwrap();
    assert_eq!(
        (sa.unit.as_str(), sa.kind, sa.topic.as_str()),
        ("m/s^2", SignalKind::Measured, "/measured/sled")
    );
    assert_eq!(sa.time_s.len(), 400);
    for (k, (t, v)) in sa.time_s.iter().zip(&sa.values).enumerate() {
        assert_eq!(*t, (k as u64 * MS) as f64 / 1e9);
        assert_eq!(*v, accel(k as f64 * 1e-3));
    }
    let info = r.find_signal("sled_accel").unwrap();
    assert_eq!(info.metadata.get("cfc").map(String::as_str), Some("60"));
    let bl = r.series("belt_load").unwrap(); // the measured one: the sims share the name
    assert_eq!((bl.unit.as_str(), bl.kind), ("lbf", SignalKind::Measured));
    assert_eq!(bl.values.len(), 800);
    assert!(
        bl.values
            .iter()
            .enumerate()
            .all(|(j, v)| *v == j as f64 * 1.25 - 300.0)
    );
    assert!(
        bl.time_s
            .windows(2)
            .all(|w| (w[1] - w[0] - 5e-4).abs() < 1e-12)
    );
    let lk = r.series("/sim/lockstep/loads.front_leg_z").unwrap();
    assert!(
        lk.values.iter().all(|v| v.is_nan()),
        "NaN goes in as null and comes back as NaN"
    );
    let pr = r.series("/sim/prediction/loads.belt_load").unwrap();
    assert_eq!(pr.kind, SignalKind::SimPrediction);
    assert_eq!(pr.values.len(), 300);
    let daq_all = r.group_series("/measured/daq/node1").unwrap();
    assert_eq!(daq_all.len(), 10);
    assert_eq!(daq_all[7].unit, "g");
    assert_eq!(daq_all[7].values[799], 7000.0 + 799.0 * 0.001);
    let per = r.series("period").unwrap();
    assert_eq!((per.unit.as_str(), per.kind), ("s", SignalKind::Control));
    assert_eq!(per.values[3], 1e-3 + 3e-9);
    assert_eq!(r.series("overruns").unwrap().values[399], 3.0);
    assert_eq!(r.series("valve_cmd").unwrap().unit, "1");
    match r.series("front_leg_z") {
        Err(RecordError::AmbiguousChannel { candidates, .. }) => {
            assert!(
                candidates.contains("/sim/prediction/loads.front_leg_z")
                    && candidates.contains("/sim/lockstep/loads.front_leg_z")
            )
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        r.series("nope"),
        Err(RecordError::NoSuchChannel { .. })
    ));

    // Raw frames come back bit for bit.
    let frames = r.can_frames(Some("can0"));
    assert_eq!(frames.len(), 1600);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.frame, frame(k as u64), "frame {k}");
        assert_eq!(f.log_time_ns, ORIGIN_NS + k as u64 * 250_000);
    }
    assert!(r.can_frames(Some("can1")).is_empty());

    // Events and states.
    let states: Vec<(String, String)> = r
        .state_transitions()
        .into_iter()
        .map(|s| (s.from, s.to))
        .collect();
    assert_eq!(
        states,
        [
            ("Idle", "Armed"),
            ("Armed", "Firing"),
            ("Firing", "Braking")
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
    );
    let events = r.events();
    assert!(events.iter().any(|e| e.level == Some(Level::Warning)
        && e.source == "limits"
        && e.text.contains("92 %")));
    let last = events.last().unwrap();
    assert_eq!(
        (last.source.as_str(), last.text.as_str(), last.level),
        ("recorder", "test completed", Some(Level::Info))
    );

    // Metadata and attachments.
    assert_eq!(
        r.metadata(names::META_RIG).unwrap().get("stroke").unwrap(),
        "1.8 m"
    );
    let seat_meta = r.metadata(names::META_SEAT).unwrap();
    assert_eq!(seat_meta.get("overrides.FLL").unwrap(), "5660.0");
    assert_eq!(
        r.metadata_as::<Seat>(names::META_SEAT).unwrap().unwrap(),
        seat
    );
    assert_eq!(
        r.metadata(names::META_OUTCOME)
            .unwrap()
            .get("outcome")
            .unwrap(),
        "completed"
    );
    assert_eq!(r.attachment("rig-config/mock-rig.toml").unwrap().data, toml);
    assert_eq!(r.attachment("rig-config/sled.dbc").unwrap().data, dbc);
    assert_eq!(
        r.attachment("rig-config/sled.dbc").unwrap().media_type,
        "text/plain"
    );
    let s = r.summary().unwrap();
    assert_eq!(s.peaks[0].value, 5660.0);

    // --- the Python mcap package: indexed read (summary), schema validation of every message.
    let py = py_read(&done.path, true, 1);
    assert_eq!(py.counts, expected, "python per-topic counts");
    assert_eq!(
        py.stats.as_ref().unwrap(),
        &expected,
        "python summary statistics"
    );
    assert_eq!(py.validated, expected.values().sum::<u64>());
    for name in [
        names::META_RECORD,
        names::META_RIG,
        names::META_SEAT,
        names::META_SUMMARY,
        names::META_OUTCOME,
    ] {
        assert!(
            py.metadata.iter().any(|m| m == name),
            "python sees metadata {name}: {:?}",
            py.metadata
        );
    }
    assert_eq!(
        py.attachments,
        ["rig-config/mock-rig.toml", "rig-config/sled.dbc"]
    );
    // and a linear read agrees and ends cleanly
    let lin = py_read(&done.path, false, 0);
    assert_eq!(lin.counts, expected);
    assert_eq!(lin.error, None);

    // The listing reads the same identity without decoding data.
    let list = list_dir(dir.path()).unwrap();
    assert_eq!(list.len(), 1);
    let l = list[0].as_ref().unwrap();
    assert_eq!(
        (l.test_id.as_str(), l.pulse.as_str(), &l.ending),
        ("rt-1", "fig17:3", &Ending::Completed)
    );
    assert_eq!(l.started_utc, "2026-12-14T00:00:00.123Z");
    assert_eq!(l.lost_messages, Some(0));
    assert_eq!(l.peaks.len(), 1);
}

#[test]
fn an_aborted_test_says_why_to_our_reader_and_to_plain_mcap_tools() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("ab-1"), fast_options()).unwrap();
    let g = rec
        .add_signal(SignalKind::Measured, Signal::new("sled_accel", "g"))
        .unwrap();
    let mut p = rec.producer("control").unwrap();
    for k in 0..100 {
        p.push_sample(g, ORIGIN_NS + k * MS, k as f64).unwrap();
    }
    let done = rec.abort("operator Ctrl-C during Firing").unwrap();
    assert_eq!(
        done.outcome,
        Outcome::aborted("operator Ctrl-C during Firing")
    );
    // Pushing after close is refused, not counted as lost.
    assert_eq!(p.push_sample(g, ORIGIN_NS, 0.0), Err(PushError::Closed));
    assert_eq!(p.lost(), 0);

    let r = Record::open(&done.path).unwrap();
    assert_eq!(
        r.ending(),
        &Ending::Aborted {
            reason: "operator Ctrl-C during Firing".into()
        }
    );
    assert!(
        r.events()
            .last()
            .unwrap()
            .text
            .contains("test aborted: operator Ctrl-C during Firing")
    );
    let script = r#"
import sys, json
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    outcome = [json.loads(m.data) for _, c, m in r.iter_messages(topics=["/record/outcome"])]
    meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
print(json.dumps({"message": outcome, "meta": meta["sledctl.outcome"]}))
"#;
    let out: serde_json::Value = serde_json::from_str(&sled_testkit::run_python(
        script,
        &[done.path.to_str().unwrap()],
    ))
    .unwrap();
    assert_eq!(out["message"][0]["outcome"], "aborted");
    assert_eq!(out["message"][0]["reason"], "operator Ctrl-C during Firing");
    assert_eq!(out["meta"]["outcome"], "aborted");
    assert_eq!(out["meta"]["reason"], "operator Ctrl-C during Firing");
    assert_python_agrees(&[&done.path]);
}

#[test]
fn a_recorder_dropped_without_closing_is_closed_as_aborted() {
    let dir = tempfile::tempdir().unwrap();
    {
        let mut rec = Recorder::create(dir.path(), &spec("drop-1"), fast_options()).unwrap();
        let g = rec
            .add_signal(SignalKind::Measured, Signal::new("x", "m"))
            .unwrap();
        let mut p = rec.producer("p").unwrap();
        p.push_sample(g, ORIGIN_NS, 1.0).unwrap();
    }
    let r = Record::open(dir.path().join("drop-1.mcap")).unwrap();
    assert_eq!(
        r.ending(),
        &Ending::Aborted {
            reason: "record dropped without being closed".into()
        }
    );
    assert_eq!(r.series("x").unwrap().values, [1.0]);
    assert_python_agrees(&[&dir.path().join("drop-1.mcap")]);
}

#[test]
fn a_record_is_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let rec = Recorder::create(dir.path(), &spec("once"), fast_options()).unwrap();
    // Same id while the first is still being written: its partial file is in the way.
    match Recorder::create(dir.path(), &spec("once"), fast_options()) {
        Err(RecordError::Exists { path }) => assert!(path.ends_with("once.mcap.partial")),
        other => panic!("{other:?}"),
    }
    rec.finish(Outcome::Completed).unwrap();
    match Recorder::create(dir.path(), &spec("once"), fast_options()) {
        Err(RecordError::Exists { path }) => assert!(path.ends_with("once.mcap")),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        Recorder::create(dir.path(), &spec("../escape"), fast_options()),
        Err(RecordError::BadName {
            what: "test id",
            ..
        })
    ));
    assert_python_agrees(&[&dir.path().join("once.mcap")]);
}

#[test]
fn registration_rejects_what_a_reader_could_not_tell_apart() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("names"), fast_options()).unwrap();
    rec.add_group(SignalKind::Measured, "sled", &[Signal::new("a", "g")])
        .unwrap();
    let dup_topic = rec.add_group(SignalKind::Measured, "sled", &[Signal::new("b", "g")]);
    assert!(
        matches!(dup_topic, Err(RecordError::BadName { what: "topic", .. })),
        "{dup_topic:?}"
    );
    let dup_signal = rec.add_group(SignalKind::Measured, "other", &[Signal::new("a", "g")]);
    assert!(
        matches!(
            dup_signal,
            Err(RecordError::BadName {
                what: "signal name",
                ..
            })
        ),
        "{dup_signal:?}"
    );
    // The same name under another kind is fine (measured vs simulated).
    rec.add_group(SignalKind::SimLockstep, "sled", &[Signal::new("a", "g")])
        .unwrap();
    assert!(matches!(
        rec.add_signal(SignalKind::Measured, Signal::new("c", "")),
        Err(RecordError::BadName { what: "unit", .. })
    ));
    let wide: Vec<Signal> = (0..17).map(|k| Signal::new(format!("w{k}"), "1")).collect();
    assert!(rec.add_group(SignalKind::Measured, "wide", &wide).is_err());
    // A row of the wrong width, or a handle from another record, is refused.
    let g = rec
        .add_group(
            SignalKind::Command,
            "two",
            &[Signal::new("p", "1"), Signal::new("q", "1")],
        )
        .unwrap();
    let mut p = rec.producer("p").unwrap();
    assert_eq!(p.push_row(g, 0, &[1.0]), Err(PushError::Mismatch));
    let mut other = Recorder::create(dir.path(), &spec("names-2"), fast_options()).unwrap();
    let mut q = other.producer("q").unwrap();
    assert_eq!(q.push_row(g, 0, &[1.0, 2.0]), Err(PushError::Mismatch));
    assert!(rec.producer("p").is_err(), "producer names are unique");
    let a = other.finish(Outcome::Completed).unwrap().path;
    let b = rec.finish(Outcome::Completed).unwrap().path;
    assert_python_agrees(&[&a, &b]);
}

#[test]
fn chunks_close_every_flush_interval_of_data_or_at_the_size_limit() {
    let dir = tempfile::tempdir().unwrap();
    let options = RecordOptions {
        flush_interval: std::time::Duration::from_millis(250),
        max_chunk_bytes: 64 << 10,
        ..fast_options()
    };
    let mut rec = Recorder::create(dir.path(), &spec("chunks"), options).unwrap();
    let g = rec
        .add_group(
            SignalKind::Measured,
            "sled",
            &[Signal::new("a", "g"), Signal::new("v", "m/s")],
        )
        .unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    let mut p = rec.producer_with("p", 1 << 16, Backpressure::Wait).unwrap();
    // 2 s of sparse data (100 Hz): chunks close on time span.
    for k in 0..200u64 {
        p.push_row(g, ORIGIN_NS + k * 10 * MS, &[k as f64, 1.0])
            .unwrap();
    }
    // then a dense burst of frames in 50 ms of data: chunks close on size.
    for k in 0..5000u64 {
        let t = ORIGIN_NS + 2000 * MS + k * 10_000;
        p.push_frame(
            bus,
            t,
            &CanFrame::new(0x300, FrameFlags::FD, &[k as u8; 64], t),
        )
        .unwrap();
    }
    let done = rec.finish(Outcome::Completed).unwrap();
    let script = r#"
import sys, json
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    s = make_reader(f).get_summary()
print(json.dumps([[c.message_start_time, c.message_end_time, c.uncompressed_size] for c in s.chunk_indexes]))
"#;
    let chunks: Vec<(u64, u64, u64)> = serde_json::from_str(&sled_testkit::run_python(
        script,
        &[done.path.to_str().unwrap()],
    ))
    .unwrap();
    let with_data: Vec<&(u64, u64, u64)> = chunks.iter().filter(|c| c.1 > 0).collect();
    for (start, end, size) in &with_data {
        assert!(
            end - start < 250 * MS,
            "a chunk spans {} ms of data",
            (end - start) / MS
        );
        assert!(*size < (64 << 10) + 1024, "a chunk holds {size} bytes");
    }
    let sparse = with_data
        .iter()
        .filter(|c| c.1 < ORIGIN_NS + 2000 * MS)
        .count();
    assert!((8..=10).contains(&sparse), "2 s of data in {sparse} chunks");
    let dense = with_data.len() - sparse;
    // 5000 frames of 31 + 80 bytes (protobuf) in chunks of 64 KiB.
    assert!(
        dense >= 8,
        "5000 frames of ~110 bytes in {dense} chunks of 64 KiB"
    );
    assert_python_agrees(&[&done.path]);
}

#[test]
fn a_quiet_record_still_closes_its_chunk_within_the_interval() {
    let dir = tempfile::tempdir().unwrap();
    let options = RecordOptions {
        flush_interval: std::time::Duration::from_millis(100),
        ..fast_options()
    };
    let mut rec = Recorder::create(dir.path(), &spec("quiet"), options).unwrap();
    let g = rec
        .add_signal(SignalKind::Measured, Signal::new("x", "m"))
        .unwrap();
    let mut p = rec.producer("p").unwrap();
    p.push_sample(g, ORIGIN_NS, 1.0).unwrap();
    // One message and then nothing: the wall-clock age still closes the chunk.
    let t0 = std::time::Instant::now();
    while rec
        .status()
        .durable_by_topic
        .get("/measured/x")
        .copied()
        .unwrap_or(0)
        < 1
    {
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(2),
            "the message never became durable"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let done = rec.finish(Outcome::Completed).unwrap();
    assert_python_agrees(&[&done.path]);
}

#[test]
fn topics_registered_while_producers_run_lose_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("late"), fast_options()).unwrap();
    let mut p = rec.producer("p").unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<SignalGroup>();
    let pusher = thread::spawn(move || {
        // Each group is pushed on the moment its handle arrives, racing the registration.
        for (k, g) in rx.iter().enumerate() {
            for j in 0..50u64 {
                p.push_sample(g, ORIGIN_NS + j * MS, (k as u64 * 100 + j) as f64)
                    .unwrap();
            }
        }
    });
    for k in 0..40 {
        let g = rec
            .add_signal(SignalKind::Measured, Signal::new(format!("late{k}"), "N"))
            .unwrap();
        tx.send(g).unwrap();
    }
    drop(tx);
    pusher.join().unwrap();
    let done = rec.finish(Outcome::Completed).unwrap();
    let r = Record::open(&done.path).unwrap();
    for k in 0..40u64 {
        let s = r.series(&format!("late{k}")).unwrap();
        assert_eq!(
            s.values,
            (0..50).map(|j| (k * 100 + j) as f64).collect::<Vec<_>>()
        );
    }
    assert_python_agrees(&[&done.path]);
}

fn noisy_started(rec: &Recorder) -> u64 {
    rec.status()
        .queues
        .iter()
        .find(|q| q.name == "noisy")
        .map_or(0, |q| q.worst_fill as u64)
}

#[test]
fn producers_added_while_the_writer_is_busy_are_all_drained() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("busy"), fast_options()).unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    // Keep the writer busy draining so registrations arrive while it is mid-drain.
    // (A long queue kept full makes each drain pass long.)
    let mut noisy = rec
        .producer_with("noisy", 1 << 16, Backpressure::Wait)
        .unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let noise = thread::spawn(move || {
        let mut k = 0u64;
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
            noisy
                .push_frame(
                    bus,
                    ORIGIN_NS + k,
                    &CanFrame::new(1, FrameFlags::empty(), &[], k),
                )
                .unwrap();
            k += 1;
        }
        k
    });
    while noisy_started(&rec) < 1 << 15 {
        thread::sleep(std::time::Duration::from_millis(1));
    }
    let mut prev = rec.producer_with("p0", 16, Backpressure::Drop).unwrap();
    let mut keep = Vec::new();
    for k in 0..100u64 {
        // A new topic, a new producer, and at once an item on the new topic from the old one.
        let g = rec
            .add_signal(SignalKind::Measured, Signal::new(format!("s{k}"), "1"))
            .unwrap();
        let mut next = rec
            .producer_with(&format!("p{}", k + 1), 16, Backpressure::Drop)
            .unwrap();
        prev.push_sample(g, ORIGIN_NS, 1.0).unwrap();
        next.push_sample(g, ORIGIN_NS + 1, 2.0).unwrap();
        keep.push(prev);
        prev = next;
        // Spread the registrations over many drain passes.
        thread::sleep(std::time::Duration::from_millis(1));
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let frames = noise.join().unwrap();
    let done = rec.finish(Outcome::Completed).unwrap();
    assert_eq!(done.lost_messages, 0);
    let r = Record::open(&done.path).unwrap();
    assert_eq!(r.topic("/can/can0").unwrap().messages, frames);
    for k in 0..100 {
        assert_eq!(
            r.series(&format!("s{k}")).unwrap().values,
            [1.0, 2.0],
            "signal s{k}"
        );
    }
    assert_python_agrees(&[&done.path]);
}
