//! The project's clock (`sled-time`), re-exported where the transports and
//! their users have always found it: frames are stamped on it.

pub use sled_time::*;
