//! Seeded pseudo-random numbers: every random draw of the mock rig (noise,
//! offsets, clock errors, perturbed seat parameters, dropped frames) comes
//! from a stream derived from the rig's seed and a label, so a run repeats
//! exactly and adding a channel does not shift the draws of another.

/// The sled node's source of challenges and session numbers: the OS
/// random source (`getrandom`), or for a test that asks, a seeded stream.
#[derive(Debug, Clone)]
pub enum ArmEntropy {
    Os,
    Seeded(Rng),
}

impl ArmEntropy {
    pub fn new(seed: Option<u64>) -> ArmEntropy {
        match seed {
            None => ArmEntropy::Os,
            Some(s) => ArmEntropy::Seeded(Rng::derive(s, "arming")),
        }
    }
}

impl sled_protocol::arming::Entropy for ArmEntropy {
    fn draw(&mut self) -> Option<u64> {
        match self {
            // A failed read gives no value: the guard then refuses to arm.
            ArmEntropy::Os => getrandom::u64().ok(),
            ArmEntropy::Seeded(r) => Some(r.next_u64()),
        }
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): small, fast, and good enough for
/// simulation noise.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    spare_normal: Option<f64>,
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// The stream for `label` under `seed`.
    pub fn derive(seed: u64, label: &str) -> Rng {
        // FNV-1a of the label, mixed with the seed.
        let mut h: u64 = 0xCBF2_9CE4_8422_2325;
        for b in label.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01B3);
        }
        Rng {
            state: mix(seed ^ mix(h)),
            spare_normal: None,
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix(self.state)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [-h, h].
    pub fn symmetric(&mut self, h: f64) -> f64 {
        (2.0 * self.uniform() - 1.0) * h
    }

    /// Standard normal (Box–Muller, both values used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare_normal = Some(r * s);
        r * c
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.uniform() < p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_repeat_and_differ_by_label() {
        let a: Vec<u64> = (0..4).map(|_| Rng::derive(7, "a").next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]), "same seed and label");
        let mut x = Rng::derive(7, "a");
        let mut y = Rng::derive(7, "b");
        let mut z = Rng::derive(8, "a");
        let (x1, y1, z1) = (x.next_u64(), y.next_u64(), z.next_u64());
        assert!(x1 != y1 && x1 != z1);
    }

    #[test]
    fn moments_are_right() {
        let mut r = Rng::derive(1, "moments");
        let n = 200_000;
        let (mut s, mut s2, mut u) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            s += z;
            s2 += z * z;
            u += r.uniform();
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
        assert!((u / n as f64 - 0.5).abs() < 0.005);
    }
}
