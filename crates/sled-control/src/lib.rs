//! The host's pure control core: every rule the host applies to a shot, as
//! step functions and pure evaluators over explicit state, with no I/O, no
//! clock, no threads and no `unsafe` (time comes in as arguments).
//!
//! - [`state`]: the shot's state machine (Disconnected → Idle → Armed →
//!   Firing → Braking → Safe, Aborted from anywhere) and its arm blockers;
//!   [`abort`]: the one abort cause, its text and its wire code.
//! - [`control`]: the setpoint law (feedforward plus feedback), and [`ilc`]
//!   the shot-to-shot learning update.
//! - [`limits`]: the in-shot limit monitor; [`watchdog`]: the node
//!   watchdog.
//! - [`preshot`]: the pre-shot channel checks (zero, noise, range), and
//!   [`calibration`] the sensors' calibration due dates (today is an argument);
//!   [`timer_check`]: whether the control timer kept time before arming.
//!
//! `sled-host` keeps the threads, the OS's real time, the bus and the
//! runner, and re-exports these modules under the same names.
#![forbid(unsafe_code)]

pub mod abort;
pub mod calibration;
pub mod control;
pub mod ilc;
pub mod limits;
pub mod preshot;
pub mod state;
pub mod timer_check;
pub mod watchdog;
