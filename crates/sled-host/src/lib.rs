//! The real-time host controller.
//!
//! A pure state machine (Disconnected → Idle → Armed → Firing → Braking →
//! Safe, Aborted from anywhere), the control loop on its own thread, and the
//! shot runner that ties the rig, the recorder and the simulator together.
//!
//! - Pure pieces: [`state`], [`control`], [`ilc`], [`preshot`], [`limits`],
//!   [`watchdog`], [`timer_check`] (the pure control core, crate
//!   `sled-control`, re-exported here under the same names),
//!   [`channels`].
//! - The control loop: [`ctl`] (a step engine, and the thread around it),
//!   with [`rt`] for what the OS grants and the absolute-deadline timer.
//! - The threads it talks to through bounded lock-free queues ([`msg`]):
//!   the receive thread ([`rx`]) and the lockstep simulator ([`lockstep`]).

pub use sled_control::{abort, control, ilc, limits, preshot, state, timer_check, watchdog};

/// The post-shot pulse verdict: `sled_analysis::shot_acceptance`, the one
/// evaluator the report calls too.
pub use sled_analysis::shot_acceptance as acceptance;
pub mod alloc_count;
pub mod channels;
pub mod corridor;
pub mod cosim;
pub mod ctl;
pub mod error;
pub mod gaps;
pub mod learned;
pub mod lockstep;
pub mod msg;
pub mod plan;
pub mod playback;
pub mod room;
pub mod rt;
pub mod runner;
pub mod rx;
pub mod setup;
pub mod shot_summary;
pub mod signal;
pub mod tune;

pub use error::{HostError, Result};
