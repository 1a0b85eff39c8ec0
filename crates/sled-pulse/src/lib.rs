//! Crash pulses and the sled profiler.
//!
//! Parametric pulse shapes ([`Shape`]: triangle with any rise time,
//! half-sine, haversine, trapezoid, rectangle, added spikes, repeated
//! pulses, sums, tabulated from CSV or a recorded test), each giving a(t),
//! ΔV, peak, duration, rise time and a sampled series at any rate; the
//! vertical component of Eq. 17 ([`floor_accel_g`]); the catalog type that
//! resolves ids such as `fig17:3`, `fig3:LL2(...)` and `far25.562:test2`
//! ([`Catalog`], filled from `rig-config/pulses/*.toml` by `sled-config`);
//! acceptance rules of regulatory pulses ([`AcceptanceRule`]); and the
//! profiler that turns a target pulse into a command trajectory the rig can
//! fly ([`profile()`]); and all of these as text for people ([`text`]).
//!
//! Units: pulses in s and g (9.80665 m/s²), positive decelerating as Figure
//! 17 draws them, ΔV in m/s; the profiler in SI. Pure: no I/O, no clock.
#![forbid(unsafe_code)]

pub mod acceptance;
pub mod catalog;
mod error;
pub mod fig3;
pub mod profile;
mod pulse;
mod series;
pub mod shape;
mod tabulated;
pub mod text;

pub use acceptance::{
    AcceptanceCheck, AcceptanceReport, AcceptanceRule, Corridor, CorridorPoint, ImpactOrientation,
};
pub use catalog::{Catalog, Fig3Entry};
pub use error::PulseError;
pub use fig3::Fig3Family;
pub use profile::{Distortion, LimitCheck, Phases, Profile, RigLimits, Trajectory, profile};
pub use pulse::{Provenance, Pulse, PulseSummary, Reconstructed};
pub use series::{Series, trapezoid};
pub use shape::{FloorAccel, Part, Shape, Spike, SpikeForm, floor_accel_g};
pub use tabulated::Tabulated;

/// The report's standard pulse (Figure 17 pulse 3): a symmetric triangle,
/// 20 G peak, 0.20 s, ΔV 2 G·s ≈ 64.4 ft/s (TR 67-17, Chapter 2). For
/// tests and examples of other crates; the catalog entry `fig17:3` is the
/// same shape (a test in sled-config keeps them equal).
pub fn standard_pulse() -> Shape {
    Shape::triangle(20.0, 0.20)
}
