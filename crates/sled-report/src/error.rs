//! The one error type of the crate.

use std::path::PathBuf;

use thiserror::Error;

use crate::plot::PlotError;

/// Why a report, replay or export could not be made.
///
/// A variant that wraps another error shows the cause in its text and does
/// not return it as `source()` as well: a chain printer (anyhow's `{:#}`)
/// would print it twice.
#[derive(Debug, Error)]
pub enum ReportError {
    /// The record could not be read.
    #[error(transparent)]
    Record(#[from] sled_record::RecordError),
    /// The record lacks something the operation cannot do without.
    #[error("{}: {what}", path.display())]
    Missing {
        /// The record.
        path: PathBuf,
        /// What is missing, in a sentence.
        what: String,
    },
    /// An analysis step failed (filter, time zero, rating, ...).
    #[error("{context}: {cause}")]
    Analysis {
        /// What was being done.
        context: String,
        /// The cause.
        cause: sled_analysis::AnalysisError,
    },
    /// The simulator refused the parameters or failed.
    #[error("{context}: {cause}")]
    Model {
        /// What was being done.
        context: String,
        /// The cause.
        cause: sled_model::ModelError,
    },
    /// A design-tool call failed (the Chapter 4 cushion check).
    #[error("{context}: {cause}")]
    Design {
        /// What was being done.
        context: String,
        /// The cause.
        cause: sled_design::DesignError,
    },
    /// A configuration attached to the record or given by the user is wrong.
    #[error("{context}: {cause}")]
    Config {
        /// Which file or option.
        context: String,
        /// The diagnostics.
        cause: sled_config::ConfigError,
    },
    /// A value given by the user is wrong (an override, a cushion, an option).
    #[error("{0}")]
    Invalid(String),
    /// A chart could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A file could not be written or read.
    #[error("{}: {action}: {cause}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The cause.
        cause: std::io::Error,
    },
}

impl ReportError {
    pub(crate) fn io(
        path: impl Into<PathBuf>,
        action: &'static str,
        cause: std::io::Error,
    ) -> Self {
        ReportError::Io {
            path: path.into(),
            action,
            cause,
        }
    }

    pub(crate) fn analysis(
        context: impl Into<String>,
        cause: sled_analysis::AnalysisError,
    ) -> Self {
        ReportError::Analysis {
            context: context.into(),
            cause,
        }
    }

    pub(crate) fn model(context: impl Into<String>, cause: sled_model::ModelError) -> Self {
        ReportError::Model {
            context: context.into(),
            cause,
        }
    }
}

/// The crate's result type.
pub type Result<T, E = ReportError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    use sled_testkit::error_chain_text as chain_text;

    #[test]
    fn a_wrapped_cause_is_printed_once() {
        let e = ReportError::io(
            "/data/report.html",
            "writing",
            std::io::Error::from_raw_os_error(28),
        );
        let text = chain_text(&e);
        assert_eq!(text.matches("No space left on device").count(), 1, "{text}");
        let e = ReportError::Design {
            context: "cushion".into(),
            cause: sled_design::DesignError::UnknownFoam(7),
        };
        let text = chain_text(&e);
        assert_eq!(text.matches("Table VII").count(), 1, "{text}");
        let e = ReportError::from(PlotError::Io {
            path: "/data/fig9.png".into(),
            cause: std::io::Error::from_raw_os_error(13),
        });
        let text = chain_text(&e);
        assert_eq!(text.matches("Permission denied").count(), 1, "{text}");
    }
}
