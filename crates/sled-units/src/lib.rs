//! Physical quantities with explicit units.
//!
//! Every number that meets a person or a file carries its unit (`5660 lbf`,
//! `25 kN`, `200 ms`, `5 in`). This crate parses such text into a value with a
//! [`Dimension`], checks the dimension against what a field expects (the
//! error says what was expected: "expected a force (lbf, N, kN), got a length
//! (`5 in`)"), and converts to SI or to any unit of the same dimension
//! (`convert(q, "lb/in")`). Pure: no I/O, no clock.
//!
//! How symbols are read (see [`unit`] for the grammar):
//! - `g` (or `G`) is standard gravity, 9.80665 m/s². There is no gram.
//! - `lb` is pound-force, as in Table II of the report; where a field expects
//!   a dimension only pound-mass can give (a payload mass `400 lb`), `lb` is
//!   pound-mass, 0.45359237 kg. `lbf` and `lbm` are unambiguous.
//! - Compound units as Table II writes them: `lb/in`, `lb/in^2`, `lb*s/in`,
//!   `lb*in`, `lb*in*s`, `lb*in*s^2`, `rad`, `deg`; also the report's own
//!   `lb-in.-sec`.
//!
//! ```
//! use sled_units::{parse_as, convert, Dimension, Expected, Quantity};
//! let ll = parse_as("25 kN", &Expected::dim(Dimension::FORCE)).unwrap();
//! assert!((convert(ll, "lbf").unwrap() - 5620.2).abs() < 0.1);
//! let k = Quantity::parse("200 lb/in").unwrap();
//! assert!((k.to("N/mm").unwrap() - 35.025).abs() < 1e-3);
//! ```
#![forbid(unsafe_code)]

pub mod constants;
mod dimension;
mod error;
mod quantity;
pub mod report_units;
pub mod unit;

/// Standard gravity, m/s²: the one copy every crate uses (also
/// `constants::STANDARD_GRAVITY_MPS2`).
pub use constants::STANDARD_GRAVITY_MPS2;
pub use dimension::Dimension;
pub use error::UnitError;
pub use quantity::{
    Expected, Quantity, convert, convert_value, parse_as, parse_bit_rate_bps, parse_duration,
    parse_in, parse_in_or_bare, parse_one_of, parse_rate_hz,
};
pub use unit::Unit;
