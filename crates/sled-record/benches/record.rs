//! Sustained recording: how fast the writer thread goes, and whether it keeps up in real time.
//!
//! `cargo bench -p sled-record --bench record` (release build). Three parts:
//!
//! 1. raw CAN frames alone, unpaced, with zstd (the target: ≥ 200 000 frames/s), against lz4
//!    and no compression in the same process;
//! 2. the example rig's mix, unpaced (producers wait for room, so nothing is lost and the
//!    writer is the bottleneck): messages, frames and bytes per second, and the writer
//!    thread's CPU seconds per second of rig data;
//! 3. the mix paced in real time at 1× and 10× the example rig's rates with drop-on-full
//!    queues, as the host runs: worst queue fill, losses, writer CPU load.
//!
//! Example rig per millisecond (1×): 4 CAN frames (sled kinematics, setpoint sent, 2 FD
//! sample-block frames), 10 rows of 10 DAQ channels (10 channels × 10 kHz), a setpoint row,
//! a kinematics row, a loop-timing row, a lockstep simulator row. Part 2 also runs the DAQ
//! channels one topic per channel (one message per sample) to show what grouping buys.
//! 4. a crash DAQ paced in real time (issue 14, goal 4): 256 channels at 20 kHz (5.12 M
//!    samples/s) in 16 groups of 16, one row per group per sample time, with the raw CAN FD
//!    frames that carry them (16 buses, one per group; each 64-byte frame two sample times of
//!    16 channels of 16-bit counts): 320 000 rows and 160 000 frames a second, pushed in 1 ms
//!    batches from one producer thread, as a receive thread would: writer CPU share, losses,
//!    worst queue fill.
//!
//! Part 4 runs the DAQ in JSON (the encoding before 2026-12-20) and in protobuf blocks (now
//! the default) in the same process, and counts what is in each file afterwards.
//!
//! Set `SLED_BENCH_SECONDS` to change the length of each paced run (default 3 s),
//! `SLED_BENCH_ONLY=daq` to run part 4 alone, and `SLED_BENCH_DAQ_QUEUE` to give part 4's
//! paced receive queue more items than the host's 65 536.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::thread;
use std::time::{Duration, Instant};

use sled_record::*;

const MS: u64 = 1_000_000;
const ORIGIN_NS: u64 = 1_800_000_000_000_000_000;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn noise(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// CPU seconds the named thread of this process has used (from /proc, ns resolution).
fn thread_cpu_s(name: &str) -> Option<f64> {
    // A new thread names itself once it runs: wait for it briefly.
    for _ in 0..200 {
        if let Some(cpu) = thread_cpu_once(name) {
            return Some(cpu);
        }
        thread::sleep(Duration::from_millis(1));
    }
    None
}

fn thread_cpu_once(name: &str) -> Option<f64> {
    // Thread names are cut to 15 bytes in /proc.
    let name = &name[..name.len().min(15)];
    for task in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        let dir = task.path();
        let Ok(comm) = std::fs::read_to_string(dir.join("comm")) else {
            continue;
        };
        if comm.trim() != name {
            continue;
        }
        // schedstat: ns on the CPU, ns waiting, timeslices.
        let stat = std::fs::read_to_string(dir.join("schedstat")).ok()?;
        let ns: f64 = stat.split_whitespace().next()?.parse().ok()?;
        return Some(ns / 1e9);
    }
    None
}

fn options(compression: Compression) -> RecordOptions {
    RecordOptions {
        compression,
        // Measure the writer, not this VM's disk: the sync thread is a separate helper anyway.
        sync_chunks: false,
        ..RecordOptions::default()
    }
}

fn spec(id: &str) -> RecordSpec {
    RecordSpec {
        test_id: id.into(),
        rig: "bench".into(),
        pulse: "fig17:3".into(),
        seat: "B".into(),
        software: "bench".into(),
        started_unix_ns: 0,
        time_origin_ns: ORIGIN_NS,
    }
}

fn fd_frame(rng: &mut Rng, id: u32, t: u64) -> CanFrame {
    // 32 little-endian 16-bit ADC samples: a slow signal plus noise (hard to compress).
    let mut data = [0u8; 64];
    for (k, pair) in data.chunks_mut(2).enumerate() {
        let v =
            (2000.0 * ((t / 100_000 + k as u64) as f64 * 1e-3).sin() + 40.0 * rng.noise()) as i16;
        pair.copy_from_slice(&v.to_le_bytes());
    }
    CanFrame::new(id, FrameFlags::FD | FrameFlags::BRS, &data, t)
}

struct RawResult {
    frames_per_s: f64,
    file_bytes_per_s: f64,
    bytes_per_frame: f64,
}

fn raw_frames(dir: &Path, compression: Compression, frames: u64) -> RawResult {
    let id = format!("raw-{compression:?}").replace([' ', '{', '}', ':'], "");
    let mut rec = Recorder::create(dir, &spec(&id), options(compression)).unwrap();
    let bus = rec.add_can_bus("can0").unwrap();
    let mut p = rec
        .producer_with("can-rx", 1 << 16, Backpressure::Wait)
        .unwrap();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let batch: Vec<CanFrame> = (0..4096)
        .map(|k| {
            let t = ORIGIN_NS + k * 250_000;
            if k % 2 == 0 {
                fd_frame(&mut rng, 0x300 + (k % 4) as u32, t)
            } else {
                CanFrame::new(
                    0x100 + (k % 3) as u32,
                    FrameFlags::empty(),
                    &k.to_le_bytes(),
                    t,
                )
            }
        })
        .collect();
    let start = Instant::now();
    for k in 0..frames {
        let mut f = batch[(k % 4096) as usize];
        f.bus_time_ns = ORIGIN_NS + k * 250_000;
        p.push_frame(bus, f.bus_time_ns, &f).unwrap();
    }
    rec.flush().unwrap();
    let secs = start.elapsed().as_secs_f64();
    let done = rec.finish(Outcome::Completed).unwrap();
    let _ = std::fs::remove_file(&done.path);
    RawResult {
        frames_per_s: frames as f64 / secs,
        file_bytes_per_s: done.bytes as f64 / secs,
        bytes_per_frame: done.bytes as f64 / frames as f64,
    }
}

struct Handles {
    bus: CanBus,
    daq: Vec<SignalGroup>,
    kin: SignalGroup,
    sp: SignalGroup,
    timing: SignalGroup,
    sim: SignalGroup,
}

fn register(rec: &mut Recorder, daq_per_channel: bool) -> Handles {
    let bus = rec.add_can_bus("can0").unwrap();
    let chans: Vec<Signal> = (0..10)
        .map(|k| Signal::new(format!("lc{k}"), if k < 6 { "lbf" } else { "g" }))
        .collect();
    let daq = if daq_per_channel {
        chans
            .into_iter()
            .map(|s| rec.add_signal(SignalKind::Measured, s).unwrap())
            .collect()
    } else {
        vec![rec.add_group(SignalKind::Measured, "daq", &chans).unwrap()]
    };
    let kin = rec
        .add_group(
            SignalKind::Measured,
            "sled",
            &[
                Signal::new("sled_accel", "m/s^2"),
                Signal::new("sled_velocity", "m/s"),
                Signal::new("sled_position", "m"),
            ],
        )
        .unwrap();
    let sp = rec
        .add_group(
            SignalKind::Command,
            "setpoint",
            &[
                Signal::new("accel_cmd", "m/s^2"),
                Signal::new("accel_ff", "m/s^2"),
                Signal::new("accel_fb", "m/s^2"),
                Signal::new("valve_cmd", "1"),
            ],
        )
        .unwrap();
    let timing = rec.add_loop_timing().unwrap();
    let sim_fields: Vec<Signal> = (0..8)
        .map(|k| Signal::new(format!("out{k}"), "lbf"))
        .collect();
    let sim = rec
        .add_group(SignalKind::SimLockstep, "loads", &sim_fields)
        .unwrap();
    Handles {
        bus,
        daq,
        kin,
        sp,
        timing,
        sim,
    }
}

/// One millisecond of the example rig at `rate`× (each item `rate` times), pushed through the
/// three producers. Returns (frames, messages) pushed.
fn tick(
    h: &Handles,
    ms: u64,
    rate: u64,
    rng: &mut Rng,
    can: &mut Producer,
    control: &mut Producer,
    sim: &mut Producer,
) -> (u64, u64) {
    let mut frames = 0;
    let mut msgs = 0;
    for r in 0..rate {
        let t = ORIGIN_NS + ms * MS + r * (MS / rate);
        let a = 196.0 * (t as f64 * 1e-9).sin() + rng.noise();
        let kin_frame = CanFrame::new(
            0x101,
            FrameFlags::empty(),
            &((a * 1000.0) as i64).to_le_bytes(),
            t,
        );
        let sp_frame = CanFrame::new(
            0x100,
            FrameFlags::TX,
            &((a * 990.0) as i64).to_le_bytes(),
            t + 1000,
        );
        let _ = can.push_frame(h.bus, t, &kin_frame);
        let _ = can.push_frame(h.bus, t + 1000, &sp_frame);
        let _ = can.push_frame(h.bus, t + 2000, &fd_frame(rng, 0x300, t));
        let _ = can.push_frame(h.bus, t + 3000, &fd_frame(rng, 0x301, t));
        frames += 4;
        msgs += 4;
        // 10 samples per channel per ms at 10 kHz.
        for s in 0..10u64 {
            let ts = t + s * (MS / rate / 10);
            let mut row = [0.0; 10];
            for (k, v) in row.iter_mut().enumerate() {
                *v = 1000.0 * k as f64 + 500.0 * (ts as f64 * 3e-9).sin() + 5.0 * rng.noise();
            }
            if h.daq.len() == 1 {
                let _ = can.push_row(h.daq[0], ts, &row);
                msgs += 1;
            } else {
                for (g, v) in h.daq.iter().zip(row) {
                    let _ = can.push_sample(*g, ts, v);
                }
                msgs += 10;
            }
        }
        let _ = control.push_row(h.kin, t, &[a, a * 0.3, a * 0.01]);
        let _ = control.push_row(h.sp, t, &[a, a * 0.9, a * 0.1, a / 250.0]);
        let _ = control.push_timing(
            h.timing,
            t,
            &LoopTiming {
                period_s: 1e-3 + 1e-6 * rng.noise(),
                jitter_s: 2e-5 * rng.noise(),
                compute_s: 4e-5,
                overruns: 0,
            },
        );
        let out: Vec<f64> = (0..8).map(|k| 100.0 * k as f64 + a * rng.noise()).collect();
        let _ = sim.push_row(h.sim, t, &out);
        msgs += 4;
    }
    (frames, msgs)
}

struct MixResult {
    msgs_per_s: f64,
    frames_per_s: f64,
    file_bytes_per_s: f64,
    writer_cpu_per_data_s: Option<f64>,
    bytes_per_data_s: f64,
}

/// `data_ms` ms of rig data at `rate`×, unpaced: producers wait for room.
fn mix_unpaced(dir: &Path, id: &str, rate: u64, data_ms: u64, per_channel: bool) -> MixResult {
    let mut rec =
        Recorder::create(dir, &spec(id), options(Compression::Zstd { level: 1 })).unwrap();
    let h = register(&mut rec, per_channel);
    let mut can = rec
        .producer_with("can-rx", 1 << 16, Backpressure::Wait)
        .unwrap();
    let mut control = rec
        .producer_with("control", 1 << 16, Backpressure::Wait)
        .unwrap();
    let mut sim = rec
        .producer_with("sim", 1 << 16, Backpressure::Wait)
        .unwrap();
    let mut rng = Rng(42);
    let cpu0 = thread_cpu_s(&format!("rec-{id}"));
    let start = Instant::now();
    let (mut frames, mut msgs) = (0, 0);
    for ms in 0..data_ms {
        let (f, m) = tick(&h, ms, rate, &mut rng, &mut can, &mut control, &mut sim);
        frames += f;
        msgs += m;
    }
    rec.flush().unwrap();
    let secs = start.elapsed().as_secs_f64();
    let cpu = thread_cpu_s(&format!("rec-{id}"))
        .zip(cpu0)
        .map(|(b, a)| b - a);
    let done = rec.finish(Outcome::Completed).unwrap();
    assert_eq!(done.lost_messages, 0);
    let _ = std::fs::remove_file(&done.path);
    let data_s = data_ms as f64 / 1000.0;
    MixResult {
        msgs_per_s: msgs as f64 / secs,
        frames_per_s: frames as f64 / secs,
        file_bytes_per_s: done.bytes as f64 / secs,
        writer_cpu_per_data_s: cpu.map(|c| c / data_s),
        bytes_per_data_s: done.bytes as f64 / data_s,
    }
}

/// `seconds` of real time at `rate`×, paced by absolute 1 ms deadlines, drop-on-full queues.
fn mix_paced(dir: &Path, id: &str, rate: u64, seconds: f64) {
    let mut rec =
        Recorder::create(dir, &spec(id), options(Compression::Zstd { level: 1 })).unwrap();
    let h = register(&mut rec, false);
    let mut can = rec.producer("can-rx").unwrap();
    let mut control = rec.producer("control").unwrap();
    let mut sim = rec.producer("sim").unwrap();
    let mut rng = Rng(7);
    let ticks = (seconds * 1000.0) as u64;
    let cpu0 = thread_cpu_s(&format!("rec-{id}"));
    let start = Instant::now();
    let (mut frames, mut msgs) = (0, 0);
    let mut late_ticks = 0;
    for ms in 0..ticks {
        let deadline = start + Duration::from_millis(ms);
        let now = Instant::now();
        if deadline > now {
            thread::sleep(deadline - now);
        } else if now - deadline > Duration::from_millis(2) {
            late_ticks += 1;
        }
        let (f, m) = tick(&h, ms, rate, &mut rng, &mut can, &mut control, &mut sim);
        frames += f;
        msgs += m;
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = thread_cpu_s(&format!("rec-{id}"))
        .zip(cpu0)
        .map(|(b, a)| b - a);
    let done = rec.finish(Outcome::Completed).unwrap();
    let _ = std::fs::remove_file(&done.path);
    let fills: Vec<String> = done
        .queues
        .iter()
        .map(|q| format!("{} {}/{}", q.name, q.worst_fill, q.capacity))
        .collect();
    println!(
        "  paced {rate:>2}x for {seconds:.1} s: {:>8.0} frames/s, {:>8.0} messages/s, {:>6.2} MB/s to disk, writer CPU {}, lost {}, worst queue fill: {} (producer ticks > 2 ms late: {late_ticks})",
        frames as f64 / wall,
        msgs as f64 / wall,
        done.bytes as f64 / wall / 1e6,
        cpu.map_or("n/a".into(), |c| format!("{:.1} %", 100.0 * c / wall)),
        done.lost_messages,
        fills.join(", ")
    );
}

/// The crash DAQ of part 4.
const DAQ_CHANNELS: usize = 256;
const DAQ_RATE_HZ: u64 = 20_000;
const DAQ_GROUP: usize = MAX_GROUP_WIDTH;
const DAQ_GROUPS: usize = DAQ_CHANNELS / DAQ_GROUP;

/// `seconds` of a 256-channel, 20 kHz crash DAQ in real time: every millisecond, 20 sample
/// times of 16 group rows and 10 frames on each of the 16 buses, pushed by one producer
/// (drop on full, as the host's receive thread), paced by absolute 1 ms deadlines.
fn crash_daq_run(
    dir: &Path,
    id: &str,
    encoding: Encoding,
    compression: Compression,
    seconds: f64,
    paced: bool,
) {
    let mut rec = Recorder::create(
        dir,
        &spec(id),
        RecordOptions {
            encoding,
            ..options(compression)
        },
    )
    .unwrap();
    let mut groups = Vec::new();
    let mut buses = Vec::new();
    for g in 0..DAQ_GROUPS {
        let signals: Vec<Signal> = (0..DAQ_GROUP)
            .map(|k| {
                let (name, unit) = match (g * DAQ_GROUP + k) % 4 {
                    0 => ("accel", "g"),
                    1 => ("force", "N"),
                    2 => ("moment", "N*m"),
                    _ => ("disp", "mm"),
                };
                Signal::new(format!("{name}_{:03}", g * DAQ_GROUP + k), unit)
            })
            .collect();
        groups.push(
            rec.add_group(SignalKind::Measured, &format!("daq{g:02}"), &signals)
                .unwrap(),
        );
        buses.push(rec.add_can_bus(&format!("daq{g:02}")).unwrap());
    }
    // Unpaced, the producer waits for room: nothing is lost, the writer is the bottleneck, and
    // its CPU per second of data is the share of a core it needs in real time, whatever the
    // machine's load; paced, as the host runs, drop on full.
    let mut rx = if paced {
        // SLED_BENCH_DAQ_QUEUE: the receive queue's items (default 65 536, the host's).
        let capacity = std::env::var("SLED_BENCH_DAQ_QUEUE")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1 << 16);
        rec.producer_with("can-rx", capacity, Backpressure::Drop)
            .unwrap()
    } else {
        rec.producer_with("can-rx", 1 << 16, Backpressure::Wait)
            .unwrap()
    };
    let mut rng = Rng(0x5eed);
    let samples_per_ms = DAQ_RATE_HZ / 1000;
    let dt_ns = 1_000_000_000 / DAQ_RATE_HZ;
    // Engineering units per ADC count, per channel (as a DAQ's calibration would give).
    let scale: Vec<f64> = (0..DAQ_CHANNELS)
        .map(|c| 0.001 + 0.000_37 * c as f64)
        .collect();
    let ticks = (seconds * 1000.0) as u64;
    let cpu0 = thread_cpu_s(&format!("rec-{id}"));
    let start = Instant::now();
    let (mut frames, mut rows) = (0u64, 0u64);
    let mut late_ticks = 0;
    let mut counts = [[0i16; DAQ_GROUP]; DAQ_GROUPS];
    let mut frame_data = [[0u8; 64]; DAQ_GROUPS];
    for ms in 0..ticks {
        let deadline = start + Duration::from_millis(ms);
        let now = Instant::now();
        if paced {
            if deadline > now {
                thread::sleep(deadline - now);
            } else if now - deadline > Duration::from_millis(2) {
                late_ticks += 1;
            }
        }
        for s in 0..samples_per_ms {
            let n = ms * samples_per_ms + s;
            let t = ORIGIN_NS + n * dt_ns;
            let phase = n as f64 / DAQ_RATE_HZ as f64;
            for (g, group) in groups.iter().enumerate() {
                let mut row = [0.0; DAQ_GROUP];
                for (k, v) in row.iter_mut().enumerate() {
                    let c = g * DAQ_GROUP + k;
                    let count = (8000.0 * (phase * (3.0 + c as f64 * 0.1)).sin()
                        + 30.0 * rng.noise()) as i16;
                    counts[g][k] = count;
                    *v = f64::from(count) * scale[c];
                }
                // The frame carrying two sample times goes out once the second is in it.
                let half = (n % 2) as usize * 32;
                for (k, c) in counts[g].iter().enumerate() {
                    frame_data[g][half + 2 * k..half + 2 * k + 2].copy_from_slice(&c.to_le_bytes());
                }
                if n % 2 == 1 {
                    let f = CanFrame::new(
                        0x400 + g as u32,
                        FrameFlags::FD | FrameFlags::BRS,
                        &frame_data[g],
                        t + 5_000,
                    );
                    let _ = rx.push_frame(buses[g], t + 5_000, &f);
                    frames += 1;
                }
                let _ = rx.push_row(*group, t, &row);
                rows += 1;
            }
        }
    }
    if !paced {
        rec.flush().unwrap();
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = thread_cpu_s(&format!("rec-{id}"))
        .zip(cpu0)
        .map(|(b, a)| b - a);
    let done = rec.finish(Outcome::Completed).unwrap();
    // Count what is in the file: every sample of every channel, every frame.
    let r = Record::open(&done.path).unwrap();
    let samples_in_file: u64 = r.signals().iter().map(|s| s.messages).sum();
    let frames_in_file: u64 = r
        .topics()
        .iter()
        .filter(|t| t.kind == "can")
        .map(|t| t.messages)
        .sum();
    let messages_in_file = r.integrity().messages;
    drop(r);
    let _ = std::fs::remove_file(&done.path);
    let in_file = format!(
        "in the file {samples_in_file} of {} samples and {frames_in_file} of {frames} frames ({messages_in_file} messages)",
        rows * DAQ_GROUP as u64
    );
    let data_s = ticks as f64 / 1000.0;
    if !paced {
        println!(
            "  unpaced, {encoding:?}, {compression:?}: {:.1} s of DAQ data in {wall:.2} s; writer CPU {} per s of data, {:.1} MB per s of data, lost {}; {in_file}",
            data_s,
            cpu.map_or("n/a".into(), |c| format!(
                "{:.3} s ({:.0} % of a core)",
                c / data_s,
                100.0 * c / data_s
            )),
            done.bytes as f64 / data_s / 1e6,
            done.lost_messages,
        );
        return;
    }
    let fill = done
        .queues
        .iter()
        .map(|q| format!("{}/{}", q.worst_fill, q.capacity))
        .collect::<Vec<_>>()
        .join(", ");
    println!(
        "  paced, {encoding:?}, {compression:?}: {:>8.0} samples/s, {:>7.0} rows/s, {:>7.0} frames/s, {:>6.1} MB/s to disk, writer CPU {}, lost {} of {}, worst queue fill {fill} (producer ticks > 2 ms late: {late_ticks}); {in_file}",
        rows as f64 * DAQ_GROUP as f64 / wall,
        rows as f64 / wall,
        frames as f64 / wall,
        done.bytes as f64 / wall / 1e6,
        cpu.map_or("n/a".into(), |c| format!(
            "{:.1} % of a core",
            100.0 * c / wall
        )),
        done.lost_messages,
        rows + frames,
    );
}

fn main() {
    // cargo bench passes --bench; nothing to parse.
    let dir = tempfile::tempdir().unwrap();
    let seconds: f64 = std::env::var("SLED_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    println!(
        "sled-record sustained recording ({} CPUs; writer compresses on its own thread)",
        thread::available_parallelism().map_or(0, |n| n.get())
    );

    if std::env::var("SLED_BENCH_ONLY").is_ok_and(|v| v == "daq") {
        crash_daq(dir.path(), seconds);
        return;
    }
    println!("1. raw CAN frames (half FD 64-byte sample blocks, half classic 8-byte), unpaced:");
    let n = 1_000_000;
    // Warm up (page cache, allocator, CPU clock) before the baseline.
    let _ = raw_frames(dir.path(), Compression::Zstd { level: 1 }, n / 4);
    let zstd = raw_frames(dir.path(), Compression::Zstd { level: 1 }, n);
    for (name, r) in [
        ("zstd-1", &zstd),
        (
            "zstd-3",
            &raw_frames(dir.path(), Compression::Zstd { level: 3 }, n),
        ),
        ("lz4", &raw_frames(dir.path(), Compression::Lz4, n)),
        ("none", &raw_frames(dir.path(), Compression::None, n)),
    ] {
        println!(
            "  {name:>6}: {:>9.0} frames/s ({:.2}x zstd-1), {:>6.1} MB/s to disk, {:>5.1} bytes/frame on disk",
            r.frames_per_s,
            r.frames_per_s / zstd.frames_per_s,
            r.file_bytes_per_s / 1e6,
            r.bytes_per_frame
        );
    }

    println!(
        "2. example rig mix, unpaced, zstd-1 (writer-bound; CPU = writer thread CPU s per s of rig data):"
    );
    for (label, rate, ms, per_channel) in [
        ("1x, DAQ grouped     ", 1, 4000, false),
        ("10x, DAQ grouped    ", 10, 1000, false),
        ("1x, DAQ per channel ", 1, 2000, true),
        ("10x, DAQ per channel", 10, 300, true),
    ] {
        let id = format!("m{rate}{}", if per_channel { "c" } else { "g" });
        let r = mix_unpaced(dir.path(), &id, rate, ms, per_channel);
        println!(
            "  {label}: {:>9.0} messages/s, {:>8.0} frames/s, {:>6.1} MB/s to disk; per s of rig data: {:>5.2} MB, writer CPU {}",
            r.msgs_per_s,
            r.frames_per_s,
            r.file_bytes_per_s / 1e6,
            r.bytes_per_data_s / 1e6,
            r.writer_cpu_per_data_s.map_or("n/a".into(), |c| format!(
                "{c:.3} s ({:.1} % of a core)",
                c * 100.0
            ))
        );
    }

    println!("3. example rig mix paced in real time, drop-on-full queues of 65536 items:");
    mix_paced(dir.path(), "p1", 1, seconds);
    mix_paced(dir.path(), "p10", 10, seconds);
    crash_daq(dir.path(), seconds);
}

fn crash_daq(dir: &Path, seconds: f64) {
    println!(
        "4. crash DAQ paced in real time: {DAQ_CHANNELS} channels at {} kHz in {DAQ_GROUPS} groups, with their CAN FD frames, {seconds:.1} s:",
        DAQ_RATE_HZ / 1000
    );
    // Before (JSON, the encoding of records until 2026-12-20) and after (protobuf blocks), in
    // the same process.
    for (label, encoding, compression) in [
        ("json-zstd1", Encoding::Json, Compression::Zstd { level: 1 }),
        (
            "pb-zstd1",
            Encoding::Protobuf,
            Compression::Zstd { level: 1 },
        ),
        ("pb-lz4", Encoding::Protobuf, Compression::Lz4),
        ("pb-none", Encoding::Protobuf, Compression::None),
    ] {
        crash_daq_run(
            dir,
            &format!("daq-u-{label}"),
            encoding,
            compression,
            1.0,
            false,
        );
    }
    crash_daq_run(
        dir,
        "daq-p-pb-zstd1",
        Encoding::Protobuf,
        Compression::Zstd { level: 1 },
        seconds,
        true,
    );
}
