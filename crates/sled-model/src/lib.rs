//! The seat–passenger simulator of USAAVLABS TR 67-17, Chapter 1.
//!
//! Eight lumped masses on a three-degree-of-freedom, load-limited seat:
//! twelve generalized coordinates, derived from the kinematics and checked
//! against the report's Eqs. 5–16 (see `docs/model.md`). Pure: no I/O, no
//! clock. Internal units are the report's: lb, in, s, rad.
//!
//! ```
//! use sled_model::{Model, RunOptions, Scenario, SeatParams, Triangle, run, table2::Column};
//! let model = Model::new(SeatParams::report_column(Column::B), Scenario::default()).unwrap();
//! let trace = run(&model, &Triangle::new(20.0, 0.1, 0.2), &RunOptions::default()).unwrap();
//! let belt = trace.peaks.get("belt_load").unwrap();
//! assert!(belt.value > 1000.0);
//! ```
#![forbid(unsafe_code)]
// Index loops read like the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

pub mod batch;
pub mod error;
pub mod forces;
pub mod integrate;
pub mod kin;
pub mod model;
pub mod output;
pub mod params;
pub mod sim;
pub mod stats;
pub mod study;
pub mod sweep;
pub mod table2;

pub use batch::{Batch, Readings};
pub use error::ModelError;
pub use integrate::{IntState, Method, Stats};
pub use model::{
    CushionAngle, DamperIntegration, FloorAccel, Forces, FrictionSlip, History, Model,
};
pub use output::{CHANNELS, DesignVariables, Peak, Peaks, Sample, UNITS, Variable, format_value};
pub use params::{G_IN_S2, Harness, LoadLimiter, Scenario, SeatLaw, SeatParams};
pub use sim::{FloorInput, PulseInput, RunOptions, Stream, StreamState, Trace, Triangle, run};
