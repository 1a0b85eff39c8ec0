//! SIGINT and SIGTERM (Ctrl-C, `kill`) as a stop flag.
//!
//! The handlers only store `true` into an `AtomicBool` (async-signal-safe;
//! `signal-hook` installs them, so no `unsafe` here); the program polls the
//! flag, as a worker polls its [`crate::Stop`]. With `second_exits`, a
//! second signal while the flag is already set ends the process at once
//! with exit status 130: an operator who presses Ctrl-C twice is not kept
//! waiting by a shutdown that hangs (the sled then goes safe on its own
//! watchdog when the host heartbeat stops, which the protocol guarantees).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use signal_hook::consts::{SIGINT, SIGTERM};

use crate::WorkerError;

/// Makes SIGINT and SIGTERM set `flag`; with `second_exits`, a signal that
/// finds it set already exits the process with status 130.
pub fn stop_on_terminate(flag: &Arc<AtomicBool>, second_exits: bool) -> Result<(), WorkerError> {
    for sig in [SIGINT, SIGTERM] {
        // The shutdown goes first: it looks at the flag before this
        // signal's own handler sets it.
        if second_exits {
            signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(flag))
                .map_err(WorkerError::Signal)?;
        }
        signal_hook::flag::register(sig, Arc::clone(flag)).map_err(WorkerError::Signal)?;
    }
    Ok(())
}
