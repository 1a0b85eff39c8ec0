//! The control loop on this machine: period jitter (wake-up lateness
//! against the absolute deadline) p50/p99/max, overruns, and the latency
//! from a sled frame's arrival to the next setpoint sent, at 1 kHz and
//! 2 kHz, idle and with the lockstep simulator, the recorder and two
//! CPU-bound threads running alongside.
//!
//! The real threads of a shot: the control thread (`ctl::spawn`, SCHED_FIFO
//! 80 and mlockall where granted) and the receive thread (`rx::spawn`, FIFO
//! 70) on a private virtual bus, and a stand-in sled node (FIFO 60) that
//! sends `SLED_Motion` every millisecond and `SLED_Status` every 20 ms and
//! reports Firing once the host has fired. The controller flies a profile
//! as long as the run (zero acceleration: the setpoint law, the limits and
//! the watchdog all run each tick).
//!
//! *live* is *loaded* with the live view on (`sled-live`): the recorder's tap
//! feeding a Foxglove WebSocket server on loopback, and a client connected
//! and subscribed to every channel, reading everything.
//!
//! ```text
//! cargo bench -p sled-host --bench control_loop -- [SECONDS]   (default 60)
//! ```
#![allow(clippy::unwrap_used)]

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use sled_can::{OpenOptions, Transport};
use sled_config::builtin;
use sled_host::ctl::{self, Controller, CtlConfig, CtlIo, CtlRecord, SpawnOptions};
use sled_host::lockstep::{self, SimRecord, design_signals};
use sled_host::msg::{CtlCommand, Live};
use sled_host::plan::{Plan, PlanRequest, Source};
use sled_host::rt::{self, LoopSummary, RtRequest};
use sled_host::rx::{self, RxIo, RxRecord};
use sled_protocol::CanMessage;
use sled_protocol::msg::{SledMotion, SledState, SledStatus};
use sled_record::{Backpressure, RecordOptions, RecordSpec, Recorder, Signal, SignalKind, shot};

fn plan(bus: &str) -> Plan {
    let mut rig = builtin::mock_rig().unwrap();
    rig.can.interface = bus.to_string();
    Plan::build(PlanRequest {
        rig,
        rig_source: Source {
            name: "mock".into(),
            text: String::new(),
        },
        test: builtin::standard_test().unwrap(),
        test_source: Source {
            name: "standard".into(),
            text: String::new(),
        },
        seat: builtin::seat_preset("B").unwrap(),
        seat_source: None,
        rule: None,
        pulse: builtin::catalog().unwrap().resolve("fig17:3").unwrap(),
        learned: None,
        arm_window_s: None,
    })
    .unwrap()
}

fn fifo(priority: i32) {
    // SAFETY: plain data; 0 is the calling thread.
    unsafe {
        let p = libc::sched_param {
            sched_priority: priority,
        };
        let _ = libc::sched_setscheduler(0, libc::SCHED_FIFO, &p);
    }
}

struct Outcome {
    timing: LoopSummary,
    latency: LoopSummary,
    grant: String,
    sim_steps: u64,
    rows_lost: u64,
}

fn one(rate_hz: u32, seconds: f64, loaded: bool, with_live: bool) -> Outcome {
    let n = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let bus = format!("vbus:bench-ctl-{}-{n}", std::process::id());
    let plan = plan(&bus);
    let open = || -> Arc<dyn Transport> {
        Arc::from(sled_can::open(&bus, &OpenOptions::default()).unwrap())
    };
    let (rx_t, ctl_t, sled_t) = (open(), open(), open());
    let period_ns = 1_000_000_000 / u64::from(rate_hz);
    let ticks = (seconds * f64::from(rate_hz)) as usize + rate_hz as usize;
    let stop = Arc::new(AtomicBool::new(false));

    // The recorder (loaded runs only), with the groups a shot has.
    let dir = tempfile::tempdir().unwrap();
    let live_view = with_live.then(live_view);
    let mut rec = loaded.then(|| {
        Recorder::create(
            dir.path(),
            &RecordSpec::new("bench", rt::monotonic_ns()),
            RecordOptions {
                tap: live_view
                    .as_ref()
                    .map(|(s, _)| s.clone() as sled_record::SharedTap),
                ..RecordOptions::default()
            },
        )
        .unwrap()
    });
    let live = Arc::new(Live::new(plan.channels.channels.len()));
    let (rx_ctl_p, rx_ctl_c) = rtrb::RingBuffer::new(4096);
    let (cmd_p, cmd_c) = rtrb::RingBuffer::new(64);
    let (ev_p, mut ev_c) = rtrb::RingBuffer::new(1024);
    let (sim_p, sim_c) = rtrb::RingBuffer::new(1 << 13);
    let (_rx_cmd_tx, rx_cmd_rx) = mpsc::channel();
    let (rx_rep_tx, rx_rep_rx) = mpsc::channel();
    let rx_record = rec.as_mut().map(|r| RxRecord {
        bus: r.add_can_bus("bench").unwrap(),
        sled: r
            .add_group(
                SignalKind::Measured,
                shot::GROUP_SLED,
                &sled_host::runner::sled_signals(&plan.channels),
            )
            .unwrap(),
        producer: r
            .producer_with("can-rx", 1 << 18, Backpressure::Drop)
            .unwrap(),
    });
    let ctl_record = rec.as_mut().map(|r| CtlRecord {
        setpoint: r
            .add_group(
                SignalKind::Command,
                shot::GROUP_SETPOINT,
                &[
                    Signal::new(shot::SETPOINT_ACCEL, "g"),
                    Signal::new(shot::FEEDBACK_ACCEL, "g"),
                ],
            )
            .unwrap(),
        timing: r.add_loop_timing().unwrap(),
        producer: r.producer("control").unwrap(),
    });
    let sim_record = rec.as_mut().map(|r| {
        let design: Vec<Signal> = design_signals()
            .into_iter()
            .map(|(n, u)| Signal::new(n, u))
            .collect();
        SimRecord {
            group: r
                .add_group(SignalKind::SimLockstep, shot::GROUP_SIM_DESIGN, &design)
                .unwrap(),
            producer: r.producer("lockstep").unwrap(),
            t0_ns: 0,
        }
    });

    let rx_h = rx::spawn(
        plan.channels.clone(),
        RxIo {
            transport: rx_t,
            to_ctl: rx_ctl_p,
            to_sup: rx_rep_tx,
            commands: rx_cmd_rx,
            live: live.clone(),
            record: rx_record,
        },
        Some(70),
    )
    .unwrap();
    std::thread::spawn(move || while rx_rep_rx.recv().is_ok() {});

    // The simulator alongside (loaded runs): lockstep on the measured sled
    // acceleration for the whole run.
    let sim_h = loaded.then(|| {
        lockstep::spawn(
            plan.stream(),
            sim_c,
            sim_record,
            seconds + 5.0,
            live.clone(),
        )
        .unwrap()
    });
    let mut hogs = Vec::new();
    if loaded {
        for _ in 0..2 {
            let stop = stop.clone();
            hogs.push(std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    for i in 0..10_000u64 {
                        x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
                    }
                    std::hint::black_box(x);
                }
            }));
        }
    }

    // The control loop, flying a zero profile as long as the run.
    let mut cfg = CtlConfig::for_profile(period_ns, vec![0.0; ticks], 0, ticks, ticks);
    cfg.limits = plan.limits.clone();
    cfg.watch = vec![("sled".into(), 60_000_000)];
    let start_ns = (rt::monotonic_ns() / period_ns + 50) * period_ns;
    let mut cmd_p = cmd_p;
    let ctl_h = ctl::spawn(
        Controller::new(cfg),
        CtlIo {
            transport: ctl_t,
            rx: rx_ctl_c,
            commands: cmd_c,
            events: ev_p,
            sim: Some(sim_p),
            live: live.clone(),
            record: ctl_record,
        },
        SpawnOptions {
            rt: RtRequest::default(),
            start_ns,
        },
    )
    .unwrap();

    // The stand-in sled node.
    let fired = Arc::new(AtomicBool::new(false));
    let sled_h = {
        let stop = stop.clone();
        let fired = fired.clone();
        std::thread::spawn(move || {
            fifo(60);
            let t0 = Instant::now();
            let (mut seq, mut k) = (0u16, 0u64);
            loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                k += 1;
                let at = t0 + Duration::from_micros(1000 * k);
                if let Some(d) = at.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
                while let Ok(Some(r)) = sled_t.try_recv() {
                    if let Ok(sled_protocol::Message::HostFire(_)) =
                        sled_protocol::Message::decode(&r.frame)
                    {
                        fired.store(true, Ordering::Relaxed);
                    }
                }
                let us = t0.elapsed().as_micros() as u32;
                let m = SledMotion {
                    seq,
                    node_time_us: us,
                    accel_mps2: 0.0,
                    velocity_mps: 0.0,
                    position_m: 0.0,
                    valve_pos_pct: 0.0,
                };
                seq = seq.wrapping_add(1);
                let _ = sled_t.send(&m.to_frame().unwrap());
                if k % 20 == 0 {
                    let st = SledStatus {
                        state: if fired.load(Ordering::Relaxed) {
                            SledState::Firing
                        } else {
                            SledState::Armed
                        },
                        ilk_estop: true,
                        ilk_door: true,
                        ilk_hydraulic: true,
                        ilk_brake: true,
                        ilk_home: true,
                        ilk_track_clear: true,
                        profile_loaded: true,
                        arm_session: 1,
                        ..Default::default()
                    };
                    let _ = sled_t.send(&st.to_frame().unwrap());
                }
            }
        })
    };

    std::thread::sleep(Duration::from_millis(200));
    let _ = cmd_p.push(CtlCommand::Fire {
        fire: sled_protocol::msg::HostFire::signed(&sled_protocol::secoc::RigKey::TEST, 1, 1, 1)
            .expect("a fire frame"),
        at_ns: rt::monotonic_ns() + 20_000_000,
    });
    let until = Instant::now() + Duration::from_secs_f64(seconds);
    let mut aborted = None;
    while Instant::now() < until {
        while let Ok(e) = ev_c.pop() {
            if let sled_host::msg::CtlEvent::Aborted { why, .. } = e {
                aborted.get_or_insert(format!("{why:?}"));
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let report = ctl_h.stop().unwrap();
    stop.store(true, Ordering::Relaxed);
    let _ = sled_h.join();
    let _ = rx_h.stop();
    let sim_steps = sim_h.map_or(0, |h| h.stop().unwrap().steps);
    for h in hogs {
        let _ = h.join();
    }
    let rows_lost = rec
        .as_ref()
        .map_or(0, |_| live.lost_elsewhere.load(Ordering::Relaxed));
    if let Some(r) = rec.take() {
        let _ = r.finish(sled_record::Outcome::Completed);
    }
    if let Some((server, client)) = live_view {
        let st = server.stats();
        drop(server);
        let got = client.join().unwrap();
        eprintln!(
            "  (live view: {} messages offered, {} dropped, {got} received by the client)",
            st.messages, st.dropped
        );
    }
    let _ = sled_can::vbus::Vbus::remove(bus.trim_start_matches("vbus:"));
    if let Some(a) = aborted {
        eprintln!("  (the controller aborted during the run: {a})");
    }
    Outcome {
        timing: report.timing,
        latency: report.latency,
        grant: report.grant.to_string(),
        sim_steps,
        rows_lost,
    }
}

/// The baseline: the same timer on a thread with the same scheduling, and
/// nothing else — the OS's own wake-up jitter on this machine.
fn bare_timer(rate_hz: u32, seconds: f64) -> LoopSummary {
    let period = 1_000_000_000 / u64::from(rate_hz);
    std::thread::spawn(move || {
        let _ = rt::apply(&RtRequest::default());
        let start = (rt::monotonic_ns() / period + 10) * period;
        let mut timer = rt::Periodic::starting_at(period, start);
        let mut stats = rt::LoopStats::new();
        let n = (seconds * f64::from(rate_hz)) as u64;
        for _ in 0..n {
            let w = timer.wait();
            stats.record(&w, rt::monotonic_ns(), period);
        }
        stats.summary()
    })
    .join()
    .unwrap()
}

/// The live view with one client subscribed to every channel as it is advertised and
/// reading everything (it ends when the server stops); the client counts the messages.
fn live_view() -> (Arc<sled_live::LiveServer>, std::thread::JoinHandle<u64>) {
    use tungstenite::client::IntoClientRequest;
    let server = sled_live::LiveServer::start(
        std::net::SocketAddr::from(([127, 0, 0, 1], 0)),
        sled_live::LiveOptions::default(),
    )
    .unwrap();
    let addr = server.local_addr();
    let client = std::thread::spawn(move || {
        let mut req = format!("ws://{addr}").into_client_request().unwrap();
        req.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            tungstenite::http::HeaderValue::from_static("foxglove.websocket.v1"),
        );
        let stream = std::net::TcpStream::connect(addr).unwrap();
        let (mut ws, _) = tungstenite::client(req, stream).unwrap();
        let mut n = 0u64;
        while let Ok(m) = ws.read() {
            match m {
                tungstenite::Message::Text(t) => {
                    let v: serde_json::Value = serde_json::from_str(t.as_str()).unwrap();
                    if v["op"] == "advertise" {
                        let subs: Vec<serde_json::Value> = v["channels"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|c| serde_json::json!({"id": c["id"], "channelId": c["id"]}))
                            .collect();
                        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                        ws.send(tungstenite::Message::text(msg.to_string()))
                            .unwrap();
                    }
                }
                tungstenite::Message::Binary(_) => n += 1,
                _ => {}
            }
        }
        n
    });
    (server, client)
}

fn main() {
    let seconds: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(60.0);
    println!(
        "control loop, {seconds} s per row (cargo bench -p sled-host --bench control_loop -- {seconds})"
    );
    println!(
        "{:>6} {:>7} | {:>9} {:>9} {:>9} {:>9} {:>8} {:>7} {:>6} | {:>9} {:>9} {:>9} | {:>9}",
        "rate",
        "load",
        "ticks",
        "late p50",
        "late p99",
        "late max",
        "overruns",
        "missed",
        "streak",
        "lat p50",
        "lat p99",
        "lat max",
        "sim steps"
    );
    let mut grant = String::new();
    for rate in [1000u32, 2000] {
        let t = bare_timer(rate, seconds);
        println!(
            "{:>4}Hz {:>7} | {:>9} {:>7.1}µs {:>7.1}µs {:>7.1}µs {:>8} {:>7} {:>6} |",
            rate,
            "timer",
            t.ticks,
            t.lateness_p50_us,
            t.lateness_p99_us,
            t.lateness_max_us,
            t.overruns,
            t.missed,
            t.worst_overrun_streak
        );
        for (loaded, with_live) in [(false, false), (true, false), (true, true)] {
            let o = one(rate, seconds, loaded, with_live);
            let t = &o.timing;
            let l = &o.latency;
            println!(
                "{:>4}Hz {:>7} | {:>9} {:>7.1}µs {:>7.1}µs {:>7.1}µs {:>8} {:>7} {:>6} | {:>7.1}µs {:>7.1}µs {:>7.1}µs | {:>9}{}",
                rate,
                match (loaded, with_live) {
                    (_, true) => "live",
                    (true, false) => "loaded",
                    (false, false) => "idle",
                },
                t.ticks,
                t.lateness_p50_us,
                t.lateness_p99_us,
                t.lateness_max_us,
                t.overruns,
                t.missed,
                t.worst_overrun_streak,
                l.lateness_p50_us,
                l.lateness_p99_us,
                l.lateness_max_us,
                o.sim_steps,
                if o.rows_lost > 0 {
                    format!("  ({} rows lost)", o.rows_lost)
                } else {
                    String::new()
                }
            );
            grant = o.grant;
        }
    }
    println!("real time: {grant}");
    println!(
        "loaded = lockstep simulator + MCAP recorder (CAN, sled, setpoints, loop timing, simulation) + 2 CPU-bound threads"
    );
    println!(
        "live = loaded + the live view (the recorder's tap to a Foxglove WebSocket server) with one client subscribed to every channel"
    );
}
