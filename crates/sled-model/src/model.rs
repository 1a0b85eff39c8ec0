//! The equations of motion: `M(q) q̈ = Q(t, q, q̇)` assembled from the
//! kinematics ([`crate::kin`]) and the force elements ([`crate::forces`])
//! through virtual work, the static initial state (Eqs. 53–66), and the
//! seat routine (ratchet or elastic–plastic).

use nalgebra::SMatrix;

use crate::error::ModelError;
use crate::forces::{self, Joint, SeatLaws};
use crate::kin::{self, DEL, Geom, Kin, N, NP, T2, T3, T4, T5, T6, T7, T8, TB, TS, XS, YS};
use crate::params::{G_IN_S2, Scenario, SeatLaw, SeatParams};

/// Deformation rate below which a ratchet element counts as stopped (in/s).
const RATCHET_V_TOL: f64 = 1e-6;

/// The floor's acceleration at one instant, in the seat frame (in/s²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FloorAccel {
    /// a_x: negative while the floor decelerates (a crash pulse).
    pub ax: f64,
    /// a_y: Eq. 17 gives −QUO · a_x.
    pub ay: f64,
}

/// State that is not integrated: the plastic offsets of the elastic–plastic
/// seat elements (zero and unused with the ratchet).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct History {
    /// Plastic deformation of load limiter, front legs, rear legs (in).
    pub plastic: [f64; 3],
}

/// Every force of the model at one state, in the report's names and signs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Forces {
    /// P_B, belt load (lb).
    pub pb: f64,
    /// P_H, harness load (lb).
    pub ph: f64,
    /// XXSH, harness stretch beyond its slack (in).
    pub harness_stretch: f64,
    /// P_C, cushion load (lb).
    pub pc: f64,
    /// Eq. 20 before the lift-off clamp (lb).
    pub pc_trial: f64,
    /// μ_S, signed seat friction coefficient.
    pub mu_s: f64,
    /// The velocity that sets μ_S (in/s): Eq. 22's ẋ₁ − ẋ_S, or the
    /// contact point's slip ([`FrictionSlip`]).
    pub slip_ips: f64,
    /// M_C, cushion moment on the thigh (lb·in, counter-clockwise on the thigh).
    pub mc: f64,
    /// Pelvis height above the pan, (L_B+δ) sin(θ_B+θ_S) (in).
    pub pelvis_height: f64,
    /// Pelvis position along the pan from the back line, (L_B+δ) cos(θ_B+θ_S) (in).
    pub pelvis_along: f64,
    /// Foot reaction (lb) and its event functions.
    pub foot: forces::FootReaction,
    /// Muscle moments M_2,3 M_2,4 M_4,5 M_5,6 M_5,7 M_7,8 (lb·in).
    pub muscle: [f64; 6],
    /// Relative joint angles φ of the six joints (rad).
    pub joint_angle: [f64; 6],
    /// Seat-back moment on the torso (lb·in, clockwise).
    pub back: f64,
    /// Seat-back angle φ_b from its resting value (rad).
    pub back_angle: f64,
    /// Seat element forces: load limiter, front legs (compression +), rear legs (tension +) (lb).
    pub seat: [f64; 3],
    /// Elastic trial forces (lb) and yield limits (lb) of the seat elements.
    pub seat_trial: [f64; 3],
    /// See `seat_trial`.
    pub seat_limit: [f64; 3],
    /// Seat deformations: stroke, front shortening y''_S, rear stretch y'_S (in).
    pub seat_def: [f64; 3],
    /// Their rates (in/s).
    pub seat_def_rate: [f64; 3],
    /// Ratchet: which elements are held by the no-unloading constraint.
    pub locked: [bool; 3],
    /// Elastic–plastic: plastic offsets after return mapping at this state.
    pub plastic_after: [f64; 3],
    /// R_S^M: moment of the floor reactions about A (lb·in, counter-clockwise).
    pub rsm: f64,
}

impl Forces {
    /// R_x^S: horizontal floor reaction on the seat (lb, forward positive).
    pub fn rsx(&self) -> f64 {
        -self.seat[0]
    }
    /// R_y^F: vertical reaction on the front legs (lb, up positive).
    pub fn ryf(&self) -> f64 {
        self.seat[1]
    }
    /// R_y^R: vertical reaction on the rear legs (lb, up positive; negative in tension).
    pub fn ryr(&self) -> f64 {
        -self.seat[2]
    }
}

/// The result of one evaluation of the equations of motion.
#[derive(Debug, Clone, Copy)]
pub struct Eval {
    /// q̈.
    pub qdd: [f64; N],
    /// The forces.
    pub forces: Forces,
    /// The kinematics at this state.
    pub kin: Kin,
    /// Floor acceleration used.
    pub accel: FloorAccel,
}

/// Static preloads of the initial state (Eqs. 53–66 and this project's seat back).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preloads {
    /// M^(0) of the six joints (lb·in); M_2,3 and M_2,4 are zero per Eq. 53 and the text.
    pub muscle: [f64; 6],
    /// Seat-back moment at rest (lb·in).
    pub back: f64,
    /// P_0C (lb), Eq. 65.
    pub p0c: f64,
    /// M_0C (lb·in), Eq. 66.
    pub m0c: f64,
    /// α of Eq. 21 (rad).
    pub alpha: f64,
    /// R_y3^(0), R_x3^(0) (lb).
    pub ry3: f64,
    /// See `ry3`.
    pub rx3: f64,
    /// Static seat element forces (lb).
    pub seat: [f64; 3],
    /// True when the feet reach the floor (Eq. 58).
    pub feet_on_floor: bool,
}

/// The model: parameters, scenario, and everything derived from them once.
#[derive(Debug, Clone)]
pub struct Model {
    params: SeatParams,
    scenario: Scenario,
    geom: Geom,
    masses: [f64; NP],
    mass_table: [[f64; N]; N],
    q0: [f64; N],
    pre: Preloads,
    laws: SeatLaws,
    /// Initial pelvis height above the pan (in).
    h0: f64,
    /// Initial foot x (in).
    x03: f64,
    /// Initial x5 − x_H (in).
    harness0: f64,
    /// Spectral radius of the linearized equations at rest (1/s).
    rho: f64,
    /// Largest stable predictor–corrector step (s) when the stiff dampers
    /// are linearized ([`DamperIntegration::Linearized`]).
    dt_stable_linearized: f64,
    /// How the predictor–corrector treats the stiff dampers.
    damper_integration: DamperIntegration,
    /// The velocity that sets the seat friction coefficient (Eqs. 22–23).
    friction_slip: FrictionSlip,
    /// The thigh angle of the cushion moment (Eq. 21).
    cushion_angle: CushionAngle,
}

/// The angle of the cushion moment M_C = K P_C (angle + α) of Eq. 21.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CushionAngle {
    /// Eq. 21 as printed: θ₂, the thigh's angle below the floor's horizontal
    /// (the text: M_C "depends on the angle θ₂").
    #[default]
    Thigh,
    /// θ₂ − θ_S, the thigh's angle to the (pitched) seat pan: the same at
    /// θ_S = 0, and unchanged when seat and passenger pitch together.
    ThighToPan,
}

/// The velocity whose sign and size set the seat friction coefficient μ_S
/// of Eqs. 22–23 (μ_S = the velocity in in/s, clamped to ±U). Either way
/// the friction force μ_S P_C acts at the thigh's contact point on the pan,
/// directly under m1: the force at m1 plus the couple μ_S P_C (L_B + δ)
/// sin(θ_B + θ_S) on the thigh of the report's Eq. 9.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrictionSlip {
    /// Eq. 22 as printed: ẋ₁ − ẋ_S, the pelvis's horizontal velocity
    /// relative to the seat anchor.
    #[default]
    PelvisVelocity,
    /// The slip of the contact point along the pan, (L_B+δ)˙ cos(θ_B+θ_S) −
    /// (L_B+δ) sin(θ_B+θ_S)(θ̇_B + θ̇₂): it differs from Eq. 22 by the
    /// thigh's rotation and guarantees that the friction dissipates.
    ContactPoint,
}

/// How the predictor–corrector treats the velocity-proportional elements
/// that make the equations stiff: the foot–floor damper of Eqs. 24–25 (and
/// the foot's stick spring), and the seat dampers CAX2, CAY2F, CAY2R of
/// Eqs. 49–52. Dormand–Prince always integrates them explicitly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DamperIntegration {
    /// Linearized implicitly inside the report's predictor–corrector (a
    /// Rosenbrock-W correction of Eqs. 1–4, second order and L-stable for
    /// those dampers; exactly Eqs. 1–4 whenever none of them acts, e.g.
    /// while the feet are off the floor). The stable step is then set by the
    /// rest of the model. See `docs/model.md`, "Integration".
    #[default]
    Linearized,
    /// Eqs. 1–4 as printed, every force explicit; the step is capped by the
    /// fastest damper (the foot: about 78 µs).
    Explicit,
}

/// Slots of [`Dampers`]: foot vertical, foot horizontal, load limiter,
/// front legs, rear legs.
pub(crate) const N_DAMPERS: usize = 5;

/// The stiff dampers at one state, linearized: slot k exerts the force
/// −c_k (J_k · q̇) along its rate J_k q̇ (c_k = 0: inactive). Rows are
/// given for every slot whether it acts or not.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Dampers {
    /// Damping coefficients (lb·s/in), 0 where inactive.
    pub(crate) c: [f64; N_DAMPERS],
    /// ∂(rate)/∂q̇ of each slot.
    pub(crate) rows: [[f64; N]; N_DAMPERS],
    /// Ratchet: the seat elements held by the no-unloading constraint.
    pub(crate) locked: [bool; 3],
    /// Rows of the seat deformations on (θ_S, x_S, y_S) (the ratchet's constraints).
    pub(crate) seat_rows: [[f64; 3]; 3],
}

impl Model {
    /// Builds the model and its static initial state.
    pub fn new(params: SeatParams, scenario: Scenario) -> Result<Model, ModelError> {
        params.validate()?;
        scenario.validate(&params)?;
        let g = G_IN_S2;
        let mut masses = [0.0; NP];
        masses[0] = params.ws / g;
        for i in 1..=8 {
            masses[i] = params.w[i] / g;
        }
        let mut l = [0.0; 9];
        l[2..=8].copy_from_slice(&params.el[2..=8]);
        let geom = Geom {
            lb: params.elb,
            l,
            c1: params.c1,
            c2: params.c2,
        };
        let mass_table = kin::mass_table(&masses);

        // Initial posture (Eq. 58 puts the feet on the floor if they reach it).
        let mut q0 = [0.0; N];
        q0[YS] = params.ysi;
        q0[TB] = params.thbi;
        q0[T2] = params.th2i;
        q0[T4] = params.th4i;
        q0[T5] = params.th5i;
        q0[T6] = params.th6i;
        q0[T7] = params.th7i;
        q0[T8] = params.th8i;
        let x = (params.ysi + params.elb * params.thbi.sin() - params.el[2] * params.th2i.sin())
            / params.el[3];
        let feet_on_floor = x < 1.0;
        if x <= 0.0 {
            return Err(ModelError::Posture(format!(
                "the knee is at or below the floor (Eq. 58 gives sin θ3 = {x:.3})"
            )));
        }
        q0[T3] = if feet_on_floor {
            x.asin()
        } else {
            std::f64::consts::FRAC_PI_2
        };
        let h0 = params.elb * params.thbi.sin();

        let mut model = Model {
            laws: SeatLaws {
                ra: scenario.load_limiter.lbf(&params),
                kx1: scenario.load_limiter.lbf(&params) / params.xse,
                kx2: params.cax2,
                fx0: 0.0,
                rb: params.rb,
                kf1: params.rb / params.yppse,
                kf2: params.cay2f,
                ff0: 0.0,
                re: params.re,
                kr1: params.re / params.ypse,
                kr2: params.cay2r,
                kr3: params.cay3r,
                fr0: 0.0,
            },
            params,
            scenario,
            geom,
            masses,
            mass_table,
            q0,
            pre: Preloads {
                muscle: [0.0; 6],
                back: 0.0,
                p0c: 0.0,
                m0c: 0.0,
                alpha: 0.0,
                ry3: 0.0,
                rx3: 0.0,
                seat: [0.0; 3],
                feet_on_floor,
            },
            h0,
            x03: 0.0,
            harness0: 0.0,
            rho: 0.0,
            dt_stable_linearized: 0.0,
            damper_integration: DamperIntegration::default(),
            friction_slip: FrictionSlip::default(),
            cushion_angle: CushionAngle::default(),
        };
        let kin0 = Kin::new(&model.geom, &q0, &[0.0; N]);
        model.x03 = kin0.pos[3][0];
        model.harness0 = kin0.pos[5][0] - q0[XS] - model.params.dee * q0[TS].sin();
        model.solve_preloads(&kin0)?;
        model.stable_steps()?;
        Ok(model)
    }

    /// The stable steps of the explicit integrators, from the equations
    /// linearized at rest.
    fn stable_steps(&mut self) -> Result<(), ModelError> {
        // The fastest mode bounds an explicit integrator's stable step. The
        // ratchet's kink at rest spoils a linearization, so take the
        // elastic–plastic twin (same springs and dampers).
        let mut twin = self.clone();
        twin.scenario.seat_law = SeatLaw::ElasticPlastic;
        self.rho = twin
            .linearized_eigenvalues()?
            .iter()
            .map(|(re, im)| re.hypot(*im))
            .fold(0.0, f64::max);
        // With the stiff dampers linearized, the explicit part of the
        // predictor–corrector sees the model without them.
        twin.params.footc = 0.0;
        twin.laws.kx2 = 0.0;
        twin.laws.kf2 = 0.0;
        twin.laws.kr2 = 0.0;
        self.dt_stable_linearized = heun_stable_step(&twin.linearized_eigenvalues()?);
        Ok(())
    }

    /// The same model with another treatment of the stiff dampers.
    pub fn with_damper_integration(mut self, how: DamperIntegration) -> Model {
        self.damper_integration = how;
        self
    }

    /// How the predictor–corrector treats the stiff dampers.
    pub fn damper_integration(&self) -> DamperIntegration {
        self.damper_integration
    }

    /// The same model with another velocity for the seat friction's
    /// coefficient (Eqs. 22–23).
    pub fn with_friction_slip(mut self, slip: FrictionSlip) -> Model {
        if slip != self.friction_slip {
            self.friction_slip = slip;
            // The friction's linear range damps the seat at rest: the stable
            // steps depend on the measure. They were computed once already,
            // so the linearization cannot fail now; if it did, keep them.
            let mut copy = self.clone();
            if copy.stable_steps().is_ok() {
                self = copy;
            }
        }
        self
    }

    /// The velocity that sets the seat friction coefficient.
    pub fn friction_slip(&self) -> FrictionSlip {
        self.friction_slip
    }

    /// The same model with another angle in the cushion moment (Eq. 21).
    /// The initial state is the same: α is defined at θ_S = 0.
    pub fn with_cushion_angle(mut self, angle: CushionAngle) -> Model {
        self.cushion_angle = angle;
        self
    }

    /// The angle of the cushion moment.
    pub fn cushion_angle(&self) -> CushionAngle {
        self.cushion_angle
    }

    /// Largest stable predictor–corrector step (s) when the stiff dampers are
    /// linearized: from the eigenvalues at rest of the model without them,
    /// with a 10 % margin inside the stability region of Eqs. 1–4.
    pub fn stable_step_linearized_s(&self) -> f64 {
        self.dt_stable_linearized
    }

    /// Cholesky factor of the mass matrix at the kinematic state `kin`.
    pub(crate) fn factor(&self, kin: &Kin) -> Option<kin::Chol> {
        kin::Chol::new(&kin::mass_matrix(&self.mass_table, self.params.eyes, kin))
    }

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
        let sd = self.seat_deformations(q, qd);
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

    /// Static equilibrium at the initial posture (Eqs. 53–66): every unknown
    /// preload is solved from the generalized equations at rest, in the order
    /// the report gives them.
    fn solve_preloads(&mut self, kin0: &Kin) -> Result<(), ModelError> {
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

    /// Spectral radius of the equations linearized at rest (1/s): explicit
    /// steps are capped at a method-dependent multiple of its inverse.
    pub fn spectral_radius(&self) -> f64 {
        self.rho
    }

    /// The parameters.
    pub fn params(&self) -> &SeatParams {
        &self.params
    }
    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// The static preloads of the initial state.
    pub fn preloads(&self) -> &Preloads {
        &self.pre
    }
    /// The seat's force–deflection laws (with the static loads filled in).
    pub fn seat_laws(&self) -> &SeatLaws {
        &self.laws
    }
    /// Initial generalized coordinates.
    pub fn q0(&self) -> [f64; N] {
        self.q0
    }
    /// Kinematic constants.
    pub fn geom(&self) -> &Geom {
        &self.geom
    }
    /// Point masses (lb·s²/in): seat C.G., then masses 1…8.
    pub fn masses(&self) -> &[f64; NP] {
        &self.masses
    }
    /// Initial x of the foot (in).
    pub fn x03(&self) -> f64 {
        self.x03
    }

    /// Floor acceleration for a pulse value in G (deceleration magnitude).
    pub fn floor_accel(&self, pulse_g: f64) -> FloorAccel {
        let ax = -pulse_g * G_IN_S2;
        FloorAccel {
            ax,
            ay: -self.scenario.quo * ax,
        }
    }

    /// Seat deformations, their rates, and their Jacobian rows on (θ_S, x_S, y_S)
    /// with the velocity-product terms: the legs are vertical, the seat is a
    /// rigid body down to the floor at a depth YSI below A (docs/model.md).
    pub fn seat_deformations(&self, q: &[f64; N], qd: &[f64; N]) -> SeatDef {
        self.seat_deformations_trig(q, qd, q[TS].sin_cos())
    }

    fn seat_deformations_trig(&self, q: &[f64; N], qd: &[f64; N], (s, c): (f64, f64)) -> SeatDef {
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

    /// The report's no-unloading rule as a unilateral constraint: for each
    /// seat element at rest (ṡ ≈ 0) the acceleration s̈ must not be negative;
    /// the element's force drops below its law by μ ≥ 0 where it holds.
    fn ratchet(&self, chol: &kin::Chol, sd: &SeatDef, qdd: &mut [f64; N], fr: &mut Forces) {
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

    /// The mass matrix at q (for tests and diagnostics).
    pub fn mass_matrix(&self, q: &[f64; N]) -> [[f64; N]; N] {
        let kin = Kin::new(&self.geom, q, &[0.0; N]);
        kin::mass_matrix(&self.mass_table, self.params.eyes, &kin)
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
fn heun_stable_step(eigs: &[(f64, f64)]) -> f64 {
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

/// Gaussian elimination with partial pivoting on the leading m×m block (m ≤ 3).
fn solve_small(mut a: [[f64; 3]; 3], mut b: [f64; 3], m: usize) -> Option<[f64; 3]> {
    for col in 0..m {
        let piv = (col..m).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..m {
            let f = a[row][col] / a[col][col];
            for k in col..m {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..m).rev() {
        let mut s = b[row];
        for k in row + 1..m {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    Some(x)
}

/// Solves the 3×3 linear complementarity problem w = b + A μ ≥ 0, μ ≥ 0,
/// wᵀμ = 0 over the candidate indices (others have μ = 0) by enumerating
/// active sets; A is symmetric positive definite so the solution is unique.
fn solve_lcp(a: &[[f64; 3]; 3], b: &[f64; 3], cand: &[usize]) -> Option<[f64; 3]> {
    let n = cand.len();
    // The likeliest active set first: the candidates that would go negative.
    let guess: u32 = (0..n).filter(|&i| b[cand[i]] < 0.0).map(|i| 1 << i).sum();
    let order = std::iter::once(guess).chain((0u32..(1 << n)).filter(move |&m| m != guess));
    for mask in order {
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
            let Some(sol) = solve_small(mat, rhs, m) else {
                continue;
            };
            for (r, &i) in act.iter().enumerate() {
                mu[i] = sol[r];
            }
            if act.iter().any(|&i| mu[i] < -1e-12) {
                continue;
            }
        }
        let ok = cand.iter().all(|&i| {
            let w: f64 = b[i] + (0..3).map(|j| a[i][j] * mu[j]).sum::<f64>();
            act.contains(&i) || w >= -1e-9 * (1.0 + b[i].abs())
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
