//! Measured against simulated: CFC filters, objective curve ratings, HIC,
//! pulse acceptance. Pure: no I/O, no clock; every function takes its data
//! and returns its result (and any warnings) by value.
//!
//! * [`cfc`] — SAE J211-1 / ISO 6487 channel frequency class filters
//!   ([`filter_cfc`]), their frequency response and the standard's
//!   corridor ([`corridor`]).
//! * [`channel_csv`] — one channel as a `time_s,value` CSV table (what
//!   `sledctl filter` reads) and its sample rate.
//! * [`curve`] — time zero, resampling onto a common time base, peaks.
//! * [`iso18571`] — the ISO/TS 18571 corridor, phase, magnitude and slope
//!   ratings and their total.
//! * [`compare`] — one measured channel against one simulated: peaks, their
//!   difference, and the rating, on a common time zero.
//! * [`injury`] — HIC15/HIC36, channel peaks against limits.
//! * [`acceptance`] — a measured sled pulse against a test's rule (the
//!   catalog's `sled_pulse::AcceptanceRule`, e.g. 14 CFR 25.562).
//!
//! Units: time in seconds, accelerations in g (9.80665 m/s²), velocities in
//! m/s; other channels in whatever unit the caller's limits use.

pub mod acceptance;
pub mod cfc;
pub mod channel_csv;
pub mod compare;
pub mod corridor;
pub mod curve;
pub mod error;
pub mod injury;
pub mod iso18571;
pub mod shot_acceptance;

pub use acceptance::{CorridorCheck, IdealTriangle, PulseAcceptance, PulseRule, judge_pulse};
pub use cfc::{
    Cfc, CfcDesign, Convention, EndTreatment, FilterOptions, FilterWarning, Filtered, filter_cfc,
};
pub use compare::{ChannelComparison, CompareOptions, compare_channel};
pub use curve::{Curve, TimeZeroRule, time_zero};
pub use error::{AnalysisError, Result};
pub use injury::{Hic, Limit, LimitCheck, check_limit, hic, hic15, hic36};
pub use iso18571::{Iso18571Params, Iso18571Rating, iso18571};
