//! Ctrl-C (SIGINT) and SIGTERM as an operator abort.
//!
//! The runner polls an `AtomicBool` (`RunOptions::abort_flag`); the handler
//! only stores `true` into it, which is async-signal-safe. A second signal
//! while the first abort is still being carried out ends the process at once
//! (exit status 130): the sled then goes safe on its own watchdog when the
//! host heartbeat stops, which is what the protocol guarantees. The handlers
//! are `sled_worker::signal`'s, the same the mock rig stops on.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Makes SIGINT and SIGTERM set `flag`, and a second one exit at once
/// (`sled_worker::signal`, shared with the mock rig). Returns what failed,
/// if anything.
pub fn abort_on_interrupt(flag: &Arc<AtomicBool>) -> Result<(), String> {
    sled_worker::signal::stop_on_terminate(flag, true).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::Ordering;

    #[test]
    fn sigint_sets_the_flag() {
        let flag = Arc::new(AtomicBool::new(false));
        abort_on_interrupt(&flag).unwrap_or_else(|e| panic!("{e}"));
        // SAFETY: raising a signal whose handler only stores an atomic.
        unsafe { libc::raise(libc::SIGINT) };
        assert!(flag.load(Ordering::Acquire));
    }
}
