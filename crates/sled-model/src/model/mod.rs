//! The equations of motion: `M(q) q̈ = Q(t, q, q̇)` assembled from the
//! kinematics ([`crate::kin`]) and the force elements ([`crate::forces`])
//! through virtual work, the static initial state (Eqs. 53–66), and the
//! seat routine (ratchet or elastic–plastic).

mod eval;
mod ratchet;
mod statics;

pub use eval::SeatDef;
use statics::heun_stable_step;

use crate::error::ModelError;
use crate::forces::{self, SeatLaws};
use crate::kin::{self, Geom, Kin, N, NP, T2, T3, T4, T5, T6, T7, T8, TB, TS, XS, YS};
use crate::params::{G_IN_S2, Scenario, SeatLaw, SeatParams};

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
}
