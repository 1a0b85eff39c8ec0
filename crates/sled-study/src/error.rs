//! The crate's one error type.
//!
//! Most failures are another crate's error seen from here ("--seat `X`:
//! cannot read X"); [`StudyError::Context`] keeps the cause as its source,
//! so a caller printing the chain (`{:#}` in `anyhow`) shows each part once.

/// What can go wrong building or running a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The request itself is wrong (an empty list, a bad range, …).
    #[error("{0}")]
    Invalid(String),
    /// A cause, with what was being done.
    #[error("{what}")]
    Context {
        /// What was being done (`--seat \`X\``).
        what: String,
        /// Why it failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// The simulator refused its inputs or failed.
    #[error(transparent)]
    Model(#[from] sled_model::ModelError),
    /// A configuration file or catalog entry is wrong.
    #[error(transparent)]
    Config(#[from] sled_config::ConfigError),
}

/// Results of this crate.
pub type Result<T, E = StudyError> = std::result::Result<T, E>;

/// Says what was being done when an error happened, keeping the error as
/// the cause.
pub trait Context<T> {
    /// Wraps the error with `what`.
    fn context(self, what: impl Into<String>) -> Result<T>;
    /// Wraps the error with what `what` returns (built only on error).
    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context(self, what: impl Into<String>) -> Result<T> {
        self.map_err(|e| StudyError::Context {
            what: what.into(),
            source: Box::new(e),
        })
    }
    fn with_context<S: Into<String>>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| StudyError::Context {
            what: what().into(),
            source: Box::new(e),
        })
    }
}
