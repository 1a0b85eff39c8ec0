//! Time integration: the report's predictor–corrector (Eqs. 1–4) with its
//! accuracy test and step halving/doubling, and an independent adaptive
//! Dormand–Prince 5(4) method that ends its steps on the model's switching
//! events (belt and harness engagement, lift-off, stick/slip, joint stops,
//! seat yield, ratchet stops).
//!
//! Both advance an explicit [`IntState`] to a target time under a floor
//! acceleration given as a function of time; neither reads a clock.

use crate::error::ModelError;
use crate::kin::{Chol, N, TS, XS, YS};
use crate::model::{
    DamperIntegration, Dampers, Eval, FloorAccel, Forces, History, Model, N_DAMPERS,
};

/// Which integrator, with its accuracy settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// The report's predictor–corrector (Eqs. 1–4). After each step the
    /// accuracy test SUMS = Σ |q_{n+1} − q'_{n+1}| (in and rad, the
    /// corrector's change to the predicted coordinates) is compared with
    /// TEST1 (halve Δt and redo, down to DTI) and TEST2 (double Δt next).
    PredictorCorrector {
        /// TEST1: upper limit of SUMS.
        test1: f64,
        /// TEST2: lower limit of SUMS below which Δt doubles.
        test2: f64,
        /// DTI: smallest time increment (s).
        dti_s: f64,
        /// Largest time increment (s).
        dt_max_s: f64,
    },
    /// Dormand–Prince 5(4) with PI-free elementary step control, FSAL, and
    /// event location: a step that crosses a switching event is cut back to
    /// end just past it.
    DormandPrince {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance on coordinates (in, rad); velocities get
        /// `atol / 0.01 s`.
        atol: f64,
        /// Largest step (s).
        dt_max_s: f64,
    },
}

impl Method {
    /// The report's method with this project's default limits.
    pub const fn predictor_corrector() -> Method {
        Method::PredictorCorrector {
            test1: 1e-6,
            test2: 1e-6 / 16.0,
            dti_s: 1e-8,
            dt_max_s: 5e-4,
        }
    }
    /// Dormand–Prince with default tolerances.
    pub const fn dormand_prince() -> Method {
        Method::DormandPrince {
            rtol: 1e-5,
            atol: 1e-6,
            dt_max_s: 5e-4,
        }
    }
    fn dt_max(&self) -> f64 {
        match *self {
            Method::PredictorCorrector { dt_max_s, .. }
            | Method::DormandPrince { dt_max_s, .. } => dt_max_s,
        }
    }
    /// Stable step × spectral radius: inside the real-axis stability limit
    /// (2 for the predictor–corrector, 3.3 for Dormand–Prince) with margin,
    /// and small enough that the weak growth of lightly damped fast modes
    /// stays below round-off over seconds.
    fn stability_factor(&self) -> f64 {
        match self {
            Method::PredictorCorrector { .. } => 1.8,
            Method::DormandPrince { .. } => 2.5,
        }
    }
}

impl Default for Method {
    fn default() -> Method {
        Method::predictor_corrector()
    }
}

/// Counters of the work done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected (redone) steps.
    pub rejected: u64,
    /// Evaluations of the equations of motion.
    pub evals: u64,
    /// Dormand–Prince steps cut back to end on a switching event.
    pub event_cuts: u64,
}

/// The integrated state, with what the integrator keeps between steps.
#[derive(Debug, Clone)]
pub struct IntState {
    /// Time (s).
    pub t: f64,
    /// Generalized coordinates.
    pub q: [f64; N],
    /// Their rates.
    pub qd: [f64; N],
    /// Plastic offsets.
    pub hist: History,
    /// Step proposal (s).
    pub dt: f64,
    /// The equations of motion evaluated at (t, q, q̇).
    pub eval: Eval,
    /// Work counters.
    pub stats: Stats,
    /// Time at which the front legs reached YPPSC ("seat failed").
    pub seat_failed_s: Option<f64>,
    /// The last accepted time increment (s): Table I's DT.
    pub dt_last_s: f64,
    /// Dormand–Prince: error norm of the last accepted step (PI control).
    err_prev: f64,
    /// The factor of M(q) at the coordinates it was computed for (M depends
    /// on q only), kept by the predictor–corrector for the next step; its
    /// q is NaN until one is stored.
    factor: Box<([f64; N], Chol)>,
    /// Where the predictor's evaluation factors M (its content is not reused).
    scratch: Box<([f64; N], Chol)>,
}

impl IntState {
    /// The model's initial state at time `t0`.
    pub fn initial(model: &Model, t0: f64, accel: FloorAccel) -> Result<IntState, ModelError> {
        let q = model.q0();
        let qd = [0.0; N];
        let hist = History::default();
        let eval = model.eval(t0, &q, &qd, &hist, accel)?;
        Ok(IntState {
            t: t0,
            q,
            qd,
            hist,
            dt: 2e-5,
            eval,
            stats: Stats {
                evals: 1,
                ..Stats::default()
            },
            seat_failed_s: None,
            dt_last_s: 0.0,
            err_prev: 1e-4,
            factor: Box::new(([f64::NAN; N], Chol::placeholder())),
            scratch: Box::new(([f64::NAN; N], Chol::placeholder())),
        })
    }

    /// The forces at the current state.
    pub fn forces(&self) -> &Forces {
        &self.eval.forces
    }
}

const NEV: usize = 19;
/// Steps that cross an event are cut back until they end this close past it (s).
const EVENT_DT: f64 = 1e-6;

/// Switching functions of the model: each changes sign where a force law
/// changes branch.
fn events(f: &Forces, model: &Model) -> [f64; NEV] {
    let p = model.params();
    let mut e = [0.0; NEV];
    let slack = model.scenario().belt_slack_in;
    // Belt engagement uses δ − S_B; δ is not in Forces, rebuild from pelvis geometry.
    let r = f.pelvis_height.hypot(f.pelvis_along);
    e[0] = r - model.geom().lb - slack;
    e[1] = f.harness_stretch;
    e[2] = f.pc_trial;
    e[3] = f.foot.ry_trial;
    e[4] = f.foot.stick_margin;
    let a = f.joint_angle;
    e[5] = 0.2 - a[0];
    e[6] = a[1] - 1.1;
    e[7] = a[2];
    e[8] = a[2] - 0.3;
    e[9] = a[3];
    e[10] = a[3] - 1.2;
    e[11] = a[4] - 3.2;
    e[12] = 0.2 - a[5];
    e[13] = if p.kback > 0.0 {
        model.preloads().back / p.kback - f.back_angle
    } else {
        1.0
    };
    e[14] = f.slip_ips.abs() - p.u;
    for k in 0..3 {
        e[15 + k] = f.seat_limit[k] - f.seat_trial[k].abs();
    }
    e[18] = p.yppsc - f.seat_def[1];
    e
}

/// Advances `st` to exactly `t_end`. `accel(t)` gives the floor acceleration;
/// steps also end on every time in `breaks` (kinks of the input). `on_step`
/// sees every accepted step. Stops early, with `seat_failed_s` set, if the
/// front legs collapse.
pub fn advance_to<F, C>(
    model: &Model,
    method: &Method,
    st: &mut IntState,
    t_end: f64,
    accel: &F,
    breaks: &[f64],
    on_step: &mut C,
) -> Result<(), ModelError>
where
    F: Fn(f64) -> FloorAccel,
    C: FnMut(&IntState),
{
    let rho = model.spectral_radius();
    let linearized = matches!(method, Method::PredictorCorrector { .. })
        && model.damper_integration() == DamperIntegration::Linearized;
    let dt_max = if linearized {
        method.dt_max().min(model.stable_step_linearized_s())
    } else if rho > 0.0 {
        method.dt_max().min(method.stability_factor() / rho)
    } else {
        method.dt_max()
    };
    while st.t < t_end && st.seat_failed_s.is_none() {
        let mut limit = t_end;
        for &b in breaks {
            if b > st.t + 1e-12 && b < limit {
                limit = b;
            }
        }
        let h_cap = (limit - st.t).min(dt_max);
        match *method {
            Method::PredictorCorrector {
                test1,
                test2,
                dti_s,
                ..
            } => pc_step(
                model,
                st,
                h_cap,
                dt_max,
                accel,
                PcTest {
                    test1,
                    test2,
                    dti: dti_s,
                },
                linearized,
            )?,
            Method::DormandPrince { rtol, atol, .. } => {
                dp_step(model, st, h_cap, accel, rtol, atol)?
            }
        }
        // Snap to the limit against round-off.
        if (limit - st.t).abs() < 1e-12 {
            st.t = limit;
        }
        commit(model, st, accel)?;
        on_step(st);
    }
    Ok(())
}

/// End-of-step bookkeeping: plastic offsets, the ratchet's velocity
/// projection, and the collapse test.
fn commit<F: Fn(f64) -> FloorAccel>(
    model: &Model,
    st: &mut IntState,
    accel: &F,
) -> Result<(), ModelError> {
    st.hist.plastic = st.eval.forces.plastic_after;
    if model.ratchet_project(&st.q, &mut st.qd)? {
        st.eval = model.eval(st.t, &st.q, &st.qd, &st.hist, accel(st.t))?;
        st.stats.evals += 1;
    }
    if st.eval.forces.seat_def[1] >= model.params().yppsc {
        st.seat_failed_s = Some(st.t);
    }
    if st.q.iter().chain(st.qd.iter()).any(|v| !v.is_finite()) {
        return Err(ModelError::Integration {
            t_s: st.t,
            reason: "non-finite state".into(),
        });
    }
    Ok(())
}

/// The accuracy test of the predictor–corrector (TEST1, TEST2, DTI).
#[derive(Debug, Clone, Copy)]
struct PcTest {
    test1: f64,
    test2: f64,
    dti: f64,
}

/// γ of the two-stage Rosenbrock-W method ROS2 (Verwer, Spee, Blom and
/// Hundsdorfer 1999). Both roots of γ² − 2γ + ½ = 0 make its stability
/// function R(z) = (1 + (1 − 2γ)z + (γ² − 2γ + ½)z²)/(1 − γz)² vanish at
/// infinity (L-stable); the smaller, 1 − 1/√2, is also A-stable and has
/// the smaller error constant (about 30 times smaller on the foot damper at
/// steps of 2–4 times its time constant m/c), so it is used here.
const GAMMA: f64 = 1.0 - std::f64::consts::FRAC_1_SQRT_2;

/// The stiff dampers of one step, linearized: the map
/// x ↦ (I + γh P M⁻¹ JᵀCJ)⁻¹ x, with J the active damper rows, C their
/// coefficients, and P the projection that keeps the ratchet's locked seat
/// elements locked. By Woodbury it costs one small solve:
/// (C⁻¹ + γh J P M⁻¹ Jᵀ) λ = J x, result x − γh P M⁻¹ Jᵀ λ.
struct WOp {
    m: usize,
    c: [f64; N_DAMPERS],
    rows: [[f64; N]; N_DAMPERS],
    /// P M⁻¹ J_kᵀ.
    pj: [[f64; N]; N_DAMPERS],
    /// J P M⁻¹ Jᵀ.
    jpj: [[f64; N_DAMPERS]; N_DAMPERS],
}

impl WOp {
    /// `None` when no damper acts.
    fn new(chol: &Chol, d: &Dampers) -> Option<WOp> {
        let mut w = WOp {
            m: 0,
            c: [0.0; N_DAMPERS],
            rows: [[0.0; N]; N_DAMPERS],
            pj: [[0.0; N]; N_DAMPERS],
            jpj: [[0.0; N_DAMPERS]; N_DAMPERS],
        };
        for k in 0..N_DAMPERS {
            if d.c[k] > 0.0 {
                w.c[w.m] = d.c[k];
                w.rows[w.m] = d.rows[k];
                w.m += 1;
            }
        }
        if w.m == 0 {
            return None;
        }
        // Locked seat elements: P v = v − M⁻¹G_aᵀ (G_a M⁻¹ G_aᵀ)⁻¹ G_a v for
        // v = M⁻¹Jᵀ. G touches only (θ_S, x_S, y_S), so G_a M⁻¹ G_aᵀ comes
        // from the seat block of M⁻¹ and each damper costs one more solve.
        let mut ga = [[0.0; 3]; 3];
        let mut na = 0;
        for k in 0..3 {
            if d.locked[k] {
                ga[na] = d.seat_rows[k];
                na += 1;
            }
        }
        let mut ag = [[0.0; N_DAMPERS]; N_DAMPERS];
        if na > 0 {
            let wss = chol.seat_block_inverse();
            for i in 0..na {
                for j in 0..na {
                    ag[i][j] = (0..3)
                        .map(|r| ga[i][r] * (0..3).map(|c| wss[r][c] * ga[j][c]).sum::<f64>())
                        .sum();
                }
            }
        }
        for k in 0..w.m {
            let mut u = chol.solve(&w.rows[k]);
            if na > 0 {
                let mut r = [0.0; N_DAMPERS];
                for i in 0..na {
                    r[i] = ga[i][0] * u[TS] + ga[i][1] * u[XS] + ga[i][2] * u[YS];
                }
                let z = crate::kin::solve_pivoted(ag, r, na)?;
                let mut gz = [0.0; N];
                for i in 0..na {
                    gz[TS] += ga[i][0] * z[i];
                    gz[XS] += ga[i][1] * z[i];
                    gz[YS] += ga[i][2] * z[i];
                }
                let corr = chol.solve(&gz);
                for (uj, cj) in u.iter_mut().zip(&corr) {
                    *uj -= cj;
                }
            }
            w.pj[k] = u;
        }
        for a in 0..w.m {
            for b in 0..w.m {
                w.jpj[a][b] = dot(&w.rows[a], &w.pj[b]);
            }
        }
        Some(w)
    }

    /// (I + gh P M⁻¹ JᵀCJ)⁻¹ x.
    fn apply(&self, gh: f64, x: &[f64; N]) -> [f64; N] {
        let m = self.m;
        let mut s = [[0.0; N_DAMPERS]; N_DAMPERS];
        let mut rhs = [0.0; N_DAMPERS];
        for a in 0..m {
            for b in 0..m {
                s[a][b] = gh * self.jpj[a][b];
            }
            s[a][a] += 1.0 / self.c[a];
            rhs[a] = dot(&self.rows[a], x);
        }
        let mut out = *x;
        // C⁻¹ + gh J P M⁻¹ Jᵀ is symmetric positive definite: the solve
        // cannot fail for finite inputs; if it did, leave x unchanged.
        if let Some(lam) = crate::kin::solve_pivoted(s, rhs, m) {
            for k in 0..m {
                for (o, p) in out.iter_mut().zip(&self.pj[k]) {
                    *o -= gh * lam[k] * p;
                }
            }
        }
        out
    }
}

fn dot(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The factor of M at the start of the step: the one kept with the last
/// accepted evaluation when it is for these q, else computed once into `made`.
fn factor_at_start<'a>(
    model: &Model,
    st: &'a IntState,
    made: &'a mut Option<Chol>,
) -> Result<&'a Chol, ModelError> {
    if st.factor.0 == st.q {
        return Ok(&st.factor.1);
    }
    if made.is_none() {
        *made = model.factor(&st.eval.kin);
    }
    made.as_ref().ok_or(ModelError::Singular { t_s: st.t })
}

/// One step of the report's predictor–corrector (Eqs. 1–4) with its
/// accuracy test. With `linearized`, the stiff dampers acting at the start
/// of the step (or at its predicted end) are taken implicitly by the
/// Rosenbrock-W correction [`WOp`]: with W = (I + γh P M⁻¹JᵀCJ)⁻¹,
///
///   ã₀ = W q̈ₙ,  q′ = qₙ + q̇ₙh + ½ã₀h²,  q̇′ = q̇ₙ + ã₀h         (Eqs. 1–2 with ã₀)
///   k₂ = W (q̈(q′, q̇′) − 2ã₀)
///   q̇ₙ₊₁ = q̇ₙ + h(3/2 ã₀ + 1/2 k₂),  qₙ₊₁ = qₙ + q̇ₙh + h²(4ã₀ + k₂)/6
///
/// (ROS2 in the velocities, second order for any W, L-stable for the
/// dampers; with W = I it is exactly Eqs. 3–4, and it is run as Eqs. 3–4
/// whenever no stiff damper acts).
#[allow(clippy::too_many_arguments)]
fn pc_step<F: Fn(f64) -> FloorAccel>(
    model: &Model,
    st: &mut IntState,
    h_cap: f64,
    dt_max: f64,
    accel: &F,
    test: PcTest,
    linearized: bool,
) -> Result<(), ModelError> {
    let h_nom = st.dt.min(dt_max);
    let mut h = h_nom.min(h_cap);
    let mut halved = false;
    let a0 = st.eval.qdd;
    let damp0 = linearized.then(|| model.dampers(&st.eval, &st.q, &st.qd));
    // The factor of the last accepted evaluation if it is for these q (it
    // is borrowed, not copied: 1.2 KB), else made once when W needs it.
    let mut made: Option<Chol> = None;
    let mut w = match &damp0 {
        Some(d) if d.c.iter().any(|&c| c > 0.0) => {
            WOp::new(factor_at_start(model, st, &mut made)?, d)
        }
        _ => None,
    };
    let mut widened = false;
    loop {
        let at0 = match &w {
            Some(w) => w.apply(GAMMA * h, &a0),
            None => a0,
        };
        // Eqs. 1–2 (Eq. 1 prints q̇ where q̈ is meant).
        let mut qp = [0.0; N];
        let mut qdp = [0.0; N];
        for i in 0..N {
            qp[i] = st.q[i] + st.qd[i] * h + 0.5 * at0[i] * h * h;
            qdp[i] = st.qd[i] + at0[i] * h;
        }
        let t1 = st.t + h;
        // The predictor's factor goes to a scratch slot (no clearing of a
        // fresh 1.2 KB factor at every evaluation).
        let e1 = model.eval_factored(t1, &qp, &qdp, &st.hist, accel(t1), Some(&mut *st.scratch))?;
        st.stats.evals += 1;
        // A damper that engages during the step (a foot touching down, a
        // foot starting to stick) joins W, and the step is redone once.
        if let Some(d0) = &damp0
            && !widened
        {
            let d1 = model.dampers(&e1, &qp, &qdp);
            if (0..N_DAMPERS).any(|k| d1.c[k] > 0.0 && d0.c[k] == 0.0) {
                let mut merged = *d0;
                for k in 0..N_DAMPERS {
                    merged.c[k] = d0.c[k].max(d1.c[k]);
                }
                w = WOp::new(factor_at_start(model, st, &mut made)?, &merged);
                widened = true;
                continue;
            }
        }
        // Eqs. 3–4, or their W form.
        let mut q1 = [0.0; N];
        let mut qd1 = [0.0; N];
        let mut sums = 0.0;
        match &w {
            None => {
                for i in 0..N {
                    q1[i] = st.q[i] + st.qd[i] * h + (2.0 * a0[i] + e1.qdd[i]) * h * h / 6.0;
                    qd1[i] = st.qd[i] + 0.5 * (a0[i] + e1.qdd[i]) * h;
                    sums += (q1[i] - qp[i]).abs();
                }
            }
            Some(w) => {
                let mut x = [0.0; N];
                for i in 0..N {
                    x[i] = e1.qdd[i] - 2.0 * at0[i];
                }
                let k2 = w.apply(GAMMA * h, &x);
                for i in 0..N {
                    q1[i] = st.q[i] + st.qd[i] * h + (4.0 * at0[i] + k2[i]) * h * h / 6.0;
                    qd1[i] = st.qd[i] + h * (1.5 * at0[i] + 0.5 * k2[i]);
                    sums += (q1[i] - qp[i]).abs();
                }
            }
        }
        if !sums.is_finite() || (sums > test.test1 && h > test.dti) {
            h = (h * 0.5).max(test.dti);
            halved = true;
            st.stats.rejected += 1;
            continue;
        }
        let keep = linearized.then_some(&mut *st.factor);
        let e2 = model.eval_factored(t1, &q1, &qd1, &st.hist, accel(t1), keep)?;
        st.stats.evals += 1;
        st.t = t1;
        st.q = q1;
        st.qd = qd1;
        st.eval = e2;
        st.stats.steps += 1;
        st.dt_last_s = h;
        // A step shortened only to land on a break keeps the nominal increment.
        let base = if halved { h } else { h_nom };
        st.dt = if sums < test.test2 { 2.0 * base } else { base }.min(dt_max);
        return Ok(());
    }
}

// Dormand–Prince 5(4) coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

type Y = [f64; 2 * N];

fn deriv(e: &Eval, qd: &[f64; N]) -> Y {
    let mut k = [0.0; 2 * N];
    k[..N].copy_from_slice(qd);
    k[N..].copy_from_slice(&e.qdd);
    k
}

fn split(y: &Y) -> ([f64; N], [f64; N]) {
    let mut q = [0.0; N];
    let mut qd = [0.0; N];
    q.copy_from_slice(&y[..N]);
    qd.copy_from_slice(&y[N..]);
    (q, qd)
}

fn combo(y0: &Y, h: f64, terms: &[(f64, &Y)]) -> Y {
    let mut out = *y0;
    for (c, k) in terms {
        if *c != 0.0 {
            for i in 0..2 * N {
                out[i] += h * c * k[i];
            }
        }
    }
    out
}

fn dp_step<F: Fn(f64) -> FloorAccel>(
    model: &Model,
    st: &mut IntState,
    h_cap: f64,
    accel: &F,
    rtol: f64,
    atol: f64,
) -> Result<(), ModelError> {
    let mut y0 = [0.0; 2 * N];
    y0[..N].copy_from_slice(&st.q);
    y0[N..].copy_from_slice(&st.qd);
    let k1 = deriv(&st.eval, &st.qd);
    let ev0 = events(&st.eval.forces, model);
    let h_nom = st.dt;
    let mut h = h_nom.min(h_cap);
    let mut cut = false;
    let hmin = 1e-12;
    let stage = |t: f64, y: &Y, st_hist: &History| -> Result<(Eval, Y), ModelError> {
        let (q, qd) = split(y);
        let e = model.eval(t, &q, &qd, st_hist, accel(t))?;
        let k = deriv(&e, &qd);
        Ok((e, k))
    };
    loop {
        let t = st.t;
        let hist = st.hist;
        let (_, k2) = stage(t + C2 * h, &combo(&y0, h, &[(A21, &k1)]), &hist)?;
        let (_, k3) = stage(t + C3 * h, &combo(&y0, h, &[(A31, &k1), (A32, &k2)]), &hist)?;
        let (_, k4) = stage(
            t + C4 * h,
            &combo(&y0, h, &[(A41, &k1), (A42, &k2), (A43, &k3)]),
            &hist,
        )?;
        let (_, k5) = stage(
            t + C5 * h,
            &combo(&y0, h, &[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
            &hist,
        )?;
        let (_, k6) = stage(
            t + h,
            &combo(
                &y0,
                h,
                &[(A61, &k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
            ),
            &hist,
        )?;
        let y1 = combo(
            &y0,
            h,
            &[(B1, &k1), (B3, &k3), (B4, &k4), (B5, &k5), (B6, &k6)],
        );
        let (e7, k7) = stage(t + h, &y1, &hist)?;
        st.stats.evals += 6;
        // Error estimate.
        let mut acc = 0.0;
        for i in 0..2 * N {
            let err =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let tol_abs = if i < N { atol } else { atol / 0.01 };
            let sc = tol_abs + rtol * y0[i].abs().max(y1[i].abs());
            acc += (err / sc).powi(2);
        }
        let err = (acc / (2 * N) as f64).sqrt();
        if !err.is_finite() || err > 1.0 {
            let fac = if err.is_finite() {
                (0.9 * err.powf(-0.2)).clamp(0.1, 0.9)
            } else {
                0.1
            };
            h *= fac;
            cut = true;
            st.stats.rejected += 1;
            if h < hmin {
                return Err(ModelError::Integration {
                    t_s: st.t,
                    reason: "Dormand-Prince step size underflow".into(),
                });
            }
            continue;
        }
        // Event location: cut the step back to end just past the first switch.
        if h > EVENT_DT {
            let ev1 = events(&e7.forces, model);
            let mut theta: f64 = 1.0;
            for j in 0..NEV {
                let (g0, g1) = (ev0[j], ev1[j]);
                if g0 == 0.0 {
                    continue;
                }
                if (g0 > 0.0) != (g1 > 0.0) {
                    theta = theta.min(g0 / (g0 - g1));
                }
            }
            if theta < 1.0 {
                let h_new = h * theta + 0.5 * EVENT_DT;
                if h_new < 0.999 * h {
                    h = h_new;
                    cut = true;
                    st.stats.event_cuts += 1;
                    continue;
                }
            }
        }
        let (q1, qd1) = split(&y1);
        st.t += h;
        st.q = q1;
        st.qd = qd1;
        st.eval = e7;
        st.stats.steps += 1;
        // PI step control (Hairer & Wanner II, IV.2): steadier near the
        // stability boundary that the stiff foot damper sets.
        let e = err.max(1e-10);
        let mut fac = (0.9 * e.powf(-0.14) * st.err_prev.powf(0.08)).clamp(0.2, 5.0);
        if cut {
            fac = fac.min(1.0);
        }
        st.err_prev = e.max(1e-4);
        st.dt = (h * fac).max(EVENT_DT);
        st.dt_last_s = h;
        if !cut && h < h_nom {
            // Shortened only to land on a break: keep the nominal step.
            st.dt = st.dt.max(h_nom);
        }
        return Ok(());
    }
}
