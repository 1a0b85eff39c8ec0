//! The sampling design: a Latin hypercube on (0, 1)^d from a seeded
//! SplitMix64 generator, written here (twenty lines) rather than taken from
//! a crate, so that a seed gives the same design on every platform and in
//! every future version (docs/architecture.md, dependency table).
//!
//! Latin hypercube: each of the d coordinates is cut into N equal strata
//! and every stratum is used exactly once (a random permutation per
//! coordinate, a random point inside each stratum). Each input's marginal
//! is then sampled evenly even at small N, which is what percentiles and
//! rank correlations of a few hundred runs need; a discrete input with k
//! readings gets each reading N/k times (±1).

/// SplitMix64 (Steele, Lea and Flood 2014): a 64-bit state, full period,
/// passes BigCrush; the standard seeder of the xoshiro family.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in (0, 1): the top 53 bits, offset by half a unit
    /// so that neither end is ever returned.
    pub fn next_open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform index in `0..n` (n ≥ 1), by Lemire's multiply-shift (its
    /// bias, below 2⁻³² for the n used here, does not matter for a design).
    pub fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}

/// An `n × d` Latin hypercube in (0, 1)^d, row `i` the point of member `i`.
/// The same `(n, d, seed)` gives the same design, bit for bit.
pub fn latin_hypercube(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    let mut out = vec![vec![0.0; d]; n];
    let mut perm: Vec<usize> = (0..n).collect();
    for j in 0..d {
        // Fisher–Yates: a uniform permutation of the strata.
        for i in (1..n).rev() {
            perm.swap(i, rng.below(i + 1));
        }
        for (row, &stratum) in out.iter_mut().zip(&perm) {
            row[j] = (stratum as f64 + rng.next_open01()) / n as f64;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stratum_is_used_once_per_coordinate() {
        let n = 37;
        let x = latin_hypercube(n, 4, 7);
        for j in 0..4 {
            let mut strata: Vec<usize> = x.iter().map(|r| (r[j] * n as f64) as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "coordinate {j}");
            assert!(x.iter().all(|r| r[j] > 0.0 && r[j] < 1.0));
        }
    }

    #[test]
    fn a_seed_gives_one_design_and_another_seed_another() {
        assert_eq!(latin_hypercube(20, 3, 42), latin_hypercube(20, 3, 42));
        assert_ne!(latin_hypercube(20, 3, 42), latin_hypercube(20, 3, 43));
        // SplitMix64's published first output for seed 0.
        assert_eq!(SplitMix64::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }
}
