//! A full queue loses data, and the record says exactly what was lost, where and when.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use sled_record::*;

#[test]
fn queue_overflow_is_counted_per_channel_recorded_as_an_event_and_in_the_outcome() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(dir.path(), &spec("ovf-1"), fast_options()).unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    let sled = rec
        .add_group(SignalKind::Measured, "sled", &[Signal::new("accel", "g")])
        .unwrap();
    let mut fast = rec.producer_with("can-rx", 8, Backpressure::Drop).unwrap();
    let mut calm = rec.producer("control").unwrap();

    // A burst far faster than the writer drains (it sleeps 1 ms when idle): most of it is lost.
    let (mut ok_frames, mut lost_frames, mut ok_rows, mut lost_rows) = (0u64, 0u64, 0u64, 0u64);
    for k in 0..5_000u64 {
        let t = ORIGIN_NS + k * 10_000;
        match fast.push_frame(
            bus,
            t,
            &CanFrame::new(0x100, FrameFlags::empty(), &[k as u8], t),
        ) {
            Ok(()) => ok_frames += 1,
            Err(PushError::Full) => lost_frames += 1,
            Err(e) => panic!("{e}"),
        }
        match fast.push_row(sled, t, &[k as f64]) {
            Ok(()) => ok_rows += 1,
            Err(PushError::Full) => lost_rows += 1,
            Err(e) => panic!("{e}"),
        }
    }
    assert!(
        lost_frames > 0 && lost_rows > 0,
        "the burst must overflow an 8-item queue"
    );
    assert_eq!(fast.lost(), lost_frames + lost_rows);
    // The other producer's queue is not affected.
    for k in 0..100u64 {
        calm.push_event(ORIGIN_NS + k, Level::Debug, "control", "tick")
            .unwrap();
    }
    // The writer notices the loss while running (the host's watchdog can see it in status).
    let t0 = std::time::Instant::now();
    while rec.status().lost_messages < lost_frames + lost_rows {
        assert!(t0.elapsed().as_secs() < 5, "status never showed the loss");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let done = rec.finish(Outcome::Completed).unwrap();
    assert_eq!(done.lost_messages, lost_frames + lost_rows);
    let mut by_topic: Vec<(String, u64)> = done
        .losses
        .iter()
        .map(|l| (l.topic.clone(), l.lost))
        .collect();
    by_topic.sort();
    assert_eq!(
        by_topic,
        [
            ("/can/can0".to_string(), lost_frames),
            ("/measured/sled".to_string(), lost_rows)
        ]
    );
    let q = done.queues.iter().find(|q| q.name == "can-rx").unwrap();
    assert_eq!((q.capacity, q.lost), (8, lost_frames + lost_rows));
    assert!(q.worst_fill <= 8 && q.worst_fill > 0);
    assert_eq!(
        done.queues
            .iter()
            .find(|q| q.name == "control")
            .unwrap()
            .lost,
        0
    );

    let r = Record::open(&done.path).unwrap();
    // What got through is there; what did not is accounted for, per channel.
    assert_eq!(r.topic("/can/can0").unwrap().messages, ok_frames);
    // Rows 10 µs apart go in blocks of 0.5 ms: the samples are what got through.
    assert_eq!(r.find_signal("accel").unwrap().messages, ok_rows);
    assert_eq!(r.series("accel").unwrap().values.len() as u64, ok_rows);
    assert_eq!(r.lost_messages(), lost_frames + lost_rows);
    let mut losses: Vec<(String, String, u64)> = r
        .losses()
        .iter()
        .map(|l| (l.topic.clone(), l.producer.clone(), l.lost))
        .collect();
    losses.sort();
    assert_eq!(
        losses,
        [
            ("/can/can0".to_string(), "can-rx".to_string(), lost_frames),
            (
                "/measured/sled".to_string(),
                "can-rx".to_string(),
                lost_rows
            )
        ]
    );
    for l in r.losses() {
        assert!(
            l.first_s >= 0.0 && l.last_s >= l.first_s && l.last_s < 0.05,
            "{l:?}"
        );
    }
    // Recorded as events (error level), and the outcome says so.
    let events = r.events();
    assert!(events.iter().any(|e| e.level == Some(Level::Error)
        && e.source == "recorder"
        && e.text.contains("overflowed")));
    let last = events.last().unwrap();
    assert_eq!(last.level, Some(Level::Warning));
    assert!(
        last.text.starts_with("test completed (") && last.text.contains("messages lost"),
        "{}",
        last.text
    );
    let meta = r.metadata(names::META_OUTCOME).unwrap();
    assert_eq!(meta["lost_messages"], (lost_frames + lost_rows).to_string());
    assert_eq!(meta["lost./can/can0"], lost_frames.to_string());
    assert_eq!(meta["queue.can-rx.capacity"], "8");
    assert_eq!(
        peek(&done.path).unwrap().lost_messages,
        Some(lost_frames + lost_rows)
    );
    // Python sees the same counts, the loss messages included.
    let py = py_read(&done.path, true, 1);
    assert_eq!(py.counts, our_counts(&r));
    assert!(py.counts["/record/loss"] >= 2);
}
