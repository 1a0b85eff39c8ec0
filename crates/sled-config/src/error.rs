//! The one error type of this crate, and located diagnostics.

use std::fmt;

/// One problem in one file: where, which field, what is wrong and what was
/// expected. Displays as `file:line:column: field: message`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Diagnostic {
    /// The file as the user named it.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
    /// Dotted path of the field (`sled.stroke`, `channel[2].cfc`); empty
    /// for a problem with the file as a whole.
    pub field: String,
    /// The problem and what was expected.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.column, self.message
            )
        } else {
            write!(
                f,
                "{}:{}:{}: {}: {}",
                self.file, self.line, self.column, self.field, self.message
            )
        }
    }
}

/// What went wrong loading a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file has problems; every one is listed, in file order.
    #[error("{}", render(.0))]
    Invalid(Vec<Diagnostic>),
    /// A pulse reference does not resolve (unknown id, bad parameters).
    #[error(transparent)]
    Pulse(#[from] sled_pulse::PulseError),
    /// The rig key (`[security] key_file`) cannot be used.
    #[error("{path}: security.key_file: {problem}")]
    Key {
        /// The key file.
        path: String,
        /// What is wrong and what to do.
        problem: String,
    },
    /// The file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

fn render(d: &[Diagnostic]) -> String {
    d.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

impl ConfigError {
    /// The diagnostics of an invalid file (empty for an I/O error).
    pub fn diagnostics(&self) -> &[Diagnostic] {
        match self {
            ConfigError::Invalid(d) => d,
            ConfigError::Io { .. } | ConfigError::Pulse(_) | ConfigError::Key { .. } => &[],
        }
    }
}
