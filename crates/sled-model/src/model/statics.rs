//! The static initial state (Eqs. 53–66), the equations linearized at rest
//! (their eigenvalues set the explicit integrators' stable steps), and the
//! energies the tests check the model with.

use nalgebra::SMatrix;

use crate::error::ModelError;
use crate::kin::{self, DEL, Kin, N, NP, T2, T3, T4, T5, T6, T7, T8, TB, TS, XS, YS};
use crate::params::G_IN_S2;

use super::{FloorAccel, History, Model, Preloads};

impl Model {
    /// Static equilibrium at the initial posture (Eqs. 53–66): every unknown
    /// preload is solved from the generalized equations at rest, in the order
    /// the report gives them.
    pub(super) fn solve_preloads(&mut self, kin0: &Kin) -> Result<(), ModelError> {
        let q0 = self.q0;
        // Gravity alone.
        let mut f = [[0.0; 2]; NP];
        for (p, fp) in f.iter_mut().enumerate() {
            fp[1] = -self.masses[p] * G_IN_S2;
        }
        let mut qg = [0.0; N];
        kin::point_forces_to_q(kin0, &f, &mut qg);
        // Feet: M_2,3^(0) = 0 (Eq. 53) leaves the lower-leg equation to fix R_y3^(0) (= W3).
        let ry3 = if self.pre.feet_on_floor {
            let d6 = kin0.d[T3];
            if d6[1].abs() < 1e-9 {
                0.0
            } else {
                -qg[T3] / d6[1]
            }
        } else {
            0.0
        };
        let mut ff = [[0.0; 2]; NP];
        ff[3] = [0.0, ry3];
        kin::point_forces_to_q(kin0, &ff, &mut qg);

        let mut m0 = [0.0; 6];
        // Eqs. 54–57.
        m0[3] = qg[T6]; // neck
        m0[5] = qg[T8]; // elbow
        m0[4] = qg[T7] + m0[5]; // shoulder
        m0[2] = qg[T5] + m0[3] - m0[4]; // lower spine
        // Hip: the report's M_2,4^(0) = 0, the seat back carries the torso.
        let need = -(qg[T4] + m0[2]);
        let back = if need >= 0.0 && self.params.kback > 0.0 {
            need
        } else {
            m0[1] = -need;
            0.0
        };
        // Thigh (Eq. 66) and cushion (Eq. 65).
        let m0c = qg[T2] + m0[1] + m0[0];
        let phi0 = q0[TB] + q0[TS];
        let p0c = -qg[DEL] / phi0.sin();
        let r0 = self.geom.lb + q0[DEL];
        let resid_tb = qg[TB] + p0c * r0 * phi0.cos();
        if resid_tb.abs() > 1e-6 * (1.0 + p0c * r0) {
            return Err(ModelError::Posture(format!(
                "initial pelvis not in equilibrium along the belt ({resid_tb:.3e} lb·in)"
            )));
        }
        if p0c <= 0.0 {
            return Err(ModelError::Posture(
                "the passenger does not rest on the cushion".into(),
            ));
        }
        let k = self.params.ca;
        let alpha = if k > 0.0 {
            m0c / (k * p0c) - (q0[T2] - q0[TS])
        } else {
            0.0
        };
        // Seat statics: Gᵀ f0 = Q on (θ_S, x_S, y_S).
        let qs0 = qg[TS] + p0c * r0 * phi0.cos() + m0c - back;
        let qs1 = qg[XS];
        let qs2 = qg[YS];
        let (h, d, e) = (self.params.ysi, self.params.d, self.params.e);
        let fx0 = qs1;
        let ff0 = (qs0 + h * fx0 - e * qs2) / (d + e);
        let fr0 = qs2 + ff0;
        self.pre = Preloads {
            muscle: m0,
            back,
            p0c,
            m0c,
            alpha,
            ry3,
            rx3: 0.0,
            seat: [fx0, ff0, fr0],
            feet_on_floor: self.pre.feet_on_floor,
        };
        self.laws.fx0 = fx0;
        self.laws.ff0 = ff0;
        self.laws.fr0 = fr0;
        Ok(())
    }

    /// Eigenvalues of the equations of motion linearized about the static
    /// state (finite-difference Jacobian of (q̇, q̈) with respect to (q, q̇)),
    /// as (real, imaginary) pairs in 1/s. The largest modulus bounds the
    /// stable step of an explicit integrator.
    pub fn linearized_eigenvalues(&self) -> Result<Vec<(f64, f64)>, ModelError> {
        const M2: usize = 2 * N;
        let q0 = self.q0;
        let hist = History::default();
        let base = self.eval(0.0, &q0, &[0.0; N], &hist, FloorAccel::default())?;
        let mut jac = SMatrix::<f64, M2, M2>::zeros();
        for i in 0..N {
            jac[(i, N + i)] = 1.0;
        }
        for col in 0..M2 {
            let mut q = q0;
            let mut qd = [0.0; N];
            // Perturb in both directions: the force laws have kinks at rest
            // (lift-off, ratchet), the central difference takes their mean.
            let h = if col < N { 1e-7 } else { 1e-5 };
            let mut qdd = [[0.0; N]; 2];
            for (k, sgn) in [1.0, -1.0].into_iter().enumerate() {
                q = q0;
                qd = [0.0; N];
                if col < N {
                    q[col] += sgn * h;
                } else {
                    qd[col - N] += sgn * h;
                }
                qdd[k] = self.eval(0.0, &q, &qd, &hist, FloorAccel::default())?.qdd;
            }
            let _ = (q, qd, &base);
            for i in 0..N {
                jac[(N + i, col)] = (qdd[0][i] - qdd[1][i]) / (2.0 * h);
            }
        }
        Ok(jac
            .complex_eigenvalues()
            .iter()
            .map(|c| (c.re, c.im))
            .collect())
    }

    /// Kinetic energy ½ q̇ᵀ M q̇ (in·lb).
    pub fn kinetic_energy(&self, q: &[f64; N], qd: &[f64; N]) -> f64 {
        let kin = Kin::new(&self.geom, q, qd);
        let mm = kin::mass_matrix(&self.mass_table, self.params.eyes, &kin);
        let mut t = 0.0;
        for i in 0..N {
            for j in 0..N {
                t += 0.5 * qd[i] * mm[i][j] * qd[j];
            }
        }
        t
    }

    /// Potential energy of the conservative elements (in·lb), for the energy
    /// test: gravity, the static preloads, belt and harness polynomials,
    /// cushion polynomial, feet, seat back, and the elastic seat elements.
    /// Valid only where those elements are elastic and undamped.
    pub fn potential_energy(&self, q: &[f64; N]) -> f64 {
        let p = &self.params;
        let kin = Kin::new(&self.geom, q, &[0.0; N]);
        let mut v = 0.0;
        for i in 0..NP {
            v += self.masses[i] * G_IN_S2 * kin.pos[i][1];
        }
        // Joint preloads: δW = −M0 δφ.
        let phis = [
            q[T3] - q[T2],
            q[T4] - q[T2],
            q[T5] - q[T4],
            q[T6] - q[T5],
            q[T5] + q[T7],
            q[T8] - q[T7],
        ];
        for (m0, phi) in self.pre.muscle.iter().zip(phis) {
            v += m0 * phi;
        }
        // Belt.
        let x = q[DEL] - self.scenario.belt_slack_in;
        if x > 0.0 {
            let c = &p.cab;
            v += c[0] * x.powi(2) / 2.0
                + c[1] * x.powi(3) / 3.0
                + c[2] * x.powi(4) / 4.0
                + c[3] * x.powi(5) / 5.0;
        }
        // Cushion: V = ∫ P_C du down to the lift-off compression.
        let r = self.geom.lb + q[DEL];
        let u = self.h0 - r * (q[TB] + q[TS]).sin();
        let prim = |u: f64| self.pre.p0c * u + p.cac[0] * u * u / 2.0 + p.cac[1] * u.powi(4) / 4.0;
        let u_off = lift_off_compression(self.pre.p0c, p.cac[0], p.cac[1]);
        v += if u > u_off {
            prim(u) - prim(u_off)
        } else {
            0.0
        };
        // Harness.
        if let Some(hs) = self.scenario.harness {
            let rel = kin.pos[5][0] - q[XS] - p.dee * q[TS].sin();
            let e = rel - self.harness0 - hs.slack_in;
            if e > 0.0 {
                v += p.cah[0] * e * e / 2.0 + p.cah[1] * e.powi(3) / 3.0;
            }
        }
        // Feet: preloaded vertical spring with lift-off, horizontal stick spring.
        let y3 = kin.pos[3][1];
        if self.pre.ry3 - p.footk * y3 > 0.0 {
            v += -self.pre.ry3 * y3 + p.footk * y3 * y3 / 2.0;
        } else if p.footk > 0.0 {
            let yo = self.pre.ry3 / p.footk;
            v += -self.pre.ry3 * yo + p.footk * yo * yo / 2.0;
        }
        // The horizontal stick spring is conservative only while the foot
        // sticks; with U1 = 0 the foot has no horizontal force at all.
        if p.u1 > 0.0 {
            let dx = kin.pos[3][0] - self.x03;
            v += p.footk * dx * dx / 2.0;
        }
        // Seat back.
        let phb = q[T4] - q[TS] - self.q0[T4];
        if p.kback > 0.0 {
            let off = self.pre.back / p.kback;
            if phb < off {
                v += -self.pre.back * phb + p.kback * phb * phb / 2.0;
            } else {
                v += -self.pre.back * off + p.kback * off * off / 2.0;
            }
        }
        // Elastic seat elements with preloads.
        let sd = self.seat_deformations(q, &[0.0; N]);
        let l = &self.laws;
        v += l.fx0 * sd.def[0] + l.kx1 * sd.def[0].powi(2) / 2.0;
        v += l.ff0 * sd.def[1] + l.kf1 * sd.def[1].powi(2) / 2.0;
        v += l.fr0 * sd.def[2] + l.kr1 * sd.def[2].powi(2) / 2.0;
        v
    }
}

/// Largest step h (s, at most 1 s) with |R(hλ)| ≤ max(1, e^{h Re λ}) + 1e-6
/// for every eigenvalue λ, R(z) = 1 + z + z²/2 the stability polynomial of
/// Eqs. 1–4 on a linear problem, times 0.9: the numerical solution may not
/// grow faster than the true one (a mode that grows physically, Re λ > 0,
/// may grow at its own rate). The tolerance admits the growth of a nearly
/// undamped mode by at most e^0.01 over 10,000 steps.
pub(super) fn heun_stable_step(eigs: &[(f64, f64)]) -> f64 {
    let r_abs = |h: f64, (re, im): (f64, f64)| {
        let (x, y) = (h * re, h * im);
        // 1 + z + z²/2
        let a = 1.0 + x + 0.5 * (x * x - y * y);
        let b = y + x * y;
        a.hypot(b)
    };
    let mut best: f64 = 1.0;
    for &lam in eigs {
        let modulus = lam.0.hypot(lam.1);
        if modulus == 0.0 {
            continue;
        }
        // Scan up from a step that is surely stable to the first violation.
        let mut h = 1e-3 / modulus;
        let mut last_ok = 0.0;
        while h < best {
            if r_abs(h, lam) > (h * lam.0).exp().max(1.0) + 1e-6 {
                break;
            }
            last_ok = h;
            h *= 1.01;
        }
        if h < best {
            best = last_ok;
        }
    }
    0.9 * best
}

/// Compression at which the cushion law reaches zero load (≤ 0).
fn lift_off_compression(p0c: f64, k1: f64, k3: f64) -> f64 {
    // Solve p0c + k1 u + k3 u³ = 0 by Newton from the linear estimate.
    let mut u = if k1 > 0.0 { -p0c / k1 } else { -1.0 };
    for _ in 0..50 {
        let f = p0c + k1 * u + k3 * u * u * u;
        let df = k1 + 3.0 * k3 * u * u;
        if df.abs() < 1e-12 {
            break;
        }
        let step = f / df;
        u -= step;
        if step.abs() < 1e-14 {
            break;
        }
    }
    u
}
