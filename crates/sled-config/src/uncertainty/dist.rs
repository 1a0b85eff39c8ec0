//! Drawing from a [`Distribution`]: its quantile function, so that a point
//! of the design in (0, 1) becomes a value (inverse-transform sampling keeps
//! the Latin hypercube's strata in every marginal).
//!
//! The normal distribution is truncated by mapping u into [Φ(a), Φ(b)]; Φ
//! is computed from `erfc` (Numerical Recipes' Chebyshev fit, fractional
//! error < 1.2e-7) and Φ⁻¹ by Acklam's rational approximation (relative
//! error < 1.2e-9). Both are plain arithmetic: the same u gives the same
//! value on every machine.

use super::Distribution;

/// The value of `d` at probability `u` ∈ (0, 1).
pub fn quantile(d: &Distribution, u: f64) -> f64 {
    match *d {
        Distribution::Uniform { low, high } => low + u * (high - low),
        Distribution::Triangular { low, mode, high } => {
            let w = high - low;
            if w == 0.0 {
                return low;
            }
            let f = (mode - low) / w;
            if u < f {
                low + (u * w * (mode - low)).sqrt()
            } else {
                high - ((1.0 - u) * w * (high - mode)).sqrt()
            }
        }
        Distribution::Normal {
            mean,
            sd,
            low,
            high,
        } => {
            if sd == 0.0 || low == high {
                return mean.clamp(low, high);
            }
            let pa = normal_cdf((low - mean) / sd);
            let pb = normal_cdf((high - mean) / sd);
            let p = pa + u * (pb - pa);
            if p <= 0.0 {
                return low;
            }
            if p >= 1.0 {
                return high;
            }
            (mean + sd * normal_quantile(p)).clamp(low, high)
        }
        Distribution::Discrete { ref values } => {
            let k = ((u * values.len() as f64) as usize).min(values.len() - 1);
            values[k]
        }
    }
}

/// Φ(x), the standard normal distribution function.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// erfc(x) (Numerical Recipes, 2nd ed., `erfcc`).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// Φ⁻¹(p) for p ∈ (0, 1) (P. J. Acklam's algorithm).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - P_LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_each_kind() {
        let u = Distribution::Uniform {
            low: 3.0,
            high: 8.0,
        };
        assert_eq!(quantile(&u, 0.5), 5.5);
        let t = Distribution::Triangular {
            low: 0.0,
            mode: 1.0,
            high: 2.0,
        };
        assert!((quantile(&t, 0.5) - 1.0).abs() < 1e-12);
        assert!((quantile(&t, 0.125) - 0.5).abs() < 1e-12);
        let d = Distribution::Discrete {
            values: vec![2000.0, 7000.0],
        };
        assert_eq!((quantile(&d, 0.49), quantile(&d, 0.51)), (2000.0, 7000.0));
        let n = Distribution::Normal {
            mean: 1.0,
            sd: 0.5,
            low: -10.0,
            high: 10.0,
        };
        assert!((quantile(&n, 0.5) - 1.0).abs() < 1e-6);
        // Φ(1.6449) = 0.95.
        assert!((quantile(&n, 0.95) - (1.0 + 0.5 * 1.644_853_6)).abs() < 1e-5);
        // Truncation keeps every value inside the bounds.
        let tn = Distribution::Normal {
            mean: 0.0,
            sd: 1.0,
            low: -0.1,
            high: 0.2,
        };
        for k in 1..100 {
            let x = quantile(&tn, f64::from(k) / 100.0);
            assert!((-0.1..=0.2).contains(&x), "{x}");
        }
        let fixed = Distribution::Normal {
            mean: 4.0,
            sd: 0.0,
            low: 0.0,
            high: 9.0,
        };
        assert_eq!(quantile(&fixed, 0.9), 4.0);
    }

    #[test]
    fn the_normal_functions_invert_each_other() {
        for x in [-3.0, -1.0, -0.2, 0.0, 0.7, 2.5] {
            let p = normal_cdf(x);
            assert!((normal_quantile(p) - x).abs() < 1e-5, "{x}");
        }
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
    }
}
