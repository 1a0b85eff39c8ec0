//! The simulator driven from the lab's own terms: a catalog pulse, a seat
//! preset, a test definition, values with units. One run (`sledctl sim`),
//! a grid of runs (`sledctl sweep`) and the Chapter 2 studies (`sledctl
//! study chapter2`) are built, run and tabulated here; the binary only
//! parses arguments and prints.
//!
//! - [`input`]: a catalog pulse as the model's input ([`input::ShapePulse`]),
//!   seat presets as model parameters, Table II code overrides, and the
//!   parsers of values with units (through `sled-units`).
//! - [`sim`]: one run's set-up from a typed request, and its JSON document.
//! - [`run`]: running cases on a pool of worker threads.
//! - [`sweep`]: the case list of a parameter study from a typed request,
//!   its rows, CSV and plot curves.
//! - [`text`]: what `sim`, `sweep` and `study chapter2` print, and one
//!   run's charts.
//! - [`chapter2`]: the report's Chapter 2 groups run and checked, as an
//!   atlas document and a JSON summary.
//! - [`uncertainty`]: prediction corridors: Monte Carlo over the uncertain
//!   readings, peak bands, time bands and sensitivities (issue 15).
//!
//! It sits above `sled-model` (pure, knows no pulses or files) and
//! `sled-config` (files) because it needs both, and below the binary. It
//! reads no files except what `sled-config` reads for it, writes none, and
//! reads the clock only to report wall times.
#![forbid(unsafe_code)]

pub mod chapter2;
mod error;
pub mod input;
pub mod run;
pub mod sim;
pub mod sweep;
pub mod text;
pub mod uncertainty;

pub use error::{Context, Result, StudyError};
