//! Chapter 4: the crushable-foam head-impact program.
//!
//! A head (weight W, head-mass parameter k, an ellipsoidal contact shape)
//! strikes a foam cushion of thickness L on a rigid seat back at an initial
//! relative velocity; the foam's dynamic stress–strain curve (Figure 160,
//! Table VII) and the projected contact area give the force, the equation of
//! motion gives the time histories of penetration, relative velocity and
//! deceleration, and the pulse ends when the relative velocity reaches zero.
//! Its average deceleration and duration are compared with the Wayne State
//! concussion tolerance line, and its maximum strain with the study's limit
//! of 0.80; from those come the limiting velocities and the design curves of
//! Figures 157–159 and 167 ([`curves`]).
//!
//! Units: in, lb, psi, s; deceleration in G.

pub mod curves;
pub mod design;
pub mod foam;
pub mod head;
pub mod simulate;
pub mod tolerance;

pub use curves::{CurveData, CurveLine, CurvePoint, DesignCurve, REPORT_KS, design_curve};
pub use design::{
    CushionCheck, Governing, LimitLinePoint, LimitingVelocity, OptimumPoint, check_head_velocity,
    limit_lines, limiting_velocity, optimum_thickness, required_yield_stress,
    strain_limit_velocity,
};
pub use foam::{FoamCurve, RiseShape, TABLE_VII, TableViiFoam};
pub use head::{Head, HeadShape};
pub use simulate::{
    Cushion, ImpactModel, ImpactResult, ImpactSample, ImpactSettings, ImpactState, ImpactSummary,
};
pub use tolerance::{ToleranceCurve, ToleranceLine, wayne_state_g};
