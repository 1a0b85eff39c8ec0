//! A small stand-in rig for the runner's own tests: a sled node and the two
//! DAQ nodes on a virtual bus, in threads of the test process, speaking the
//! protocol with the same pure engines the mock rig uses
//! (`ProfileReceiver`, `ArmGuard`). The plant is a first-order lag of the
//! setpoint; the loads are simple functions of the sled acceleration with
//! noise. The real mock rig (`sledctl mock-rig`, crate `sled-mock`) is what
//! the end-to-end tests in `tests/` run against.
#![allow(clippy::unwrap_used, dead_code)]

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use sled_can::Transport;
use sled_protocol::arming::{ArmChecks, ArmGuard, Entropy, FireChecks};
use sled_protocol::secoc::RigKey;

/// The fake sled node's challenges: the OS random source.
struct OsEntropy;
impl Entropy for OsEntropy {
    fn draw(&mut self) -> Option<u64> {
        let mut b = [0u8; 8];
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut b))
            .ok()?;
        Some(u64::from_le_bytes(b))
    }
}
use sled_protocol::msg::*;
use sled_protocol::profile::ProfileReceiver;
use sled_protocol::{CanMessage, Message};

/// Faults the fake rig can be told to show.
#[derive(Debug, Clone, Copy, Default)]
pub struct Faults {
    pub door_open: bool,
    /// The seat DAQ goes silent this long after fire.
    pub seat_daq_silent_after_fire_s: Option<f64>,
    /// Belt load (seat input 3) reads a constant.
    pub stuck_belt: bool,
    /// The sled's lag behind its demand, s (default 4 ms).
    pub lag_s: Option<f64>,
    /// Thrust efficiency: the fraction of a positive demand the sled reaches.
    pub efficiency: Option<f64>,
}

/// A running fake rig; dropping it stops its threads.
pub struct FakeRig {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
    pub bus: String,
}

impl Drop for FakeRig {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let name = self.bus.trim_start_matches("vbus:").to_string();
        let _ = sled_can::vbus::Vbus::remove(&name);
    }
}

fn now_us() -> u64 {
    sled_can::clock::monotonic_now().as_micros()
}

fn send(t: &dyn Transport, m: &impl CanMessage) {
    if let Ok(f) = m.to_frame() {
        for _ in 0..20 {
            if t.send(&f).is_ok() {
                return;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

struct Lcg(u64);
impl Lcg {
    fn noise(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// Node threads run at SCHED_FIFO where granted: the nodes stand for
/// microcontrollers with their own CPUs, which a loaded test machine must
/// not starve into looking silent.
fn node_priority() {
    // SAFETY: sched_param is plain data; 0 is the calling thread.
    unsafe {
        let p = libc::sched_param { sched_priority: 60 };
        let _ = libc::sched_setscheduler(0, libc::SCHED_FIFO, &p);
    }
}

pub fn start(bus: &str, faults: Faults) -> FakeRig {
    let stop = Arc::new(AtomicBool::new(false));
    let fired_at_us = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let accel_bits = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut threads = Vec::new();
    let open = || sled_can::open(bus, &sled_can::OpenOptions::default()).unwrap();

    // The sled node.
    {
        let t = open();
        let stop = stop.clone();
        let fired_at = fired_at_us.clone();
        let accel_out = accel_bits.clone();
        threads.push(std::thread::spawn(move || {
            node_priority();
            let mut rx = ProfileReceiver::new(500_000);
            // The OS random source, as the mock rig and the firmware use.
            let entropy = &mut OsEntropy;
            let mut guard = ArmGuard::new(30, RigKey::TEST, entropy);
            let mut state = SledState::Idle;
            let (mut a, mut v, mut x) = (0.0f64, 0.0f64, 0.0f64);
            let mut demand = 0.0f64;
            let mut hold = false;
            let mut last_hb_us = 0u64;
            let mut host_state = None;
            let mut safe_reason = AbortReason::None;
            let mut fire_us = 0u64;
            let mut last_sp_us = 0u64;
            let mut sync = (0u8, 0u32);
            let (mut next_motion, mut next_status, mut next_ps) = (0u64, 0u64, 0u64);
            let (mut motion_seq, mut counter) = (0u16, 0u8);
            let mut last_ps_state = ProfileState::Empty;
            let mut rng = Lcg(7);
            let mut prev_us = now_us();
            while !stop.load(Ordering::Relaxed) {
                while let Ok(Some(r)) = t.try_recv() {
                    let now = r.timestamp.as_micros();
                    let Ok(m) = Message::decode(&r.frame) else {
                        continue;
                    };
                    match m {
                        Message::HostHeartbeat(h) => {
                            last_hb_us = now;
                            host_state = Some(h.host_state);
                        }
                        Message::HostTimeSync(s) => sync = (s.sync_seq, now as u32),
                        Message::HostProfileBegin(b) => {
                            rx.on_begin(&b, now, state == SledState::Idle);
                        }
                        Message::HostProfileData(d) => {
                            rx.on_data(&d, now);
                        }
                        Message::HostArm(arm) => {
                            let checks = ArmChecks {
                                now_us: now,
                                idle: state == SledState::Idle,
                                interlocks_closed: !faults.door_open,
                                fault_latched: false,
                                profile_crc: rx.profile().map(|p| p.2),
                            };
                            if guard.on_arm(&arm, &checks, entropy).is_ok() {
                                state = SledState::Armed;
                            }
                        }
                        Message::HostFire(f) => {
                            let checks = FireChecks {
                                now_us: now,
                                interlocks_closed: !faults.door_open,
                                host_state,
                            };
                            if guard.on_fire(&f, &checks, entropy).is_ok() {
                                state = SledState::Firing;
                                fire_us = now;
                                last_sp_us = now;
                                fired_at.store(now, Ordering::Relaxed);
                            }
                        }
                        Message::HostSetpoint(sp) => {
                            if matches!(state, SledState::Firing | SledState::Braking) {
                                demand = sp.accel_demand_mps2;
                                hold = sp.mode == SetpointMode::Hold;
                                last_sp_us = now;
                            }
                        }
                        Message::HostAbort(ab) => {
                            guard.disarm(entropy);
                            if state != SledState::Safe {
                                state = SledState::Safe;
                                safe_reason = ab.reason;
                            }
                        }
                        Message::HostReset(_)
                            if matches!(state, SledState::Safe | SledState::Fault)
                                && v.abs() < 0.01 =>
                        {
                            state = SledState::Idle;
                            safe_reason = AbortReason::None;
                            // Reset to Idle: the sled is back at its start
                            // position (a real rig winches it).
                            x = 0.0;
                        }
                        Message::HostStateRequest(r)
                            if r.target == NodeTarget::Sled
                                && r.request == StateRequestKind::Idle =>
                        {
                            guard.disarm(entropy);
                            if state == SledState::Armed {
                                state = SledState::Idle;
                            }
                        }
                        _ => {}
                    }
                }
                let now = now_us();
                let dt = (now - prev_us) as f64 * 1e-6;
                prev_us = now;
                if guard.tick(now, entropy) && state == SledState::Armed {
                    state = SledState::Idle;
                }
                rx.tick(now);
                // Watchdog: no host heartbeat for 50 ms.
                if last_hb_us > 0 && now - last_hb_us > 50_000 && state != SledState::Safe {
                    state = SledState::Safe;
                    safe_reason = AbortReason::HeartbeatLost;
                    guard.disarm(entropy);
                }
                // The plant.
                let target = match state {
                    SledState::Firing | SledState::Braking => {
                        let k = ((now - fire_us) / 1000) as usize;
                        let n = rx.profile().map_or(0, |p| p.0.len());
                        if now - last_sp_us > 3_000 {
                            demand = rx.sample_mps2(k).unwrap_or(0.0);
                        }
                        if k >= n && v.abs() < 0.01 {
                            state = SledState::Safe;
                            safe_reason = AbortReason::ShotComplete;
                        }
                        // Hold (and the profile's end): brake to rest.
                        if hold || k >= n {
                            if v.abs() > 0.01 {
                                -v.signum() * 20.0
                            } else {
                                0.0
                            }
                        } else {
                            // The efficiency is the thrust's; the brake
                            // is the brake's.
                            if demand > 0.0 {
                                demand * faults.efficiency.unwrap_or(1.0)
                            } else {
                                demand
                            }
                        }
                    }
                    _ => {
                        if v.abs() > 0.01 {
                            -v.signum() * 80.0
                        } else {
                            0.0
                        }
                    }
                };
                a += (target - a) * (dt / faults.lag_s.unwrap_or(0.004)).min(1.0);
                if !matches!(state, SledState::Firing | SledState::Braking) && v.abs() <= 0.01 {
                    a = 0.0;
                    v = 0.0;
                }
                v += a * dt;
                x += v * dt;
                accel_out.store(a.to_bits(), Ordering::Relaxed);
                if now >= next_motion {
                    next_motion = now + 1000;
                    send(
                        &*t,
                        &SledMotion {
                            seq: motion_seq,
                            node_time_us: now as u32,
                            accel_mps2: (a + 0.05 * rng.noise()).clamp(-655.0, 655.0),
                            velocity_mps: v.clamp(-32.0, 32.0),
                            position_m: x,
                            valve_pos_pct: 0.0,
                        },
                    );
                    motion_seq = motion_seq.wrapping_add(1);
                }
                let ps = rx.state();
                if now >= next_ps || ps != last_ps_state {
                    next_ps = now + 100_000;
                    last_ps_state = ps;
                    send(&*t, &rx.status());
                }
                if now >= next_status {
                    next_status = now + 20_000;
                    let st = SledStatus {
                        state,
                        counter: counter & 0xF,
                        ilk_estop: true,
                        ilk_door: !faults.door_open,
                        ilk_hydraulic: true,
                        ilk_brake: true,
                        ilk_home: true,
                        ilk_track_clear: true,
                        profile_loaded: rx.profile().is_some(),
                        safe_reason,
                        last_reject: guard.last_reject(),
                        reject_count: guard.reject_count(),
                        arm_session: guard.session(),
                        challenge: guard.challenge().unwrap_or(0),
                        arm_remaining_s: (guard.remaining_s(now) * 4.0).floor() / 4.0,
                        sync_seq: sync.0,
                        sync_rx_time_us: sync.1,
                        ..Default::default()
                    };
                    counter = counter.wrapping_add(1);
                    send(&*t, &st);
                }
                std::thread::sleep(Duration::from_micros(900));
            }
        }));
    }

    // The DAQ nodes.
    {
        let t = open();
        let stop = stop.clone();
        let fired_at = fired_at_us.clone();
        let accel_in = accel_bits.clone();
        threads.push(std::thread::spawn(move || {
            node_priority();
            let mut streaming = [false; 2];
            let mut last_hb_us = 0u64;
            let mut sync = (0u8, 0u32);
            let mut next_hb = 0u64;
            let mut seq = [0u8; 2];
            let mut next_set_us = [0u64; 2];
            let mut rng = Lcg(11);
            let mut counter = 0u8;
            // Seat: 6 inputs at 5 kHz; counts = value / full scale × 32767.
            let seat_fs = [10000.0, 10000.0, 10000.0, 8000.0, 8000.0, 1.0];
            let dummy_fs = 500.0;
            while !stop.load(Ordering::Relaxed) {
                while let Ok(Some(r)) = t.try_recv() {
                    let now = r.timestamp.as_micros();
                    match Message::decode(&r.frame) {
                        Ok(Message::HostHeartbeat(_)) => last_hb_us = now,
                        Ok(Message::HostTimeSync(s)) => sync = (s.sync_seq, now as u32),
                        Ok(Message::HostStateRequest(r)) => {
                            let on = r.request == StateRequestKind::Stream;
                            let nodes: &[usize] = match r.target {
                                NodeTarget::DaqSeat => &[0],
                                NodeTarget::DaqDummy => &[1],
                                NodeTarget::All => &[0, 1],
                                NodeTarget::Sled => &[],
                            };
                            for &i in nodes {
                                if on && !streaming[i] {
                                    // A new stream starts from now.
                                    next_set_us[i] = 0;
                                }
                                streaming[i] = on;
                            }
                        }
                        _ => {}
                    }
                }
                let now = now_us();
                if last_hb_us > 0 && now - last_hb_us > 1_000_000 {
                    streaming = [false, false];
                }
                let fired = fired_at.load(Ordering::Relaxed);
                let seat_silent = faults
                    .seat_daq_silent_after_fire_s
                    .is_some_and(|s| fired > 0 && now > fired + (s * 1e6) as u64);
                let g = f64::from_bits(accel_in.load(Ordering::Relaxed)) / 9.80665;
                if now >= next_hb {
                    next_hb = now + 50_000;
                    if !seat_silent {
                        send(
                            &*t,
                            &DaqSeatHeartbeat {
                                state: if streaming[0] {
                                    DaqState::Streaming
                                } else {
                                    DaqState::Idle
                                },
                                counter: counter & 0xF,
                                sample_rate_hz: 5000,
                                inputs: 6,
                                sync_seq: sync.0,
                                sync_rx_time_us: sync.1,
                                ..Default::default()
                            },
                        );
                    }
                    send(
                        &*t,
                        &DaqDummyHeartbeat {
                            state: if streaming[1] {
                                DaqState::Streaming
                            } else {
                                DaqState::Idle
                            },
                            counter: counter & 0xF,
                            sample_rate_hz: 10000,
                            inputs: 4,
                            sync_seq: sync.0,
                            sync_rx_time_us: sync.1,
                            ..Default::default()
                        },
                    );
                    counter = counter.wrapping_add(1);
                }
                // Seat: a frame of 5 sets each ms.
                while streaming[0] && !seat_silent && now >= next_set_us[0] {
                    let t0 = if next_set_us[0] == 0 {
                        now
                    } else {
                        next_set_us[0]
                    };
                    let mut m = DaqSeatSamples {
                        seq: seq[0],
                        node_time_us: (t0 as u32) & 0xFF_FFFF,
                        ..Default::default()
                    };
                    for set in m.sample.iter_mut() {
                        let loads = [300.0 * g, -120.0 * g, 250.0 * g, 180.0 * g, 2.0, 0.0];
                        for (i, c) in set.iter_mut().enumerate() {
                            let v = if i == 3 && faults.stuck_belt {
                                40.0
                            } else {
                                loads[i] + 4.0 * rng.noise()
                            };
                            *c = (v / seat_fs[i] * 32767.0).round().clamp(-32768.0, 32767.0) as i16;
                        }
                    }
                    send(&*t, &m);
                    seq[0] = seq[0].wrapping_add(1);
                    next_set_us[0] = t0 + 1000;
                }
                // Dummy: 7 sets at 10 kHz, a frame each 700 µs.
                while streaming[1] && now >= next_set_us[1] {
                    let t0 = if next_set_us[1] == 0 {
                        now
                    } else {
                        next_set_us[1]
                    };
                    let mut m = DaqDummySamples {
                        seq: seq[1],
                        node_time_us: (t0 as u32) & 0xFF_FFFF,
                        ..Default::default()
                    };
                    for set in m.sample.iter_mut() {
                        for (i, c) in set.iter_mut().enumerate() {
                            let v = if i == 0 { 1.2 * g } else { 0.3 * g } + 0.2 * rng.noise();
                            *c = (v / dummy_fs * 32767.0).round() as i16;
                        }
                    }
                    send(&*t, &m);
                    seq[1] = seq[1].wrapping_add(1);
                    next_set_us[1] = t0 + 700;
                }
                std::thread::sleep(Duration::from_micros(900));
            }
        }));
    }
    FakeRig {
        stop,
        threads,
        bus: bus.to_string(),
    }
}
