//! The mock rig: the sled controller node and the DAQ nodes of
//! `rig-config/sled.dbc`, simulated, on a CAN bus.
//!
//! - [`plant`]: the sled (mass, servo-valve with delay, thrust limit,
//!   friction, brake, end stop), SI.
//! - [`seat`]: the seat and dummy on it, the project's simulator with the
//!   rig's own perturbed parameters, driven by the sled's acceleration.
//! - [`sensor`]: DAQ inputs (ringing, offset, noise, saturation, ADC).
//! - [`sled`], [`daq`]: the nodes' protocol logic (arming, profile, watchdog,
//!   streaming, heartbeats, time-sync capture) on drifting node clocks.
//! - [`tx`]: injected bus faults on each node's transmit side.
//! - [`rig`]: all of it as one step function on injected time;
//!   [`runner`]: the real-time loop on a transport and a clock, blocking
//!   ([`runner::run`], what `sledctl mock-rig` runs) or in a thread of its
//!   own with a stop handle ([`runner::spawn`]).
//! - [`config`]: the rig file's `[mock]` section resolved with defaults.
//! - [`driver`]: a minimal host (frame builders and a one-shot step engine)
//!   for the rig's own tests.
#![forbid(unsafe_code)]

pub mod channels;
pub mod clock;
pub mod config;
pub mod daq;
pub mod driver;
pub mod filter;
pub mod plant;
pub mod rig;
pub mod rng;
pub mod runner;
pub mod seat;
pub mod sensor;
pub mod sled;
pub mod tx;

pub use config::{MockConfig, Overrides};
pub use rig::{Rig, RigEvent};

/// Everything that can go wrong in the mock rig.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("mock rig configuration: {0}")]
    Config(String),
    #[error("the mock rig's seat model: {0}")]
    Model(sled_model::ModelError),
    #[error(transparent)]
    Bus(#[from] sled_can::Error),
    #[error(transparent)]
    Protocol(#[from] sled_protocol::Error),
    #[error("{0}")]
    Thread(String),
}
