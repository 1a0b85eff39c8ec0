//! Playback timing (`sledctl replay LOG --to-bus BUS`): how far from its
//! scheduled time each frame reaches a receiver on the bus, against this
//! machine's own timer measured in the same process just before — a bare
//! 1 kHz loop of absolute-deadline sleeps on the same clock, at the same
//! priority. The player cannot beat the timer it runs on; what it adds is
//! the difference.
//!
//! The schedule is a shot's bus traffic: a 1 kHz motion frame, DAQ frames
//! at 1 kHz and 1.43 kHz, heartbeats every 10/20/50 ms, for 3 s. Three
//! rounds, each baseline then playback; figures in µs. Both threads ask for
//! SCHED_FIFO 60 (granted to root; said either way).
//!
//! `cargo bench -p sled-can --bench player`
#![allow(clippy::unwrap_used)]

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use sled_can::clock::{Clock, MonotonicClock};
use sled_can::player::{Scheduled, play};
use sled_can::{CanId, Frame, OpenOptions, Transport};

const DURATION_NS: u64 = 3_000_000_000;
const LEAD: Duration = Duration::from_millis(50);

fn fifo(priority: i32) -> bool {
    let p = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: sets this thread's policy; `p` lives across the call.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) == 0 }
}

fn frame(id: u16, k: u64) -> Frame {
    Frame::classic(CanId::standard(id).unwrap(), &k.to_le_bytes()).unwrap()
}

/// A shot's traffic, in time order.
fn traffic() -> Vec<Scheduled> {
    let mut s = Vec::new();
    for (id, period_ns, phase_ns) in [
        (0x100u16, 1_000_000u64, 0u64),
        (0x200, 1_000_000, 250_000),
        (0x210, 700_000, 500_000),
        (0x010, 10_000_000, 100_000),
        (0x060, 20_000_000, 300_000),
        (0x300, 50_000_000, 600_000),
    ] {
        let mut t = phase_ns;
        let mut k = 0;
        while t < DURATION_NS {
            s.push(Scheduled {
                offset_ns: t,
                frame: frame(id, k),
            });
            t += period_ns;
            k += 1;
        }
    }
    s.sort_by_key(|x| x.offset_ns);
    s
}

fn quantiles_us(mut v: Vec<i64>) -> (f64, f64, f64) {
    v.sort_unstable();
    let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize] as f64 * 1e-3;
    (q(0.5), q(0.99), *v.last().unwrap() as f64 * 1e-3)
}

/// Lateness of `ticks` absolute-deadline 1 kHz wake-ups, ns.
fn bare_timer(ticks: u64) -> Vec<i64> {
    let clock = MonotonicClock;
    let start = clock.now() + LEAD;
    (0..ticks)
        .map(|k| {
            let deadline = start + Duration::from_millis(k);
            clock.sleep_until(deadline);
            clock.now().saturating_duration_since(deadline).as_nanos() as i64
        })
        .collect()
}

/// Plays `schedule` on a fresh bus; the error of each received frame's bus
/// time against its offset from the first, ns (the common start removed).
fn playback(schedule: &[Scheduled], round: usize) -> Vec<i64> {
    let spec = format!("vbus:bench-player-{}-{round}?bitrate=0", std::process::id());
    let rx = sled_can::open(&spec, &OpenOptions::default()).unwrap();
    let tx = sled_can::open(&spec, &OpenOptions::default()).unwrap();
    let n = schedule.len();
    let receiver = std::thread::spawn(move || {
        fifo(60);
        let mut t = Vec::with_capacity(n);
        while t.len() < n
            && let Some(r) = rx.recv_timeout(Duration::from_secs(5)).unwrap()
        {
            t.push(r.timestamp.as_nanos());
        }
        t
    });
    let stop = AtomicBool::new(false);
    let stats = play(schedule, tx.as_ref(), &MonotonicClock, LEAD, &stop).unwrap();
    let got = receiver.join().unwrap();
    assert_eq!(got.len(), n, "frames received");
    assert_eq!(stats.sent as usize, n);
    let _ = sled_can::vbus::Vbus::remove(
        spec.trim_start_matches("vbus:")
            .trim_end_matches("?bitrate=0"),
    );
    let mut err: Vec<i64> = got
        .iter()
        .zip(schedule)
        .map(|(g, s)| (g - got[0]) as i64 - s.offset_ns as i64)
        .collect();
    let mut sorted = err.clone();
    sorted.sort_unstable();
    let median = sorted[sorted.len() / 2];
    for e in &mut err {
        *e = (*e - median).abs();
    }
    err
}

fn main() {
    let granted = fifo(60);
    let schedule = traffic();
    println!(
        "player timing: {} frames over {:.1} s, SCHED_FIFO 60 {}",
        schedule.len(),
        DURATION_NS as f64 * 1e-9,
        if granted {
            "granted"
        } else {
            "refused (normal priority)"
        },
    );
    println!("round  timer p50/p99/max (µs)      playback error p50/p99/max (µs)   p99 added (µs)");
    for round in 0..3 {
        let (bp50, bp99, bmax) = quantiles_us(bare_timer(DURATION_NS / 1_000_000));
        let (p50, p99, max) = quantiles_us(playback(&schedule, round));
        println!(
            "{round:>5}  {bp50:>7.0} {bp99:>7.0} {bmax:>8.0}     {p50:>7.0} {p99:>7.0} {max:>8.0}     {:>8.0}",
            p99 - bp99
        );
    }
}
