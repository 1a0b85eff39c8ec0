//! Mapping node clocks onto the host clock (reference-broadcast sync).
//!
//! The host sends `HOST_TimeSync` every 100 ms. All nodes receive a frame at
//! the same physical instant (it is one broadcast on one wire), capture their
//! own clock then, and report `(SyncSeq, SyncRxTime_us)` in their next
//! status or heartbeat. The host stamps the same frame on its side (its own
//! echo, received through the transport's loopback with its receive
//! timestamp). Each reply is one point (node µs, host ns) of the node's
//! clock line; [`ClockEstimator`] fits offset and drift by least squares
//! over a sliding window (default 32 points, 3.2 s), rejects outliers, and
//! restarts on a clock jump. Because every node is paired with the *same*
//! host stamps, the host's own stamp jitter moves all node lines together:
//! channels from different nodes line up to within the nodes' capture jitter.
//!
//! Sample blocks carry only the low 24 bits of the node clock; [`NodeClock`]
//! unwraps them around the time the estimator predicts for the frame's
//! receive time, so any gap shorter than ±8 s is resolved.
//!
//! `sim` simulates drifting node clocks with jittery captures and host
//! stamps, lost replies and outliers; the tests and the accuracy bench
//! (`cargo run -p sled-protocol --release --example timesync_error`) use it.
//! It is built only with the `test-fixtures` feature, which the crate's own
//! dev-dependency turns on.

use std::collections::VecDeque;

/// Tuning of a [`ClockEstimator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    /// Points kept in the sliding window.
    pub window: usize,
    /// A residual below this (ns) is never an outlier.
    pub outlier_floor_ns: f64,
    /// A residual above this many RMS residuals is an outlier.
    pub outlier_sigmas: f64,
    /// Consecutive outliers that mean the node clock jumped: restart.
    pub reset_after_outliers: u32,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            window: 32,
            outlier_floor_ns: 50_000.0,
            outlier_sigmas: 5.0,
            reset_after_outliers: 4,
        }
    }
}

/// What [`ClockEstimator::observe`] did with a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Observation {
    Accepted,
    /// Left out of the fit; the residual against the current line (ns).
    Outlier {
        residual_ns: f64,
    },
    /// The clock jumped (or ran backwards): the window restarted here.
    Restarted,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Fit {
    /// Reference point: node µs and host ns.
    x0: u64,
    y0: i64,
    /// host_ns = y0 + a + (1000 + c) * (node_us - x0)
    a: f64,
    c: f64,
    rms_ns: f64,
}

/// Offset-and-drift estimate of one node clock.
#[derive(Debug, Clone)]
pub struct ClockEstimator {
    cfg: EstimatorConfig,
    points: VecDeque<(u64, i64)>,
    fit: Option<Fit>,
    outlier_run: u32,
    /// Points accepted, refused as outliers, and restarts.
    pub accepted: u64,
    pub outliers: u64,
    pub restarts: u64,
}

impl Default for ClockEstimator {
    fn default() -> Self {
        Self::new(EstimatorConfig::default())
    }
}

impl ClockEstimator {
    pub fn new(cfg: EstimatorConfig) -> Self {
        Self {
            cfg,
            points: VecDeque::with_capacity(cfg.window + 1),
            fit: None,
            outlier_run: 0,
            accepted: 0,
            outliers: 0,
            restarts: 0,
        }
    }

    /// Takes one (node µs, host ns) correspondence.
    pub fn observe(&mut self, node_us: u64, host_ns: i64) -> Observation {
        let last_x = self.points.back().map(|p| p.0);
        if let Some(last_x) = last_x
            && node_us < last_x
        {
            // The node clock ran backwards: it restarted.
            self.restart(node_us, host_ns);
            return Observation::Restarted;
        }
        if let Some(fit) = self.fit
            && self.points.len() >= 4
        {
            let predicted = Self::eval(&fit, node_us as f64);
            let residual = host_ns as f64 - predicted;
            let limit = self
                .cfg
                .outlier_floor_ns
                .max(self.cfg.outlier_sigmas * fit.rms_ns);
            if residual.abs() > limit {
                self.outlier_run += 1;
                if self.outlier_run >= self.cfg.reset_after_outliers {
                    self.restart(node_us, host_ns);
                    return Observation::Restarted;
                }
                self.outliers += 1;
                return Observation::Outlier {
                    residual_ns: residual,
                };
            }
        }
        self.outlier_run = 0;
        self.points.push_back((node_us, host_ns));
        while self.points.len() > self.cfg.window.max(2) {
            self.points.pop_front();
        }
        self.accepted += 1;
        self.refit();
        Observation::Accepted
    }

    fn restart(&mut self, node_us: u64, host_ns: i64) {
        self.points.clear();
        self.points.push_back((node_us, host_ns));
        self.outlier_run = 0;
        self.restarts += 1;
        self.refit();
    }

    fn refit(&mut self) {
        let Some(&(x0, y0)) = self.points.front() else {
            self.fit = None;
            return;
        };
        let n = self.points.len() as f64;
        // Fit z = a + c x with x = node_us - x0, z = host_ns - y0 - 1000 x,
        // which keeps the numbers small and the slope near zero.
        let mut sx = 0.0;
        let mut sz = 0.0;
        for &(x, y) in &self.points {
            let xf = (x - x0) as f64;
            sx += xf;
            sz += (y - y0) as f64 - 1000.0 * xf;
        }
        let (mx, mz) = (sx / n, sz / n);
        let mut sxx = 0.0;
        let mut sxz = 0.0;
        for &(x, y) in &self.points {
            let xf = (x - x0) as f64;
            let zf = (y - y0) as f64 - 1000.0 * xf;
            sxx += (xf - mx) * (xf - mx);
            sxz += (xf - mx) * (zf - mz);
        }
        // Below 50 ms of span the slope is noise: offset only.
        let span_us = self.points.back().map_or(0, |p| p.0 - x0) as f64;
        let c = if self.points.len() >= 2 && span_us >= 50_000.0 && sxx > 0.0 {
            sxz / sxx
        } else {
            0.0
        };
        let a = mz - c * mx;
        let mut ss = 0.0;
        for &(x, y) in &self.points {
            let xf = (x - x0) as f64;
            let zf = (y - y0) as f64 - 1000.0 * xf;
            let r = zf - (a + c * xf);
            ss += r * r;
        }
        let rms_ns = if self.points.len() > 2 {
            (ss / (n - 2.0)).sqrt()
        } else {
            0.0
        };
        self.fit = Some(Fit {
            x0,
            y0,
            a,
            c,
            rms_ns,
        });
    }

    fn eval(fit: &Fit, node_us: f64) -> f64 {
        let x = node_us - fit.x0 as f64;
        fit.y0 as f64 + fit.a + (1000.0 + fit.c) * x
    }

    /// Host time (ns) of a node time (µs, unwrapped; fractions allowed).
    pub fn host_ns(&self, node_us: f64) -> Option<f64> {
        self.fit.as_ref().map(|f| Self::eval(f, node_us))
    }

    /// Node time (µs) at a host time (ns): the inverse line.
    pub fn node_us(&self, host_ns: i64) -> Option<f64> {
        self.fit
            .as_ref()
            .map(|f| f.x0 as f64 + ((host_ns - f.y0) as f64 - f.a) / (1000.0 + f.c))
    }

    /// Node clock rate error against the host clock, in ppm (positive: the
    /// node clock runs fast).
    pub fn drift_ppm(&self) -> Option<f64> {
        self.fit
            .as_ref()
            .map(|f| (1000.0 / (1000.0 + f.c) - 1.0) * 1e6)
    }

    /// RMS residual of the fit (ns).
    pub fn rms_ns(&self) -> Option<f64> {
        self.fit.as_ref().map(|f| f.rms_ns)
    }

    /// Enough points for a drift estimate.
    pub fn is_locked(&self) -> bool {
        self.points.len() >= 4
    }

    pub fn points(&self) -> usize {
        self.points.len()
    }
}

/// Unwraps a `bits`-wide counter value to the full value nearest `near`.
pub fn unwrap_near(raw: u64, bits: u32, near: f64) -> u64 {
    let m = 1u64 << bits;
    let raw = raw % m;
    if near <= 0.0 {
        return raw;
    }
    let k = ((near - raw as f64) / m as f64).round().max(0.0) as u64;
    raw + k * m
}

/// The host's record of its own sync frames: sequence number → its
/// receive timestamp of that frame (ns).
#[derive(Debug, Clone)]
pub struct SyncLog {
    stamps: Vec<Option<i64>>,
    next: u8,
}

impl Default for SyncLog {
    fn default() -> Self {
        Self {
            stamps: vec![None; 256],
            next: 0,
        }
    }
}

impl SyncLog {
    /// The sequence number for the next `HOST_TimeSync`.
    pub fn next_seq(&mut self) -> u8 {
        let s = self.next;
        self.next = self.next.wrapping_add(1);
        self.stamps[usize::from(s)] = None;
        s
    }

    /// Records the host timestamp of sync `seq` (its echo from the bus).
    pub fn on_own_sync(&mut self, seq: u8, host_ns: i64) {
        self.stamps[usize::from(seq)] = Some(host_ns);
    }

    pub fn host_ns(&self, seq: u8) -> Option<i64> {
        self.stamps[usize::from(seq)]
    }

    /// The stamp of the latest sync (for `PrevSyncHostTime_us`).
    pub fn last_stamp(&self) -> Option<i64> {
        self.stamps[usize::from(self.next.wrapping_sub(1))]
    }
}

/// One node's clock as the host sees it: sync replies in, node stamps
/// mapped out.
#[derive(Debug, Clone, Default)]
pub struct NodeClock {
    est: ClockEstimator,
    last_seq: Option<u8>,
    last_node_us: Option<u64>,
}

impl NodeClock {
    pub fn new(cfg: EstimatorConfig) -> Self {
        Self {
            est: ClockEstimator::new(cfg),
            last_seq: None,
            last_node_us: None,
        }
    }

    /// Takes a node's `(SyncSeq, SyncRxTime_us)` report, received at host
    /// time `rx_host_ns`. Repeats of the same report (nodes send it in every
    /// heartbeat) and reports whose sync is unknown or older than 5 s are
    /// ignored.
    pub fn on_sync_reply(
        &mut self,
        log: &SyncLog,
        seq: u8,
        rx_time_us32: u32,
        rx_host_ns: i64,
    ) -> Option<Observation> {
        if self.last_seq == Some(seq) {
            return None;
        }
        let host_ns = log.host_ns(seq)?;
        if rx_host_ns - host_ns > 5_000_000_000 || rx_host_ns < host_ns {
            return None;
        }
        self.last_seq = Some(seq);
        let near = match (self.est.node_us(host_ns), self.last_node_us) {
            (Some(p), _) if self.est.is_locked() => p,
            (_, Some(last)) => last as f64,
            _ => f64::from(rx_time_us32),
        };
        let node_us = unwrap_near(u64::from(rx_time_us32), 32, near);
        self.last_node_us = Some(node_us);
        Some(self.est.observe(node_us, host_ns))
    }

    /// Host time (ns) of a node stamp carrying the low `bits` bits of the
    /// node clock, in a frame the host received at `rx_host_ns`.
    pub fn host_ns(&self, stamp: u64, bits: u32, rx_host_ns: i64) -> Option<f64> {
        let near = self.est.node_us(rx_host_ns)?;
        let full = unwrap_near(stamp, bits, near);
        self.est.host_ns(full as f64)
    }

    /// Like [`NodeClock::host_ns`] for a sample `k` periods after the stamp.
    pub fn sample_host_ns(
        &self,
        stamp: u64,
        bits: u32,
        rx_host_ns: i64,
        k: usize,
        sample_period_us: f64,
    ) -> Option<f64> {
        let near = self.est.node_us(rx_host_ns)?;
        let full = unwrap_near(stamp, bits, near) as f64 + k as f64 * sample_period_us;
        self.est.host_ns(full)
    }

    pub fn estimator(&self) -> &ClockEstimator {
        &self.est
    }

    pub fn is_locked(&self) -> bool {
        self.est.is_locked()
    }
}

// Test fixture only: built with the `test-fixtures` feature (dev-dependencies turn it on).
#[cfg(feature = "test-fixtures")]
pub mod sim {
    //! A deterministic simulation of the sync scheme: node clocks with an
    //! initial offset, a rate error and a random-walk wander; node capture
    //! latency; host stamp jitter with rare millisecond outliers; lost
    //! replies. It measures how far mapped node stamps land from the true
    //! instant, per node and between nodes.

    use super::{EstimatorConfig, NodeClock, SyncLog};

    /// A small deterministic generator (SplitMix64), so results repeat.
    #[derive(Debug, Clone)]
    pub struct Rng(u64);

    impl Rng {
        pub fn new(seed: u64) -> Self {
            Self(seed)
        }

        pub fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }

        /// Uniform in [0, 1).
        pub fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }

        /// Standard normal (Box–Muller).
        pub fn normal(&mut self) -> f64 {
            let u1 = self.uniform().max(1e-300);
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        }

        /// Exponential with the given mean.
        pub fn exponential(&mut self, mean: f64) -> f64 {
            -mean * (1.0 - self.uniform()).max(1e-300).ln()
        }
    }

    /// One simulated node clock.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct NodeSpec {
        /// Node clock at host time 0, µs.
        pub offset_us: f64,
        /// Rate error, ppm.
        pub drift_ppm: f64,
        /// Random-walk wander of the rate, ppm per √s.
        pub wander_ppm_per_sqrt_s: f64,
        /// Capture latency of a received frame: uniform in [0, this) µs.
        pub capture_jitter_us: f64,
    }

    /// The scenario.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Scenario {
        pub nodes: Vec<NodeSpec>,
        pub duration_s: f64,
        pub warmup_s: f64,
        pub sync_period_s: f64,
        /// Host stamp jitter: exponential with this mean, µs.
        pub host_jitter_mean_us: f64,
        /// Probability that a host stamp is late by 0.5–3 ms.
        pub host_outlier_prob: f64,
        /// Probability that a node's reply is lost.
        pub reply_loss_prob: f64,
        /// Where the error is evaluated, seconds apart.
        pub eval_step_s: f64,
        pub seed: u64,
        pub estimator: EstimatorConfig,
    }

    impl Default for Scenario {
        /// The documented case: two DAQ nodes with crystals 40 ppm fast and
        /// 65 ppm slow, 0.02 ppm/√s wander, up to 8 µs capture latency; a
        /// host whose stamps are late by 15 µs on average with 1 % outliers
        /// of 0.5–3 ms; 5 % of replies lost; 120 s.
        fn default() -> Self {
            Self {
                nodes: vec![
                    NodeSpec {
                        offset_us: 3_456_789_012.0,
                        drift_ppm: 40.0,
                        wander_ppm_per_sqrt_s: 0.02,
                        capture_jitter_us: 8.0,
                    },
                    NodeSpec {
                        offset_us: 4_294_000_000.0, // wraps u32 during the run
                        drift_ppm: -65.0,
                        wander_ppm_per_sqrt_s: 0.02,
                        capture_jitter_us: 8.0,
                    },
                ],
                duration_s: 120.0,
                warmup_s: 2.0,
                sync_period_s: 0.1,
                host_jitter_mean_us: 15.0,
                host_outlier_prob: 0.01,
                reply_loss_prob: 0.05,
                eval_step_s: 0.001,
                seed: 0x5EED,
                estimator: EstimatorConfig::default(),
            }
        }
    }

    /// Error statistics in µs (absolute values).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct ErrorStats {
        pub p50_us: f64,
        pub p99_us: f64,
        pub max_us: f64,
        pub n: usize,
    }

    impl ErrorStats {
        fn of(mut v: Vec<f64>) -> Self {
            v.iter_mut().for_each(|x| *x = x.abs());
            v.sort_by(f64::total_cmp);
            let q = |p: f64| {
                if v.is_empty() {
                    f64::NAN
                } else {
                    v[((v.len() - 1) as f64 * p).round() as usize]
                }
            };
            Self {
                p50_us: q(0.5),
                p99_us: q(0.99),
                max_us: q(1.0),
                n: v.len(),
            }
        }
    }

    /// Results of a run.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Report {
        /// Mapping error of each node: mapped host time − true time.
        pub per_node: Vec<ErrorStats>,
        /// Misalignment between node 0 and each other node.
        pub between_nodes: Vec<ErrorStats>,
        /// Final drift estimate per node (ppm) and its true value.
        pub drift_estimate_ppm: Vec<(f64, f64)>,
        pub outliers: u64,
        pub restarts: u64,
    }

    struct Clock {
        spec: NodeSpec,
        /// Node time at `t_s` and the rate then.
        t_s: f64,
        node_us: f64,
        drift_ppm: f64,
    }

    impl Clock {
        /// Advances the node clock to true time `t` (s).
        fn advance(&mut self, t: f64, rng: &mut Rng) {
            let dt = t - self.t_s;
            if dt <= 0.0 {
                return;
            }
            self.node_us += dt * 1e6 * (1.0 + self.drift_ppm * 1e-6);
            self.drift_ppm += self.spec.wander_ppm_per_sqrt_s * dt.sqrt() * rng.normal();
            self.t_s = t;
        }
    }

    /// Runs the scenario.
    pub fn run(sc: &Scenario) -> Report {
        let mut rng = Rng::new(sc.seed);
        let mut clocks: Vec<Clock> = sc
            .nodes
            .iter()
            .map(|s| Clock {
                spec: *s,
                t_s: 0.0,
                node_us: s.offset_us,
                drift_ppm: s.drift_ppm,
            })
            .collect();
        let mut maps: Vec<NodeClock> = sc
            .nodes
            .iter()
            .map(|_| NodeClock::new(sc.estimator))
            .collect();
        let mut log = SyncLog::default();
        let mut errs: Vec<Vec<f64>> = vec![Vec::new(); sc.nodes.len()];
        let mut between: Vec<Vec<f64>> = vec![Vec::new(); sc.nodes.len().saturating_sub(1)];
        // Replies waiting for the next heartbeat: (due time, node, seq, µs).
        let mut pending: Vec<(f64, usize, u8, u32)> = Vec::new();
        let mut next_sync = sc.sync_period_s * 0.5;
        let mut t = 0.0;
        while t < sc.duration_s {
            // Events up to t, in time order: syncs and replies.
            while next_sync <= t {
                let ts = next_sync;
                let seq = log.next_seq();
                let mut host = ts * 1e9 + rng.exponential(sc.host_jitter_mean_us) * 1e3;
                if rng.uniform() < sc.host_outlier_prob {
                    host += (500.0 + rng.uniform() * 2500.0) * 1e3;
                }
                log.on_own_sync(seq, host as i64);
                for (i, c) in clocks.iter_mut().enumerate() {
                    let capture = ts + rng.uniform() * c.spec.capture_jitter_us * 1e-6;
                    c.advance(capture, &mut rng);
                    let us = c.node_us.floor() as u64;
                    if rng.uniform() >= sc.reply_loss_prob {
                        // Reported in the next heartbeat, up to 50 ms later.
                        pending.push((ts + 0.002 + rng.uniform() * 0.048, i, seq, us as u32));
                    }
                }
                next_sync += sc.sync_period_s;
            }
            pending.sort_by(|a, b| a.0.total_cmp(&b.0));
            while let Some(&(due, i, seq, us)) = pending.first() {
                if due > t {
                    break;
                }
                maps[i].on_sync_reply(&log, seq, us, (due * 1e9) as i64);
                pending.remove(0);
            }
            // Evaluate: a sample stamped now on every node (24-bit stamp,
            // received 0.8 ms later), mapped back to host time.
            let mut e_t = Vec::with_capacity(clocks.len());
            for (i, c) in clocks.iter_mut().enumerate() {
                c.advance(t, &mut rng);
                let stamp = c.node_us.floor();
                let frac_us = c.node_us - stamp;
                let rx = ((t + 0.0008) * 1e9) as i64;
                match maps[i].host_ns(stamp as u64 & 0xFF_FFFF, 24, rx) {
                    Some(h) if t >= sc.warmup_s => {
                        // The node's own stamp truncates to whole µs.
                        let e = (h - t * 1e9) / 1e3 + frac_us;
                        errs[i].push(e);
                        e_t.push(Some(e));
                    }
                    _ => e_t.push(None),
                }
            }
            if let Some(Some(e0)) = e_t.first().copied() {
                for (j, e) in e_t.iter().enumerate().skip(1) {
                    if let Some(e) = e {
                        between[j - 1].push(e - e0);
                    }
                }
            }
            t += sc.eval_step_s;
        }
        Report {
            per_node: errs.into_iter().map(ErrorStats::of).collect(),
            between_nodes: between.into_iter().map(ErrorStats::of).collect(),
            drift_estimate_ppm: maps
                .iter()
                .zip(&clocks)
                .map(|(m, c)| (m.estimator().drift_ppm().unwrap_or(f64::NAN), c.drift_ppm))
                .collect(),
            outliers: maps.iter().map(|m| m.estimator().outliers).sum(),
            restarts: maps.iter().map(|m| m.estimator().restarts).sum(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_points_give_exact_line() {
        let mut e = ClockEstimator::default();
        for k in 0..10u64 {
            let node_us = 1_000_000 + k * 100_000;
            // 50 ppm fast node: host advances 100 ms / 1.00005 per sync.
            let host = 5_000_000_000i64 + (k as f64 * 100_000_000.0 / 1.00005) as i64;
            assert_eq!(e.observe(node_us, host), Observation::Accepted);
        }
        assert!(
            (e.drift_ppm().unwrap() - 50.0).abs() < 0.1,
            "{:?}",
            e.drift_ppm()
        );
        let h = e.host_ns(1_000_000.0 + 950_000.0).unwrap();
        let truth = 5_000_000_000.0 + 950_000_000.0 / 1.00005;
        assert!((h - truth).abs() < 10.0, "{h} vs {truth}");
        let back = e.node_us(truth as i64).unwrap();
        assert!((back - 1_950_000.0).abs() < 0.1);
    }

    #[test]
    fn outliers_are_refused_and_a_clock_jump_restarts() {
        let mut e = ClockEstimator::default();
        for k in 0..8u64 {
            e.observe(k * 100_000, (k * 100_000_000) as i64);
        }
        let r = e.observe(800_000, 800_000_000 + 2_000_000);
        assert!(matches!(r, Observation::Outlier { .. }));
        assert_eq!(e.observe(900_000, 900_000_000), Observation::Accepted);
        // Node restarted: its clock is back near zero.
        assert_eq!(e.observe(10, 1_000_000_000), Observation::Restarted);
        assert_eq!(e.points(), 1);
        // A clock step forward: four outliers in a row restart the window.
        let mut e = ClockEstimator::default();
        for k in 0..8u64 {
            e.observe(k * 100_000, (k * 100_000_000) as i64);
        }
        let mut last = Observation::Accepted;
        for k in 8..12u64 {
            last = e.observe(k * 100_000 + 5_000_000, (k * 100_000_000) as i64);
        }
        assert_eq!(last, Observation::Restarted);
    }

    #[test]
    fn unwrap_picks_the_nearest_turn() {
        let m = 1u64 << 24;
        assert_eq!(unwrap_near(5, 24, 3.0 * m as f64 + 10.0), 3 * m + 5);
        assert_eq!(unwrap_near(m - 5, 24, 3.0 * m as f64 + 10.0), 2 * m + m - 5);
        assert_eq!(unwrap_near(7, 24, 0.0), 7);
    }

    #[test]
    fn sync_log_pairs_replies_once() {
        let mut log = SyncLog::default();
        let mut clock = NodeClock::default();
        let s = log.next_seq();
        log.on_own_sync(s, 1_000);
        assert!(clock.on_sync_reply(&log, s, 77, 2_000).is_some());
        assert!(clock.on_sync_reply(&log, s, 77, 3_000).is_none());
        assert!(clock.on_sync_reply(&log, 9, 77, 3_000).is_none());
        assert_eq!(log.last_stamp(), Some(1_000));
    }
}
