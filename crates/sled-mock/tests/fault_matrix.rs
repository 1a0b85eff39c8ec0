//! The fault matrix, rig side: a whole standard shot on the rig's step
//! function and a host stand-in (`ShotDriver`, the protocol's host), on one
//! simulated clock, with a fault on the wire between them. Each test states
//! the expected outcome and measures the time to safe in simulated time, so
//! the figures are exact and the tests cannot flake. The host side of the
//! matrix (a DAQ node rebooting, the rig dying, the control thread's own
//! aborts) is in `sled-host`'s `ctl` tests; the table is `docs/safety.md`.
#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

mod common;

use std::time::Duration;

use common::*;
use sled_can::Received;
use sled_can::clock::Timestamp;
use sled_mock::driver::{Phase, ShotDriver};
use sled_protocol::CanMessage;
use sled_protocol::msg::{AbortReason, HostFire, HostHeartbeat, SledState, SledStatus};

/// What the wire between the host and the rig does to frames.
#[derive(Debug, Clone, Default)]
struct Wire {
    /// Probability that a frame (either way) is lost, from the fire on
    /// (before it, a lost upload segment or arm is a refused arm: the
    /// pre-shot rows of docs/safety.md).
    loss: f64,
    /// Probability that a frame (either way) arrives twice.
    duplicate: f64,
    /// Reverse the order of the frames that arrive in one millisecond.
    reorder: bool,
    /// From this long after the fire, for `dead_for`: nothing passes
    /// either way (bus-off of the host's interface, or a burst of error
    /// frames destroying every transmission).
    dead_from_fire: Option<Duration>,
    dead_for: Duration,
    /// From this long after the fire, for `stall_for`: the host runs no
    /// tick at all (its control thread stalled): it sends nothing and
    /// reads what queued up when it resumes.
    stall_from_fire: Option<Duration>,
    stall_for: Duration,
}

/// A deterministic generator for the wire's draws (xorshift64*).
struct Draw(u64);
impl Draw {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// How a shot under a fault ended, with its figures in simulated time.
#[derive(Debug)]
struct Ending {
    /// The first SLED_Status saying Safe or Fault after the fire, and its reason.
    safe: Option<(Timestamp, AbortReason)>,
    /// When the fault began (the first dead or stalled millisecond).
    fault_at: Option<Timestamp>,
    /// The last host heartbeat the rig received before it went safe.
    last_heartbeat_rx: Option<Timestamp>,
    /// When the sled came to rest after the fire.
    at_rest: Option<Timestamp>,
    /// HOST_Fire frames the rig received, and fires it accepted.
    fires_received: usize,
    shots_fired: usize,
    final_state: SledState,
    over_travel: bool,
    position_m: f64,
}

impl Ending {
    fn to_safe_ms(&self) -> f64 {
        let (t, _) = self.safe.expect("never went safe");
        t.saturating_duration_since(self.fault_at.expect("no fault"))
            .as_secs_f64()
            * 1e3
    }
}

fn fly(wire: Wire, seed: u64) -> Ending {
    let mut sim = Sim::new(config_with(&[], 1));
    let profile = profile_of("fig17:3");
    let mut d = ShotDriver::new(&profile, 1000, b"standard").unwrap();
    let mut draw = Draw(seed | 1);
    let mut fault_at = None;
    let mut heartbeats_rx: Vec<Timestamp> = Vec::new();
    let mut fires_received = 0;
    let mut held: Vec<Received> = Vec::new();
    let mut at_rest = None;
    let mut rest_ms = 0;
    for _ in 0..8000 {
        let since_fire = d.fired_at().map(|f| sim.now.saturating_duration_since(f));
        let within = |from: Option<Duration>, len: Duration| matches!((from, since_fire), (Some(a), Some(s)) if s >= a && s < a + len);
        let dead = within(wire.dead_from_fire, wire.dead_for);
        let stalled = within(wire.stall_from_fire, wire.stall_for);
        if (dead || stalled) && fault_at.is_none() {
            fault_at = Some(sim.now);
        }
        let lossy = since_fire.is_some();
        let pass = |frames: Vec<Received>, draw: &mut Draw| -> Vec<Received> {
            let mut out = Vec::new();
            if dead {
                return out;
            }
            for f in frames {
                if lossy && draw.unit() < wire.loss {
                    continue;
                }
                if draw.unit() < wire.duplicate {
                    out.push(f);
                }
                out.push(f);
            }
            if wire.reorder {
                out.reverse();
            }
            out
        };
        let mut sent: Vec<sled_can::Frame> = Vec::new();
        sim.step(&mut |t, rx| {
            held.extend(pass(rx.to_vec(), &mut draw));
            if stalled {
                return Vec::new();
            }
            let inbox = std::mem::take(&mut held);
            let out = d.step(t, &inbox).unwrap();
            let stamped: Vec<Received> = out
                .iter()
                .map(|f| Received {
                    frame: *f,
                    timestamp: t,
                    source: sled_can::TimestampSource::Bus,
                    own: false,
                    bus_seq: None,
                })
                .collect();
            let through: Vec<sled_can::Frame> = pass(stamped, &mut draw)
                .into_iter()
                .map(|r| r.frame)
                .collect();
            sent.extend(through.iter().copied());
            through
        });
        for f in &sent {
            if f.id() == <HostHeartbeat as CanMessage>::ID {
                heartbeats_rx.push(sim.now + Duration::from_micros(600));
            }
            if f.id() == <HostFire as CanMessage>::ID {
                fires_received += 1;
            }
        }
        if d.fired_at().is_some() && sim.rig.plant().at_rest() && at_rest.is_none() {
            rest_ms += 1;
            // At rest after having moved.
            if rest_ms > 5 && sim.rig.plant().position_m > 0.5 {
                at_rest = Some(sim.now);
            }
        } else {
            rest_ms = 0;
        }
        if at_rest.is_some() && matches!(d.phase, Phase::Done | Phase::Failed) {
            break;
        }
    }
    let fired_at = d.fired_at().expect("never fired");
    let safe = sim
        .frames_of::<SledStatus>()
        .into_iter()
        .find(|(t, s)| *t > fired_at && matches!(s.state, SledState::Safe | SledState::Fault))
        .map(|(t, s)| (t, s.safe_reason));
    let shots_fired = sim
        .frames_of::<SledStatus>()
        .windows(2)
        .filter(|w| w[0].1.state != SledState::Firing && w[1].1.state == SledState::Firing)
        .count();
    let last_heartbeat_rx = match safe {
        Some((t, _)) => heartbeats_rx.iter().rev().find(|h| **h <= t).copied(),
        None => heartbeats_rx.last().copied(),
    };
    Ending {
        safe,
        fault_at,
        last_heartbeat_rx,
        at_rest,
        fires_received,
        shots_fired,
        final_state: sim.rig.sled().state(),
        over_travel: sim.rig.sled().faults().over_travel,
        position_m: sim.rig.plant().position_m,
    }
}

/// The shot ended as a shot should: the sled completed it, came to rest
/// short of over-travel, and fired once.
fn assert_completed(e: &Ending) {
    let (_, reason) = e.safe.expect("never safe");
    assert_eq!(reason, AbortReason::ShotComplete, "{e:?}");
    assert!(e.at_rest.is_some() && !e.over_travel, "{e:?}");
    assert_eq!(e.shots_fired, 1, "{e:?}");
}

/// The sled went safe on its own watchdog and braked to rest short of
/// over-travel.
fn assert_watchdog_safe(e: &Ending) {
    let (t, reason) = e.safe.expect("never safe");
    assert_eq!(reason, AbortReason::HeartbeatLost, "{e:?}");
    assert_eq!(e.final_state, SledState::Safe);
    assert!(e.at_rest.is_some() && !e.over_travel, "{e:?}");
    // Within the 50 ms watchdog (rig-config/rigs/mock.toml) of the last
    // heartbeat it received.
    let since_hb = t.saturating_duration_since(e.last_heartbeat_rx.unwrap());
    assert!(
        since_hb <= Duration::from_millis(51),
        "safe {since_hb:?} after the last heartbeat"
    );
}

#[test]
fn a_clean_wire_completes_the_shot() {
    let e = fly(Wire::default(), 1);
    assert_completed(&e);
    assert_eq!(e.fires_received, 1);
}

/// Bus-off of the host's interface 150 ms into the pulse, for 500 ms: the
/// sled's host watchdog takes it safe within 50 ms, and it brakes to rest.
#[test]
fn bus_off_on_the_host_interface_mid_shot_takes_the_sled_safe_by_its_watchdog() {
    let e = fly(
        Wire {
            dead_from_fire: Some(Duration::from_millis(650)),
            dead_for: Duration::from_millis(500),
            ..Wire::default()
        },
        2,
    );
    assert_watchdog_safe(&e);
    let ms = e.to_safe_ms();
    assert!((40.0..=51.0).contains(&ms), "time to safe {ms} ms");
    eprintln!(
        "bus-off: safe {ms:.1} ms after the fault, at rest {:.0} ms after it, at {:.2} m",
        e.at_rest
            .unwrap()
            .saturating_duration_since(e.fault_at.unwrap())
            .as_secs_f64()
            * 1e3,
        e.position_m
    );
}

/// 5 % of the frames lost, both ways: heartbeats are 10 ms apart against a
/// 50 ms watchdog and the sled node flies its own copy of the profile, so
/// the shot completes.
#[test]
fn five_percent_frame_loss_still_completes_the_shot() {
    for seed in [3, 4, 5] {
        let e = fly(
            Wire {
                loss: 0.05,
                ..Wire::default()
            },
            seed,
        );
        assert_completed(&e);
    }
}

/// Every frame 10 % likely to arrive twice, and each millisecond's frames
/// in reverse order: the sled fires exactly once (a repeated HOST_Fire is
/// refused, never a second shot) and completes.
#[test]
fn duplicated_and_reordered_frames_fire_once_and_complete() {
    for seed in [6, 7] {
        let e = fly(
            Wire {
                duplicate: 0.10,
                reorder: true,
                ..Wire::default()
            },
            seed,
        );
        assert_completed(&e);
    }
    // The fire itself duplicated: refused the second time.
    let e = fly(
        Wire {
            duplicate: 1.0,
            ..Wire::default()
        },
        8,
    );
    assert!(e.fires_received >= 2, "{e:?}");
    assert_completed(&e);
}

/// A burst of error frames shorter than the watchdog (30 ms: every
/// transmission destroyed) is ridden through; a longer one (80 ms) takes
/// the sled safe by its watchdog.
#[test]
fn an_error_frame_burst_is_ridden_through_below_the_watchdog_and_safe_above_it() {
    let short = fly(
        Wire {
            dead_from_fire: Some(Duration::from_millis(600)),
            dead_for: Duration::from_millis(30),
            ..Wire::default()
        },
        9,
    );
    assert_completed(&short);
    let long = fly(
        Wire {
            dead_from_fire: Some(Duration::from_millis(600)),
            dead_for: Duration::from_millis(80),
            ..Wire::default()
        },
        10,
    );
    assert_watchdog_safe(&long);
}

/// The host's control thread stalls for 60 ms mid-pulse: the first
/// watchdog to trip is the sled node's host watchdog (50 ms), before the
/// host runs again; the sled brakes to rest and the resumed host finds it
/// Safe (its driver ends the shot on that status).
#[test]
fn a_60_ms_host_stall_trips_the_sled_watchdog_first() {
    let e = fly(
        Wire {
            stall_from_fire: Some(Duration::from_millis(650)),
            stall_for: Duration::from_millis(60),
            ..Wire::default()
        },
        11,
    );
    assert_watchdog_safe(&e);
    let ms = e.to_safe_ms();
    // The last heartbeat went out up to 10 ms before the stall began.
    assert!((40.0..=51.0).contains(&ms), "time to safe {ms} ms");
    assert!(ms < 60.0, "the sled tripped only after the stall ended");
}
