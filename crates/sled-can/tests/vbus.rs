//! The virtual bus: vcan semantics (every member sees every frame in one
//! total order, own frames on request, filters), CAN arbitration, pacing by
//! bit time, fault injection, and members in several processes — including
//! ones that die, even while holding the bus lock.
//!
//! Cross-process tests re-run this test binary as the child (the test
//! function checks `SLED_VBUS_CHILD` first and plays the child's part).
#![allow(clippy::unwrap_used)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use sled_can::clock::{Clock, ManualClock, MonotonicClock, Timestamp};
use sled_can::vbus::{BusConfig, BusFaults, MemberFaults, Vbus, VbusSpec};
use sled_can::{CanId, Error, Filter, Frame, OpenOptions, Transport};
use sled_protocol::bits::exact_bits;

fn unique(tag: &str) -> String {
    format!(
        "t-{tag}-{}-{}",
        std::process::id(),
        sled_can::clock::monotonic_now().as_nanos() % 1_000_000_007
    )
}

fn sid(id: u16) -> CanId {
    CanId::standard(id).unwrap()
}

fn classic(id: u16, data: &[u8]) -> Frame {
    Frame::classic(sid(id), data).unwrap()
}

fn unpaced() -> BusConfig {
    BusConfig {
        nominal_bps: 0,
        data_bps: 0,
        fd: true,
    }
}

fn inproc(cfg: BusConfig) -> Arc<Vbus> {
    Vbus::in_process(cfg, Arc::new(MonotonicClock)).unwrap()
}

fn recv_n(m: &impl Transport, n: usize, timeout: Duration) -> Vec<sled_can::Received> {
    let deadline = Instant::now() + timeout;
    let mut out = Vec::new();
    while out.len() < n && Instant::now() < deadline {
        if let Some(r) = m.recv_timeout(Duration::from_millis(50)).unwrap() {
            out.push(r);
        }
    }
    out
}

/// Sends, waiting while the member's queue is full.
fn send_wait(m: &impl Transport, f: &Frame) {
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        match m.send(f) {
            Ok(()) => return,
            Err(Error::TxQueueFull { .. }) if Instant::now() < deadline => {
                std::thread::sleep(Duration::from_micros(200));
            }
            Err(e) => panic!("send: {e}"),
        }
    }
}

#[test]
fn every_member_sees_every_frame_own_only_on_request() {
    let bus = inproc(unpaced());
    let a = bus.join(OpenOptions { receive_own: true }).unwrap();
    let b = bus.join(OpenOptions::default()).unwrap();
    let c = bus.join(OpenOptions::default()).unwrap();
    a.send(&classic(0x100, &[1])).unwrap();
    b.send(&classic(0x101, &[2])).unwrap();
    let ra = recv_n(&a, 2, Duration::from_secs(1));
    let rb = recv_n(&b, 1, Duration::from_secs(1));
    let rc = recv_n(&c, 2, Duration::from_secs(1));
    assert_eq!(ra.len(), 2);
    assert!(ra[0].own && !ra[1].own, "{ra:?}");
    assert_eq!(rb.len(), 1, "b does not get its own frame back");
    assert_eq!(rb[0].frame, classic(0x100, &[1]));
    assert_eq!(
        rc.iter().map(|r| r.frame.id().raw()).collect::<Vec<_>>(),
        vec![0x100, 0x101]
    );
    assert_eq!(rc[0].bus_seq.unwrap() + 1, rc[1].bus_seq.unwrap());
    assert!(b.recv_timeout(Duration::from_millis(20)).unwrap().is_none());
}

#[test]
fn filters_and_formats() {
    let bus = inproc(unpaced());
    let tx = bus.join(OpenOptions::default()).unwrap();
    let rx = bus.join(OpenOptions::default()).unwrap();
    rx.set_filters(&[Filter::parse("180:7F0").unwrap()])
        .unwrap();
    for id in [0x17F, 0x180, 0x18F, 0x190] {
        tx.send(&classic(id, &[])).unwrap();
    }
    let fd = Frame::fd(sid(0x181), &[7; 64], true).unwrap();
    tx.send(&fd).unwrap();
    let ext = Frame::classic(CanId::extended(0x180).unwrap(), &[]).unwrap();
    tx.send(&ext).unwrap();
    let got = recv_n(&rx, 3, Duration::from_secs(1));
    let ids: Vec<_> = got.iter().map(|r| r.frame.id()).collect();
    assert_eq!(ids, vec![sid(0x180), sid(0x18F), sid(0x181)]);
    assert_eq!(got[2].frame, fd);
    assert!(
        rx.recv_timeout(Duration::from_millis(20))
            .unwrap()
            .is_none()
    );

    // A classic-only bus refuses CAN FD frames, like vcan with MTU 16.
    let classic_bus = inproc(BusConfig {
        fd: false,
        ..unpaced()
    });
    let m = classic_bus.join(OpenOptions::default()).unwrap();
    assert!(!m.fd_capable());
    match m.send(&fd) {
        Err(Error::FrameTooLarge {
            len: 64, mtu: 16, ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn arbitration_lets_the_highest_priority_frame_go_next() {
    // On a manual clock the schedule is exact and deterministic.
    let clock = Arc::new(ManualClock::new(Timestamp::from_nanos(1_000_000)));
    let bus = Vbus::in_process(BusConfig::default(), clock.clone()).unwrap();
    let bulk = bus.join(OpenOptions::default()).unwrap();
    let urgent = bus.join(OpenOptions::default()).unwrap();
    let rx = bus.join(OpenOptions::default()).unwrap();
    for i in 0..10u8 {
        bulk.send(&Frame::fd(sid(0x700), &[i; 64], true).unwrap())
            .unwrap();
    }
    clock.advance(Duration::from_micros(1));
    urgent.send(&classic(0x010, &[0xAB])).unwrap();
    // Nothing is visible before its last bit is on the wire.
    assert!(rx.try_recv().unwrap().is_none());
    clock.advance(Duration::from_millis(10));
    let got = recv_n(&rx, 11, Duration::from_secs(1));
    let ids: Vec<u32> = got.iter().map(|r| r.frame.id().raw()).collect();
    assert_eq!(ids[0], 0x700, "the frame already on the wire finishes");
    assert_eq!(
        ids[1], 0x010,
        "then the urgent frame wins arbitration: {ids:x?}"
    );
    assert!(ids[2..].iter().all(|i| *i == 0x700));
    // Frames follow each other back to back, each for its exact bit time.
    let mut t = 1_000_000u64;
    for r in &got {
        if r.frame.id().raw() == 0x010 {
            // Arrived during the first bulk frame; starts when it ends.
        }
        let d = exact_bits(&r.frame).nanos(1_000_000, 5_000_000);
        t += d;
        assert_eq!(r.timestamp.as_nanos(), t, "{}", r.frame);
    }
}

/// Pacing: frames kept queued on four senders leave back to back at the
/// bus bit rate, each for its exact bit time, on a manual clock (the same
/// schedule a real clock gives; how close to it a receiver wakes in wall
/// time is the benchmark's figure, `cargo bench -p sled-can --bench vbus`,
/// the paced receive latency).
fn pacing_at(bitrate: u32) {
    let clock = Arc::new(ManualClock::new(Timestamp::from_nanos(1_000_000)));
    let bus = Vbus::in_process(
        BusConfig {
            nominal_bps: bitrate,
            data_bps: bitrate,
            fd: false,
        },
        clock.clone(),
    )
    .unwrap();
    let rx = bus.join(OpenOptions::default()).unwrap();
    let senders: Vec<_> = (0..4)
        .map(|_| bus.join(OpenOptions::default()).unwrap())
        .collect();
    let n = 800usize;
    let frames: Vec<Frame> = (0..n)
        .map(|i| classic(0x100 + (i % 4) as u16, &(i as u64).to_le_bytes()))
        .collect();
    let expected_ns: u64 = frames
        .iter()
        .map(|f| exact_bits(f).nanos(bitrate, bitrate))
        .sum();
    // Sender k sends frames k, k + 4, ...; every queue is refilled each
    // 0.5 ms, far sooner than it empties, so the bus never idles.
    let mut next = [0usize; 4];
    let mut got = Vec::with_capacity(n);
    while got.len() < n {
        for (k, s) in senders.iter().enumerate() {
            while let Some(f) = frames.get(k + 4 * next[k]) {
                match s.send(f) {
                    Ok(()) => next[k] += 1,
                    Err(Error::TxQueueFull { .. }) => break,
                    Err(e) => panic!("send: {e}"),
                }
            }
        }
        clock.advance(Duration::from_micros(500));
        while let Some(r) = rx.try_recv().unwrap() {
            got.push(r);
        }
        assert!(
            clock.now().as_nanos() < 1_000_000 + 10 * expected_ns,
            "{} of {n} frames after {} ns",
            got.len(),
            clock.now().as_nanos()
        );
    }
    // Each frame starts when the one before it ends.
    for w in got.windows(2) {
        let d = exact_bits(&w[1].frame).nanos(bitrate, bitrate);
        assert_eq!(
            w[1].timestamp.as_nanos() - w[0].timestamp.as_nanos(),
            d,
            "{} after {}",
            w[1].frame,
            w[0].frame
        );
    }
    let first_len = exact_bits(&got[0].frame).nanos(bitrate, bitrate);
    let bus_span = got[n - 1].timestamp.as_nanos() - got[0].timestamp.as_nanos();
    assert_eq!(bus_span, expected_ns - first_len);
}

#[test]
fn pacing_at_500_kbit_s() {
    pacing_at(500_000);
}

#[test]
fn pacing_at_1_mbit_s() {
    pacing_at(1_000_000);
}

#[test]
fn loss_injection_is_counted() {
    let bus = inproc(unpaced());
    let tx = bus.join(OpenOptions::default()).unwrap();
    let lossy = bus.join(OpenOptions::default()).unwrap();
    let clean = bus.join(OpenOptions::default()).unwrap();
    lossy.set_faults(MemberFaults {
        rx_loss: 0.25,
        ..Default::default()
    });
    let n = 2000;
    for i in 0..n {
        tx.send(&classic(0x200, &(i as u32).to_le_bytes())).unwrap();
    }
    let got_lossy = recv_n(&lossy, n, Duration::from_millis(300));
    let got_clean = recv_n(&clean, n, Duration::from_secs(2));
    assert_eq!(got_clean.len(), n);
    let dropped = lossy.stats().rx_dropped_injected as usize;
    assert_eq!(got_lossy.len() + dropped, n);
    assert!(
        (400..600).contains(&dropped),
        "{dropped} of {n} dropped at 25 %"
    );
    // Order is kept for what does arrive.
    assert!(got_lossy.windows(2).all(|w| w[0].bus_seq < w[1].bus_seq));

    // Loss on the bus itself: nobody gets the frame; the bus counts it.
    bus.set_faults(BusFaults {
        loss: 0.1,
        error_rate: 0.0,
    });
    let before = bus.stats();
    for i in 0..n {
        tx.send(&classic(0x201, &(i as u32).to_le_bytes())).unwrap();
    }
    bus.set_faults(BusFaults::default());
    let got = recv_n(&clean, n, Duration::from_millis(300));
    let lost = (bus.stats().lost_injected - before.lost_injected) as usize;
    assert_eq!(got.len() + lost, n);
    assert!((100..300).contains(&lost), "{lost}");

    // Transmit loss at one sender.
    tx.set_faults(MemberFaults {
        tx_loss: 1.0,
        ..Default::default()
    });
    tx.send(&classic(0x202, &[])).unwrap();
    assert_eq!(tx.stats().tx_dropped_injected, 1);
    assert!(
        clean
            .recv_timeout(Duration::from_millis(20))
            .unwrap()
            .is_none()
    );
}

#[test]
fn delay_injection_keeps_order() {
    let bus = inproc(unpaced());
    let tx = bus.join(OpenOptions::default()).unwrap();
    let slow = bus.join(OpenOptions::default()).unwrap();
    slow.set_faults(MemberFaults {
        rx_delay: Duration::from_millis(30),
        ..Default::default()
    });
    let sent = Instant::now();
    tx.send(&classic(0x300, &[1])).unwrap();
    tx.send(&classic(0x301, &[2])).unwrap();
    let got = recv_n(&slow, 2, Duration::from_secs(1));
    assert!(sent.elapsed() >= Duration::from_millis(30));
    assert_eq!(
        got.iter().map(|r| r.frame.id().raw()).collect::<Vec<_>>(),
        vec![0x300, 0x301]
    );
}

#[test]
fn error_frames_cost_bus_time_but_frames_arrive() {
    let bus = inproc(BusConfig::default());
    let tx = bus.join(OpenOptions::default()).unwrap();
    let rx = bus.join(OpenOptions::default()).unwrap();
    bus.set_faults(BusFaults {
        loss: 0.0,
        error_rate: 0.3,
    });
    for i in 0..50u8 {
        send_wait(&tx, &classic(0x400, &[i]));
    }
    let got = recv_n(&rx, 50, Duration::from_secs(2));
    assert_eq!(got.len(), 50);
    assert!(
        got.iter()
            .enumerate()
            .all(|(i, r)| r.frame.data() == [i as u8])
    );
    assert!(bus.stats().error_frames > 5, "{:?}", bus.stats());
}

#[test]
fn bus_off_is_reported_and_recovers() {
    let bus = inproc(unpaced());
    let node = bus.join(OpenOptions::default()).unwrap();
    let other = bus.join(OpenOptions::default()).unwrap();
    node.bus_off(Some(Duration::from_millis(100))).unwrap();
    match node.send(&classic(0x500, &[])) {
        Err(Error::BusOff { .. }) => {}
        other => panic!("{other:?}"),
    }
    // Its receiver is told once, then sees nothing sent while it is off.
    other.send(&classic(0x501, &[1])).unwrap();
    match node.recv_timeout(Duration::from_millis(50)) {
        Err(e @ Error::BusOff { .. }) => assert!(e.is_transient()),
        other => panic!("{other:?}"),
    }
    assert!(
        node.recv_timeout(Duration::from_millis(20))
            .unwrap()
            .is_none()
    );
    assert_eq!(node.stats().bus_off_events, 1);
    std::thread::sleep(Duration::from_millis(110));
    node.send(&classic(0x502, &[2])).unwrap();
    other.send(&classic(0x503, &[3])).unwrap();
    let got = recv_n(&node, 1, Duration::from_secs(1));
    assert_eq!(got[0].frame.id().raw(), 0x503);
    let seen = recv_n(&other, 1, Duration::from_secs(1));
    assert_eq!(seen[0].frame.id().raw(), 0x502);
    // Until recovered by hand.
    node.bus_off(None).unwrap();
    assert!(node.send(&classic(0x504, &[])).is_err());
    node.recover();
    node.send(&classic(0x505, &[])).unwrap();
}

#[test]
fn a_reader_that_falls_behind_counts_what_it_lost() {
    let bus = inproc(unpaced());
    let tx = bus.join(OpenOptions::default()).unwrap();
    let lazy = bus.join(OpenOptions::default()).unwrap();
    let n = sled_can::vbus::RING + 500;
    for i in 0..n {
        tx.send(&classic(0x600, &(i as u32).to_le_bytes())).unwrap();
    }
    let first = lazy.try_recv().unwrap().unwrap();
    assert_eq!(lazy.stats().rx_overruns, 500);
    assert_eq!(first.frame.data(), &500u32.to_le_bytes());
}

#[test]
fn manual_clock_makes_pacing_deterministic() {
    let clock = Arc::new(ManualClock::new(Timestamp::ZERO));
    let bus = Vbus::in_process(
        BusConfig {
            nominal_bps: 1_000_000,
            data_bps: 5_000_000,
            fd: true,
        },
        clock.clone(),
    )
    .unwrap();
    let tx = bus.join(OpenOptions::default()).unwrap();
    let rx = bus.join(OpenOptions::default()).unwrap();
    let f = classic(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]);
    let t = exact_bits(&f).nanos(1_000_000, 5_000_000);
    tx.send(&f).unwrap();
    clock.advance(Duration::from_nanos(t - 1));
    assert!(rx.try_recv().unwrap().is_none());
    clock.advance(Duration::from_nanos(1));
    let r = rx.try_recv().unwrap().unwrap();
    assert_eq!((r.frame, r.timestamp.as_nanos()), (f, t));
}

#[test]
fn open_by_spec_shares_one_bus_between_handles() {
    let name = unique("spec");
    let spec = format!("vbus:{name}?bitrate=0");
    let a = sled_can::open(&spec, &OpenOptions::default()).unwrap();
    let b = sled_can::open(&format!("vbus:{name}"), &OpenOptions::default()).unwrap();
    a.send(&classic(0x42, &[4, 2])).unwrap();
    let got = recv_n(&b, 1, Duration::from_secs(1));
    assert_eq!(got[0].frame, classic(0x42, &[4, 2]));
    // Asking for another configuration of an existing bus is an error.
    let e = sled_can::open(
        &format!("vbus:{name}?bitrate=500k"),
        &OpenOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("exists with"), "{e}");
    assert!(VbusSpec::parse("vbus:bad name").is_err());
    drop((a, b));
    Vbus::remove(&name).unwrap();
}

// ---- several processes ----

fn child(test: &str, role: &str) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .args([test, "--exact", "--nocapture", "--test-threads=1"])
        .env("SLED_VBUS_CHILD", role)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap()
}

const SENDERS: usize = 3;
const PER_SENDER: usize = 300;

#[test]
fn total_order_across_processes() {
    if let Ok(role) = std::env::var("SLED_VBUS_CHILD") {
        let mut parts = role.split(',');
        let kind = parts.next().unwrap();
        let name = parts.next().unwrap();
        let m = sled_can::open(&format!("vbus:{name}"), &OpenOptions::default()).unwrap();
        if kind == "send" {
            let k: u16 = parts.next().unwrap().parse().unwrap();
            println!("READY");
            // Wait for the go file so every member has joined.
            let go = std::env::temp_dir().join(format!("{name}.go"));
            let give_up = Instant::now() + Duration::from_secs(20);
            while !go.exists() {
                assert!(Instant::now() < give_up, "no go from the parent");
                std::thread::sleep(Duration::from_millis(2));
            }
            for i in 0..PER_SENDER as u16 {
                let mut d = [0u8; 3];
                d[0] = k as u8;
                d[1..].copy_from_slice(&i.to_le_bytes());
                send_wait(&m, &classic(0x100 + k, &d));
            }
            m.flush(Duration::from_secs(5)).unwrap();
        } else {
            println!("READY");
            let got = recv_n(&m, SENDERS * PER_SENDER, Duration::from_secs(20));
            for r in got {
                let d = r.frame.data();
                println!(
                    "FRAME {} {} {}",
                    r.bus_seq.unwrap(),
                    d[0],
                    u16::from_le_bytes([d[1], d[2]])
                );
            }
        }
        return;
    }
    let name = unique("order");
    let bus = Vbus::open(&name, Some(BusConfig::default())).unwrap();
    let test = "total_order_across_processes";
    let mut procs = Vec::new();
    for r in 0..2 {
        procs.push((format!("recv{r}"), child(test, &format!("recv,{name}"))));
    }
    for k in 0..SENDERS {
        procs.push((format!("send{k}"), child(test, &format!("send,{name},{k}"))));
    }
    // Wait until every child has joined before the senders start.
    let mut readers = Vec::new();
    for (role, mut c) in procs {
        let mut out = BufReader::new(c.stdout.take().unwrap());
        let mut line = String::new();
        loop {
            line.clear();
            assert!(out.read_line(&mut line).unwrap() > 0, "{role} exited early");
            if line.contains("READY") {
                break;
            }
        }
        readers.push((role, c, out));
    }
    let go = std::env::temp_dir().join(format!("{name}.go"));
    std::fs::write(&go, b"go").unwrap();
    let mut sequences = Vec::new();
    for (role, mut c, mut out) in readers {
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut out, &mut rest).unwrap();
        assert!(c.wait().unwrap().success(), "{role} failed");
        if role.starts_with("recv") {
            let seq: Vec<(u64, u8, u16)> = rest
                .lines()
                .filter_map(|l| l.split_once("FRAME ").map(|(_, rest)| rest))
                .map(|l| {
                    let v: Vec<u64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
                    (v[0], v[1] as u8, v[2] as u16)
                })
                .collect();
            sequences.push(seq);
        }
    }
    let _ = std::fs::remove_file(&go);
    assert_eq!(sequences.len(), 2);
    let (a, b) = (&sequences[0], &sequences[1]);
    assert_eq!(a.len(), SENDERS * PER_SENDER, "receiver 0 got {}", a.len());
    assert_eq!(a, b, "the two receivers saw different orders");
    // One total order: bus sequence numbers strictly increase; each
    // sender's frames in the order it sent them, none missing.
    assert!(a.windows(2).all(|w| w[0].0 < w[1].0));
    for k in 0..SENDERS as u8 {
        let mine: Vec<u16> = a.iter().filter(|f| f.1 == k).map(|f| f.2).collect();
        assert_eq!(
            mine,
            (0..PER_SENDER as u16).collect::<Vec<_>>(),
            "sender {k}"
        );
    }
    // (With every queue kept full, arbitration serves the lowest
    // identifier first, so the senders come out largely in id order, as on
    // a real bus; the arbitration test above checks that rule exactly.)
    assert_eq!(bus.stats().frames as usize, SENDERS * PER_SENDER);
    drop(bus);
    Vbus::remove(&name).unwrap();
}

#[test]
fn a_member_killed_holding_the_lock_does_not_wedge_the_bus() {
    if let Ok(role) = std::env::var("SLED_VBUS_CHILD") {
        let name = role.strip_prefix("hold,").unwrap();
        let bus = Vbus::open(name, None).unwrap();
        let m = bus.join(OpenOptions::default()).unwrap();
        m.send(&classic(0x111, &[1])).unwrap();
        bus.debug_hold_lock_forever().unwrap();
        println!("LOCKED");
        std::thread::sleep(Duration::from_secs(20));
        return;
    }
    let name = unique("dead");
    let bus = Vbus::open(&name, Some(BusConfig::default())).unwrap();
    let rx = bus.join(OpenOptions::default()).unwrap();
    let mut c = child(
        "a_member_killed_holding_the_lock_does_not_wedge_the_bus",
        &format!("hold,{name}"),
    );
    let mut out = BufReader::new(c.stdout.take().unwrap());
    let mut line = String::new();
    while !line.contains("LOCKED") {
        line.clear();
        assert!(out.read_line(&mut line).unwrap() > 0, "child exited early");
    }
    assert_eq!(bus.stats().members, 2);
    c.kill().unwrap();
    c.wait().unwrap();
    // The bus goes on: the lock is recovered and the dead member released.
    let tx = bus.join(OpenOptions::default()).unwrap();
    tx.send(&classic(0x222, &[2])).unwrap();
    let got = recv_n(&rx, 2, Duration::from_secs(2));
    let ids: Vec<u32> = got.iter().map(|r| r.frame.id().raw()).collect();
    assert_eq!(ids, vec![0x111, 0x222]);
    let st = bus.stats();
    assert_eq!(st.lock_recoveries, 1, "{st:?}");
    assert_eq!(st.members, 2, "the dead member's slot was released: {st:?}");
    drop((rx, tx, bus));
    Vbus::remove(&name).unwrap();
}

#[test]
fn a_member_that_dies_with_frames_queued_is_cleaned_up() {
    if let Ok(role) = std::env::var("SLED_VBUS_CHILD") {
        let name = role.strip_prefix("flood,").unwrap();
        let m = sled_can::open(&format!("vbus:{name}"), &OpenOptions::default()).unwrap();
        // Fill the queue on a slow bus, then die without cleaning up.
        for i in 0..64u8 {
            m.send(&Frame::fd(sid(0x7FF), &[i; 64], true).unwrap())
                .unwrap();
        }
        println!("QUEUED");
        std::process::abort();
    }
    let name = unique("flood");
    let bus = Vbus::open(
        &name,
        Some(BusConfig {
            nominal_bps: 10_000,
            data_bps: 10_000,
            fd: true,
        }),
    )
    .unwrap();
    let rx = bus.join(OpenOptions::default()).unwrap();
    let c = child(
        "a_member_that_dies_with_frames_queued_is_cleaned_up",
        &format!("flood,{name}"),
    );
    let lines = child_lines_allow_abort(c, "QUEUED");
    assert!(lines);
    // Another member still gets through; the dead one's frames are dropped.
    let tx = bus.join(OpenOptions::default()).unwrap();
    std::thread::sleep(Duration::from_millis(250));
    tx.send(&classic(0x001, &[9])).unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut seen_urgent = false;
    while Instant::now() < deadline && !seen_urgent {
        if let Some(r) = rx.recv_timeout(Duration::from_millis(100)).unwrap() {
            seen_urgent = r.frame.id().raw() == 0x001;
        }
    }
    assert!(seen_urgent);
    assert!(bus.stats().dropped_from_queues > 0, "{:?}", bus.stats());
    drop((rx, tx, bus));
    Vbus::remove(&name).unwrap();
}

fn child_lines_allow_abort(c: Child, marker: &str) -> bool {
    let out = c.wait_with_output().unwrap();
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .any(|l| l.contains(marker))
}
