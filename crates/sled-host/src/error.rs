//! The one error type of the host library.

use std::path::PathBuf;

/// Everything that can stop the host from planning or running a shot.
#[derive(Debug, thiserror::Error)]
pub enum HostError {
    /// A configuration that does not validate (or does not fit this
    /// protocol): the shot is refused before anything touches the rig.
    #[error("{file}: {why}")]
    Config { file: String, why: String },
    #[error("the profile cannot be built: {0}")]
    Profile(#[from] sled_pulse::PulseError),
    #[error("the simulator: {0}")]
    Model(#[from] sled_model::ModelError),
    #[error("the CAN protocol: {0}")]
    Protocol(#[from] sled_protocol::Error),
    #[error("the CAN bus: {0}")]
    Can(#[from] sled_can::Error),
    /// Not a `source` as well: its text is in the message, and a chain printer (anyhow's
    /// `{:#}`) would print it twice.
    #[error("the record: {0}")]
    Record(sled_record::RecordError),
    #[error("the analysis: {0}")]
    Analysis(#[from] sled_analysis::AnalysisError),
    #[error("the learning update: {0}")]
    Ilc(#[from] crate::ilc::IlcError),
    #[error("{path}: {what}: {source}")]
    Io {
        path: PathBuf,
        what: &'static str,
        source: std::io::Error,
    },
    #[error("{path}: {why}")]
    Learned { path: PathBuf, why: String },
    #[error("starting the {what} thread: {source}")]
    Thread {
        what: &'static str,
        source: std::io::Error,
    },
    /// The rig did not do what the sequence needs (no node answered, the
    /// upload failed, ...): said in one sentence.
    #[error("{0}")]
    Rig(String),
}

/// Shorthand for results of this crate.
pub type Result<T, E = HostError> = std::result::Result<T, E>;

impl From<sled_record::RecordError> for HostError {
    fn from(e: sled_record::RecordError) -> Self {
        HostError::Record(e)
    }
}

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

    /// What anyhow's `{:#}` prints: the error and each source, joined.
    fn chain_text(e: &dyn std::error::Error) -> String {
        let mut text = e.to_string();
        let mut next = e.source();
        while let Some(s) = next {
            text.push_str(": ");
            text.push_str(&s.to_string());
            next = s.source();
        }
        text
    }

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
}
