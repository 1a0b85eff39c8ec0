//! The CAN protocol: typed messages encoded and decoded from the DBC.
//!
//! `rig-config/sled.dbc` is the single source of truth. `build.rs` generates
//! the typed codec ([`msg`]) from it through the same validated model
//! ([`dbc`]) that decodes any frame by signal name at run time
//! ([`Database`], [`builtin`]). Pure: no I/O, no clock.

use std::borrow::Cow;
use std::sync::OnceLock;

pub mod arming;
pub mod bits;
pub mod busload;
pub mod candump;
pub mod codec;
pub mod dbc;
pub mod decode;
pub mod describe;
pub mod docs;
pub mod dynamic;
pub mod frame;
pub mod integrity;
pub mod profile;
pub mod secoc;
pub mod seq;
pub mod timesync;

pub use codec::{CanMessage, MessageInfo};
pub use dbc::{Database, DbcError, MessageDef, SignalDef};
pub use decode::{DecodeStats, Decoder};
pub use frame::{CanId, Frame, FrameKind};
pub use msg::Message;

/// The typed messages generated from `rig-config/sled.dbc`.
#[allow(clippy::all, clippy::pedantic)]
pub mod msg {
    use std::borrow::Cow;

    use crate::Error;
    use crate::codec::{self, CanMessage, MessageInfo};
    use crate::frame::{CanId, Frame};

    include!(concat!(env!("OUT_DIR"), "/messages.rs"));
}

/// The DBC text the codec was generated from.
pub const DBC_TEXT: &str = include_str!("../../../rig-config/sled.dbc");

/// The database the codec was generated from, parsed once.
pub fn builtin() -> Result<&'static Database, Error> {
    static DB: OnceLock<Result<Database, DbcError>> = OnceLock::new();
    DB.get_or_init(|| Database::parse(DBC_TEXT))
        .as_ref()
        .map_err(|e| Error::Dbc(e.clone()))
}

/// Everything that can go wrong in the protocol layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error("no message with identifier {id} in the database")]
    UnknownId { id: CanId },
    #[error("{message}: {got} bytes, the DBC says {expected}")]
    WrongLength {
        message: Cow<'static, str>,
        expected: usize,
        got: usize,
    },
    #[error("{message}: expected a {} frame", if *.expected_fd { "CAN FD" } else { "classic CAN data" })]
    WrongFormat {
        message: Cow<'static, str>,
        expected_fd: bool,
    },
    #[error("{message}.{signal}: raw value {raw} is outside the DBC range or value table")]
    BadValue {
        message: Cow<'static, str>,
        signal: Cow<'static, str>,
        raw: i64,
    },
    #[error("{message}.{signal}: cannot send {value}: {reason}")]
    OutOfRange {
        message: Cow<'static, str>,
        signal: Cow<'static, str>,
        value: f64,
        reason: String,
    },
    #[error("rig key: {0}")]
    BadKey(String),
    #[error("bad frame: {0}")]
    BadFrame(String),
    #[error("DBC: {0}")]
    Dbc(DbcError),
    /// A message rate that cannot be used (`can budget --rate`).
    #[error("{0}")]
    BadRate(String),
}
