//! One evaluation of the equations of motion: the kinematics, every force
//! element through virtual work, the mass matrix's factor and solve, and the
//! ratchet's locks (`super::ratchet`); also the seat deformations and the
//! stiff dampers the integrator linearizes.

use crate::error::ModelError;
use crate::forces::{self, Joint};
use crate::kin::{self, DEL, Kin, N, NP, T2, T3, T4, T5, T6, T7, T8, TB, TS, XS, YS};
use crate::params::{G_IN_S2, SeatLaw};

use super::{
    CushionAngle, Dampers, Eval, FloorAccel, Forces, FrictionSlip, History, Model, N_DAMPERS,
};

impl Model {
    /// The stiff dampers at an evaluated state (see [`Dampers`]).
    pub(crate) fn dampers(&self, ev: &Eval, q: &[f64; N], qd: &[f64; N]) -> Dampers {
        let p = &self.params;
        let f = &ev.forces;
        let mut d = Dampers {
            c: [0.0; N_DAMPERS],
            rows: [[0.0; N]; N_DAMPERS],
            locked: f.locked,
            seat_rows: [[0.0; 3]; 3],
        };
        let foot_cols = kin::POINT_COLS[3];
        for j in 0..N {
            if foot_cols & (1 << j) != 0 {
                d.rows[0][j] = ev.kin.d[j][1];
                d.rows[1][j] = ev.kin.d[j][0];
            }
        }
        if f.foot.ry > 0.0 {
            d.c[0] = p.footc;
            d.c[1] = if f.foot.stick_margin >= 0.0 {
                p.footc
            } else if ev.kin.vel[3][0].abs() < p.u1 {
                // Eq. 27's regularized friction: −ẋ₃ R_y3, a damper of R_y3 lb·s/in.
                f.foot.ry
            } else {
                0.0
            };
        }
        // (sin, cos) of θ_S from the evaluation at these q: the same bits.
        let sd = self.seat_deformations_trig(q, qd, ev.kin.trig_s);
        d.seat_rows = sd.jac;
        for k in 0..3 {
            d.rows[2 + k][TS] = sd.jac[k][0];
            d.rows[2 + k][XS] = sd.jac[k][1];
            d.rows[2 + k][YS] = sd.jac[k][2];
        }
        let l = &self.laws;
        // A damper acts while its element is below its limit (on the plateau
        // of Figs. 7 and 6 the force is R_A or R_B whatever the rate) and
        // not held by the ratchet (then its rate is zero).
        let inside = |force: f64, limit: f64| force.abs() < limit * (1.0 - 1e-12);
        if l.kx2 > 0.0 && !f.locked[0] && inside(f.seat[0], l.ra) {
            d.c[2] = l.kx2;
        }
        if l.kf2 > 0.0 && !f.locked[1] && f.seat[1] < l.rb * (1.0 - 1e-12) {
            d.c[3] = l.kf2;
        }
        if l.kr2 > 0.0 && !f.locked[2] {
            d.c[4] = l.kr2;
        }
        d
    }

    /// Seat deformations, their rates, and their Jacobian rows on (θ_S, x_S, y_S)
    /// with the velocity-product terms: the legs are vertical, the seat is a
    /// rigid body down to the floor at a depth YSI below A (docs/model.md).
    pub fn seat_deformations(&self, q: &[f64; N], qd: &[f64; N]) -> SeatDef {
        self.seat_deformations_trig(q, qd, q[TS].sin_cos())
    }

    pub(super) fn seat_deformations_trig(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        (s, c): (f64, f64),
    ) -> SeatDef {
        let (h, d, e) = (self.params.ysi, self.params.d, self.params.e);
        let y0 = self.q0[YS];
        let w = qd[TS];
        let def = [
            q[XS] - h * s,
            (y0 - q[YS]) + d * s - h * (1.0 - c),
            (q[YS] - y0) + e * s + h * (1.0 - c),
        ];
        let jac = [
            [-h * c, 1.0, 0.0],
            [d * c - h * s, 0.0, -1.0],
            [e * c + h * s, 0.0, 1.0],
        ];
        let rate = [
            jac[0][0] * w + qd[XS],
            jac[1][0] * w - qd[YS],
            jac[2][0] * w + qd[YS],
        ];
        let bias = [
            h * s * w * w,
            (-d * s - h * c) * w * w,
            (-e * s + h * c) * w * w,
        ];
        SeatDef {
            def,
            rate,
            jac,
            bias,
        }
    }

    /// Evaluates the equations of motion at (q, q̇) under a floor acceleration.
    pub fn eval(
        &self,
        t_s: f64,
        q: &[f64; N],
        qd: &[f64; N],
        hist: &History,
        accel: FloorAccel,
    ) -> Result<Eval, ModelError> {
        self.eval_factored(t_s, q, qd, hist, accel, None)
    }

    /// [`Model::eval`], also storing the Cholesky factor of M(q) it used in
    /// `factor` (the predictor–corrector reuses it for the linearized
    /// dampers).
    pub(crate) fn eval_factored(
        &self,
        t_s: f64,
        q: &[f64; N],
        qd: &[f64; N],
        hist: &History,
        accel: FloorAccel,
        factor: Option<&mut ([f64; N], kin::Chol)>,
    ) -> Result<Eval, ModelError> {
        let p = &self.params;
        let kin = Kin::new(&self.geom, q, qd);
        let mut fr = Forces::default();
        let mut qf = [0.0; N];

        // Gravity and the floor's acceleration as d'Alembert forces on each point.
        let geff = [-accel.ax, -(G_IN_S2 + accel.ay)];
        let mut pf = [[0.0; 2]; NP];
        for (i, f) in pf.iter_mut().enumerate() {
            let m = self.masses[i];
            *f = [
                m * (geff[0] - kin.bias[i][0]),
                m * (geff[1] - kin.bias[i][1]),
            ];
        }

        // Belt (Eq. 18): an internal force on δ.
        fr.pb = forces::belt_load(&p.cab, q[DEL], qd[DEL], self.scenario.belt_slack_in);
        qf[DEL] -= fr.pb;

        // Cushion (Eqs. 20–21) and friction (Eqs. 22–23).
        let r = self.geom.lb + q[DEL];
        let (sts, cts) = kin.trig_s;
        let (sb, cb) = kin.trig_b;
        let (sp, cp) = (sb * cts + cb * sts, cb * cts - sb * sts);
        let h = r * sp;
        let hd = qd[DEL] * sp + r * (qd[TB] + qd[TS]) * cp;
        fr.pelvis_height = h;
        fr.pelvis_along = r * cp;
        let (pc, pc_trial) = forces::cushion_load(self.pre.p0c, &p.cac, self.h0 - h, hd);
        fr.pc = pc;
        fr.pc_trial = pc_trial;
        qf[DEL] += pc * sp;
        qf[TB] += pc * r * cp;
        qf[TS] += pc * r * cp;
        // The friction acts at the thigh's contact point under m1 (Eq. 9's
        // couple); its coefficient follows Eq. 22 (the pelvis's velocity
        // relative to the seat) or, as an option, that point's own slip.
        let slip = match self.friction_slip {
            FrictionSlip::PelvisVelocity => kin.vel[1][0] - qd[XS],
            FrictionSlip::ContactPoint => qd[DEL] * cp - h * (qd[TB] + qd[T2]),
        };
        fr.slip_ips = slip;
        fr.mu_s = forces::friction_coefficient(slip, p.u);
        let ffr = fr.mu_s * pc;
        qf[DEL] -= ffr * cp;
        qf[TB] += ffr * h;
        qf[T2] += ffr * h;
        let thigh = match self.cushion_angle {
            CushionAngle::Thigh => q[T2],
            CushionAngle::ThighToPan => q[T2] - q[TS],
        };
        fr.mc = p.ca * pc * (thigh + self.pre.alpha);
        qf[T2] -= fr.mc;
        qf[TS] += fr.mc;

        // Shoulder harness (Eq. 19): horizontal, seat back at DEE ↔ shoulders.
        if let Some(hs) = self.scenario.harness {
            let rel = kin.pos[5][0] - q[XS] - p.dee * sts;
            let rel_d = kin.vel[5][0] - qd[XS] - p.dee * cts * qd[TS];
            let e = rel - self.harness0 - hs.slack_in;
            fr.harness_stretch = e;
            fr.ph = forces::harness_load(&p.cah, e, rel_d);
            for j in [DEL, TB, T4, T5] {
                qf[j] -= fr.ph * kin.d[j][0];
            }
            qf[TS] += fr.ph * p.dee * cts;
        } else {
            fr.harness_stretch = -1.0;
        }

        // Feet (Eqs. 24–28).
        fr.foot = forces::foot_reaction(
            p.footk,
            p.footc,
            p.u1,
            self.pre.ry3,
            self.pre.rx3,
            kin.pos[3][1],
            kin.vel[3][1],
            kin.pos[3][0] - self.x03,
            kin.vel[3][0],
        );
        pf[3][0] += fr.foot.rx;
        pf[3][1] += fr.foot.ry;

        // Muscles (Eq. 29): M resists an increase of φ; Q = −M ∂φ/∂q.
        let joints: [(Joint, [(usize, f64); 2]); 6] = [
            (Joint::Knee, [(T3, 1.0), (T2, -1.0)]),
            (Joint::Hip, [(T4, 1.0), (T2, -1.0)]),
            (Joint::LowerSpine, [(T5, 1.0), (T4, -1.0)]),
            (Joint::Neck, [(T6, 1.0), (T5, -1.0)]),
            (Joint::Shoulder, [(T5, 1.0), (T7, 1.0)]),
            (Joint::Elbow, [(T8, 1.0), (T7, -1.0)]),
        ];
        for (i, (joint, grad)) in joints.iter().enumerate() {
            let phi_j = grad[0].1 * q[grad[0].0] + grad[1].1 * q[grad[1].0];
            let phid_j = grad[0].1 * qd[grad[0].0] + grad[1].1 * qd[grad[1].0];
            let m =
                forces::joint_moment(*joint, p.am[i], p.bm[i], self.pre.muscle[i], phi_j, phid_j);
            fr.muscle[i] = m;
            fr.joint_angle[i] = phi_j;
            for (j, gj) in grad {
                qf[*j] -= m * gj;
            }
        }

        // Seat back (this project's unilateral support of the reclined torso).
        fr.back_angle = q[T4] - q[TS] - self.q0[T4];
        fr.back = forces::seat_back_moment(self.pre.back, p.kback, fr.back_angle);
        qf[T4] += fr.back;
        qf[TS] -= fr.back;

        kin::point_forces_to_q(&kin, &pf, &mut qf);

        // Seat elements (Eqs. 49–52).
        let sd = self.seat_deformations_trig(q, qd, kin.trig_s);
        fr.seat_def = sd.def;
        fr.seat_def_rate = sd.rate;
        let ratchet = self.scenario.seat_law == SeatLaw::Ratchet;
        if ratchet {
            let (f, trial) = self.laws.backbone(sd.def, sd.rate);
            fr.seat = f;
            fr.seat_trial = trial;
            fr.seat_limit = [self.laws.ra, self.laws.rb, self.laws.re];
            fr.plastic_after = hist.plastic;
        } else {
            let ep = self.laws.elastic_plastic(sd.def, sd.rate, hist.plastic);
            fr.seat = ep.force;
            fr.seat_trial = ep.trial;
            fr.seat_limit = ep.limit;
            fr.plastic_after = ep.plastic_after;
        }
        for (k, row) in sd.jac.iter().enumerate() {
            qf[TS] -= fr.seat[k] * row[0];
            qf[XS] -= fr.seat[k] * row[1];
            qf[YS] -= fr.seat[k] * row[2];
        }

        // Solve.
        let mm = kin::mass_matrix(&self.mass_table, p.eyes, &kin);
        // Factor straight into the caller's slot when it keeps one (no copy
        // of the 1.2 KB factor); the slot is marked stale until this succeeds.
        let mut local = None;
        let slot = match factor {
            Some(s) => s,
            None => local.insert(([f64::NAN; N], kin::Chol::placeholder())),
        };
        slot.0 = [f64::NAN; N];
        if !slot.1.refactor(&mm) {
            return Err(ModelError::Singular { t_s });
        }
        let chol = &slot.1;
        let mut qdd = chol.solve(&qf);

        if ratchet {
            self.ratchet(chol, &sd, &mut qdd, &mut fr);
        }

        // Floor-reaction moment about A (the report's R_S^M, counter-clockwise).
        fr.rsm = sd
            .jac
            .iter()
            .zip(fr.seat.iter())
            .map(|(row, f)| f * row[0])
            .sum();

        if qdd.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::Integration {
                t_s,
                reason: "non-finite acceleration".into(),
            });
        }
        slot.0 = *q;
        Ok(Eval {
            qdd,
            forces: fr,
            kin,
            accel,
        })
    }

    /// The velocity terms c(q, q̇) of M q̈ + c = Q: c_j = Σ_p m_p d_j · (J̇_p q̇).
    pub fn velocity_terms(&self, q: &[f64; N], qd: &[f64; N]) -> [f64; N] {
        let kin = Kin::new(&self.geom, q, qd);
        let mut f = [[0.0; 2]; NP];
        for (p, fp) in f.iter_mut().enumerate() {
            *fp = [
                self.masses[p] * kin.bias[p][0],
                self.masses[p] * kin.bias[p][1],
            ];
        }
        let mut c = [0.0; N];
        kin::point_forces_to_q(&kin, &f, &mut c);
        c
    }

    /// The mass matrix at q (for tests and diagnostics).
    pub fn mass_matrix(&self, q: &[f64; N]) -> [[f64; N]; N] {
        let kin = Kin::new(&self.geom, q, &[0.0; N]);
        kin::mass_matrix(&self.mass_table, self.params.eyes, &kin)
    }
}

/// Seat deformations at one state: values, rates, Jacobian rows on
/// (θ_S, x_S, y_S), and velocity-product terms of their second derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeatDef {
    /// Stroke, front shortening, rear stretch (in).
    pub def: [f64; 3],
    /// Their rates (in/s).
    pub rate: [f64; 3],
    /// ∂def/∂(θ_S, x_S, y_S).
    pub jac: [[f64; 3]; 3],
    /// d²def/dt² − jac · (θ̈_S, ẍ_S, ÿ_S).
    pub bias: [f64; 3],
}
