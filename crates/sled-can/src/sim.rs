//! Participants of a deterministic co-simulation.
//!
//! A co-simulation steps every participant of a shot — the host's engines
//! and the rig's nodes — in one thread on one simulated clock (a
//! [`ManualClock`](crate::clock::ManualClock)), over the in-process virtual
//! bus ([`Vbus::in_process`](crate::vbus::Vbus::in_process)). A
//! [`SimNode`] is what the rig side looks like to it: a node that names the
//! next time it wants to run and, when woken there, reads its bus member,
//! steps its own state and sends. Nothing in a node sleeps or reads an OS
//! clock, so a whole shot replays the same on any machine, at any load.
//!
//! The trait lives here, below both the host (`sled-host`, which drives the
//! co-simulation) and the mock rig (`sled-mock`, which implements it), so
//! neither depends on the other.

use std::any::Any;

use crate::clock::Timestamp;

/// A node stepped by a co-simulation.
pub trait SimNode: Send + std::fmt::Debug {
    /// The next time, on the simulated clock, the node wants to run.
    fn next_wake(&self) -> Timestamp;

    /// Runs the node at `now` (its [`SimNode::next_wake`]): reads what its
    /// bus member has received by then, steps, sends. An error is the end
    /// of the node (its bus is gone); the co-simulation says so and stops
    /// waking it.
    fn wake(&mut self, now: Timestamp) -> Result<(), String>;

    /// The node itself, for a test that looks at it after the shot.
    fn as_any(&self) -> &dyn Any;
}
