//! The report's seat routine as a unilateral constraint (the ratchet): the
//! acceleration-level locks of each evaluation (a 3×3 linear
//! complementarity problem) and the velocity projection at the end of a step.

use crate::error::ModelError;
use crate::kin::{self, Kin, N, TS, XS, YS};
use crate::params::SeatLaw;

use super::eval::SeatDef;
use super::{Forces, Model};

/// Deformation rate below which a ratchet element counts as stopped (in/s).
const RATCHET_V_TOL: f64 = 1e-6;

impl Model {
    /// The report's no-unloading rule as a unilateral constraint: for each
    /// seat element at rest (ṡ ≈ 0) the acceleration s̈ must not be negative;
    /// the element's force drops below its law by μ ≥ 0 where it holds.
    pub(super) fn ratchet(
        &self,
        chol: &kin::Chol,
        sd: &SeatDef,
        qdd: &mut [f64; N],
        fr: &mut Forces,
    ) {
        let mut cand = [0usize; 3];
        let mut nc = 0;
        for k in 0..3 {
            if sd.rate[k] <= RATCHET_V_TOL {
                cand[nc] = k;
                nc += 1;
            }
        }
        if nc == 0 {
            return;
        }
        let cand = &cand[..nc];
        let sdd = |qdd: &[f64; N], k: usize| -> f64 {
            sd.jac[k][0] * qdd[TS] + sd.jac[k][1] * qdd[XS] + sd.jac[k][2] * qdd[YS] + sd.bias[k]
        };
        let b: [f64; 3] = [sdd(qdd, 0), sdd(qdd, 1), sdd(qdd, 2)];
        if cand.iter().all(|&k| b[k] >= 0.0) {
            return;
        }
        let a = constraint_matrix(chol, sd);
        if let Some(mu) = solve_lcp(&a, &b, cand) {
            let dq = constraint_response(chol, sd, &mu);
            for (v, d) in qdd.iter_mut().zip(dq) {
                *v += d;
            }
            for k in 0..3 {
                if mu[k] > 0.0 {
                    fr.seat[k] -= mu[k];
                    fr.locked[k] = true;
                }
            }
        }
    }

    /// Velocity projection of the ratchet at the end of a step: a seat
    /// element whose deformation rate has gone negative is stopped by the
    /// smallest impulse (in the kinetic-energy metric) that makes every rate
    /// non-negative — the report's "its derivative is given such a value that
    /// … the quantity would become zero at the end of the time interval".
    /// Returns true if q̇ changed.
    pub fn ratchet_project(&self, q: &[f64; N], qd: &mut [f64; N]) -> Result<bool, ModelError> {
        if self.scenario.seat_law != SeatLaw::Ratchet {
            return Ok(false);
        }
        let sd = self.seat_deformations(q, qd);
        // Rates a little below zero are held by the acceleration-level lock;
        // project only a real reversal (it costs a factorization).
        if sd.rate.iter().all(|&v| v >= -RATCHET_V_TOL) {
            return Ok(false);
        }
        let kin = Kin::new(&self.geom, q, qd);
        let mm = kin::mass_matrix(&self.mass_table, self.params.eyes, &kin);
        let chol = kin::Chol::new(&mm).ok_or(ModelError::Singular { t_s: f64::NAN })?;
        let a = constraint_matrix(&chol, &sd);
        let mut all = [0usize; 3];
        let mut n = 0;
        for k in 0..3 {
            if sd.rate[k] <= RATCHET_V_TOL {
                all[n] = k;
                n += 1;
            }
        }
        let Some(nu) = solve_lcp(&a, &sd.rate, &all[..n]) else {
            return Ok(false);
        };
        let dv = constraint_response(&chol, &sd, &nu);
        for (v, d) in qd.iter_mut().zip(dv) {
            *v += d;
        }
        Ok(true)
    }
}

/// A = G M⁻¹ Gᵀ for the three seat deformations (G touches only θ_S, x_S, y_S).
fn constraint_matrix(chol: &kin::Chol, sd: &SeatDef) -> [[f64; 3]; 3] {
    let w = chol.seat_block_inverse();
    let mut gw = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            gw[i][j] = (0..3).map(|k| sd.jac[i][k] * w[k][j]).sum();
        }
    }
    let mut a = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            a[i][j] = (0..3).map(|k| gw[i][k] * sd.jac[j][k]).sum();
        }
    }
    a
}

/// M⁻¹ Gᵀ μ.
fn constraint_response(chol: &kin::Chol, sd: &SeatDef, mu: &[f64; 3]) -> [f64; N] {
    let mut g = [0.0; N];
    for k in 0..3 {
        g[TS] += sd.jac[k][0] * mu[k];
        g[XS] += sd.jac[k][1] * mu[k];
        g[YS] += sd.jac[k][2] * mu[k];
    }
    chol.solve(&g)
}

/// Solves the 3×3 linear complementarity problem w = b + A μ ≥ 0, μ ≥ 0,
/// wᵀμ = 0 over the candidate indices (others have μ = 0) by enumerating
/// active sets; A is symmetric positive definite so the solution is unique.
fn solve_lcp(a: &[[f64; 3]; 3], b: &[f64; 3], cand: &[usize]) -> Option<[f64; 3]> {
    let n = cand.len();
    // The likeliest active set first: the candidates that would go negative.
    let guess: u32 = (0..n).filter(|&i| b[cand[i]] < 0.0).map(|i| 1 << i).sum();
    for k in 0..=(1u32 << n) {
        // The guess, then every other active set in order.
        let mask = match k {
            0 => guess,
            _ if k - 1 == guess => continue,
            _ => k - 1,
        };
        let mut act_buf = [0usize; 3];
        let mut na = 0;
        for (i, &c) in cand.iter().enumerate() {
            if mask & (1 << i) != 0 {
                act_buf[na] = c;
                na += 1;
            }
        }
        let act = &act_buf[..na];
        let mut mu = [0.0; 3];
        if !act.is_empty() {
            let m = act.len();
            let mut mat = [[0.0; 3]; 3];
            let mut rhs = [0.0; 3];
            for (r, &i) in act.iter().enumerate() {
                rhs[r] = -b[i];
                for (c, &j) in act.iter().enumerate() {
                    mat[r][c] = a[i][j];
                }
            }
            let Some(sol) = crate::kin::solve_pivoted(mat, rhs, m) else {
                continue;
            };
            for (r, &i) in act.iter().enumerate() {
                mu[i] = sol[r];
            }
            if act.iter().any(|&i| mu[i] < -1e-12) {
                continue;
            }
        }
        // Each inactive candidate must not go negative (the active ones are
        // zero by construction).
        let ok = cand.iter().enumerate().all(|(r, &i)| {
            mask & (1 << r) != 0 || {
                let w = b[i] + (a[i][0] * mu[0] + a[i][1] * mu[1] + a[i][2] * mu[2]);
                w >= -1e-9 * (1.0 + b[i].abs())
            }
        });
        if ok {
            for v in &mut mu {
                *v = v.max(0.0);
            }
            return Some(mu);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lcp_solves_a_locked_pair_and_leaves_a_releasing_element_free() {
        let a = [[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]];
        // Elements 0 and 1 would go negative, 2 opens by itself.
        let b = [-1.0, -0.5, 0.3];
        let mu = solve_lcp(&a, &b, &[0, 1, 2]).expect("a solution");
        assert!(mu[2] == 0.0);
        for i in 0..2 {
            let w = b[i] + (0..3).map(|j| a[i][j] * mu[j]).sum::<f64>();
            assert!(w.abs() < 1e-12 && mu[i] > 0.0, "{mu:?}");
        }
    }

    #[test]
    fn lcp_with_a_nan_matrix_finds_no_lock_instead_of_a_zero_one() {
        // Before the solvers were one, the NaN pivot gave a NaN μ that the
        // final clamp `max(0)` turned into 0: Some([0, 0, 0]), a lock of no
        // force. (In a run a NaN in A means a NaN factor of M, and the
        // evaluation's finite-acceleration check stops it either way.) Now
        // the active set is refused, and with it the only candidate.
        let a = [[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(solve_lcp(&a, &[-1.0, 0.0, 0.0], &[0]), None);
    }
}
