//! The one error type of the host library.

use std::path::PathBuf;

/// Everything that can stop the host from planning or running a shot.
///
/// A variant that wraps another error shows the cause in its text and does
/// not return it as `source()` as well: a chain printer (anyhow's `{:#}`)
/// would print it twice, and the runner logs these errors with `{}` into the
/// record's events, where the cause must not go missing.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    /// A configuration that does not validate (or does not fit this
    /// protocol): the shot is refused before anything touches the rig.
    #[error("{file}: {why}")]
    Config { file: String, why: String },
    #[error("the profile cannot be built: {0}")]
    Profile(sled_pulse::PulseError),
    #[error("the simulator: {0}")]
    Model(sled_model::ModelError),
    #[error("the CAN protocol: {0}")]
    Protocol(sled_protocol::Error),
    #[error("the CAN bus: {0}")]
    Can(sled_can::Error),
    #[error("the record: {0}")]
    Record(sled_record::RecordError),
    #[error("the analysis: {0}")]
    Analysis(sled_analysis::AnalysisError),
    #[error("the prediction corridor: {0}")]
    Corridor(sled_study::StudyError),
    #[error("the learning update: {0}")]
    Ilc(crate::ilc::IlcError),
    #[error("{path}: {what}: {cause}")]
    Io {
        path: PathBuf,
        what: &'static str,
        cause: std::io::Error,
    },
    #[error("{path}: {why}")]
    Learned { path: PathBuf, why: String },
    /// An engine's thread did not start, or panicked.
    #[error("{0}")]
    Worker(sled_worker::WorkerError),
    /// The rig did not do what the sequence needs (no node answered, the
    /// upload failed, ...): said in one sentence.
    #[error("{0}")]
    Rig(String),
}

/// Shorthand for results of this crate.
pub type Result<T, E = HostError> = std::result::Result<T, E>;

/// `From` for the wrapping variants (by hand: thiserror's `#[from]` would
/// make the wrapped error a `source` too).
macro_rules! wraps {
    ($($variant:ident($ty:ty)),* $(,)?) => {$(
        impl From<$ty> for HostError {
            fn from(e: $ty) -> Self {
                HostError::$variant(e)
            }
        }
    )*};
}
wraps!(
    Profile(sled_pulse::PulseError),
    Model(sled_model::ModelError),
    Protocol(sled_protocol::Error),
    Can(sled_can::Error),
    Record(sled_record::RecordError),
    Analysis(sled_analysis::AnalysisError),
    Ilc(crate::ilc::IlcError),
    Worker(sled_worker::WorkerError),
);

impl HostError {
    pub(crate) fn config(file: impl Into<String>, why: impl Into<String>) -> Self {
        HostError::Config {
            file: file.into(),
            why: why.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use sled_testkit::error_chain_text as chain_text;

    #[test]
    fn a_record_error_is_printed_once() {
        let e = HostError::from(sled_record::RecordError::Io {
            path: "/data/shot.mcap.partial".into(),
            action: "writing",
            cause: std::io::Error::from_raw_os_error(28),
        });
        let text = chain_text(&e);
        assert_eq!(text.matches("No space left on device").count(), 1, "{text}");
        assert_eq!(text.matches("/data/shot.mcap.partial").count(), 1, "{text}");
        assert!(text.starts_with("the record: "), "{text}");
    }

    #[test]
    fn every_wrapped_cause_is_printed_once() {
        // Two levels of wrapping: the bus error wraps the OS error.
        let e = HostError::from(sled_can::Error::Io {
            bus: "vcan0".into(),
            op: "binding",
            cause: std::io::Error::from_raw_os_error(19),
        });
        let text = chain_text(&e);
        assert_eq!(text.matches("No such device").count(), 1, "{text}");
        assert_eq!(text.matches("vcan0").count(), 1, "{text}");
        assert!(text.starts_with("the CAN bus: vcan0: binding: "), "{text}");
        // `{}` alone keeps the cause too (the runner logs errors that way).
        assert!(e.to_string().contains("No such device"), "{e}");

        let e = HostError::Io {
            path: "/data/learned.json".into(),
            what: "writing the learned command",
            cause: std::io::Error::from_raw_os_error(28),
        };
        let text = chain_text(&e);
        assert_eq!(text.matches("No space left on device").count(), 1, "{text}");

        let e = HostError::from(sled_worker::WorkerError::Start {
            name: "sled-control".into(),
            cause: std::io::Error::from_raw_os_error(11),
        });
        let text = chain_text(&e);
        assert_eq!(text.matches("temporarily unavailable").count(), 1, "{text}");
        assert!(
            text.starts_with("starting the sled-control thread: "),
            "{text}"
        );
    }
}
