//! Node clocks: each node of the mock rig counts microseconds on its own
//! crystal, with its own origin (its boot) and its own rate error, as a real
//! node does. The host sees only these stamps and must map them onto its
//! clock (`sled_protocol::timesync`).

use sled_can::clock::Timestamp;

use crate::rng::Rng;

/// One node's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeClock {
    /// Bus time (ns) the clock is referred to.
    ref_ns: u64,
    /// Node microseconds at `ref_ns`.
    origin_us: f64,
    /// Node seconds per bus second.
    rate: f64,
}

impl NodeClock {
    /// A clock with a random origin (0.1 to 100 s of uptime at `t0`) and a
    /// rate error drawn from ±`drift` (a fraction: 50 ppm = 5e-5).
    pub fn random(t0: Timestamp, drift: f64, rng: &mut Rng) -> NodeClock {
        NodeClock {
            ref_ns: t0.as_nanos(),
            origin_us: 1e5 + rng.uniform() * 1e8,
            rate: 1.0 + rng.symmetric(drift),
        }
    }

    /// A clock that reads `origin_us` at `t0` and runs at `rate`.
    pub fn new(t0: Timestamp, origin_us: f64, rate: f64) -> NodeClock {
        NodeClock {
            ref_ns: t0.as_nanos(),
            origin_us,
            rate,
        }
    }

    /// The same crystal after a restart at `t`: it reads 1 ms (the boot
    /// loader's time) at `t` and runs at the same rate.
    pub fn restarted(&self, t: Timestamp) -> NodeClock {
        NodeClock::new(t, 1_000.0, self.rate)
    }

    /// The same clock, `jump_us` ahead (behind when negative) from now on.
    pub fn jumped(&self, jump_us: f64) -> NodeClock {
        NodeClock {
            origin_us: self.origin_us + jump_us,
            ..*self
        }
    }

    /// Node time at bus time `t`, µs (fractions kept).
    pub fn micros_f64(&self, t: Timestamp) -> f64 {
        let dt_ns = t.as_nanos() as f64 - self.ref_ns as f64;
        self.origin_us + dt_ns * 1e-3 * self.rate
    }

    /// Node time at bus time `t`, whole µs.
    pub fn micros(&self, t: Timestamp) -> u64 {
        self.micros_f64(t).max(0.0).floor() as u64
    }

    /// The rate error, ppm (positive: the node clock runs fast).
    pub fn drift_ppm(&self) -> f64 {
        (self.rate - 1.0) * 1e6
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_at_its_own_rate_from_its_own_origin() {
        let c = NodeClock::new(Timestamp::from_nanos(1_000_000_000), 500.0, 1.0 + 50e-6);
        assert_eq!(c.micros(Timestamp::from_nanos(1_000_000_000)), 500);
        // One bus second later the node has counted 1 000 050 µs.
        assert_eq!(c.micros(Timestamp::from_nanos(2_000_000_000)), 1_000_550);
        assert!((c.drift_ppm() - 50.0).abs() < 1e-6);
        let mut r = Rng::derive(3, "clock");
        let d = NodeClock::random(Timestamp::ZERO, 50e-6, &mut r);
        assert!(d.drift_ppm().abs() <= 50.0 + 1e-9);
        assert!(d.micros(Timestamp::ZERO) >= 100_000);
    }
}
