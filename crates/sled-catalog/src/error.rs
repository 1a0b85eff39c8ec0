//! The one error type of the catalog.

use std::path::PathBuf;

/// What went wrong with the catalog.
#[derive(Debug, thiserror::Error)]
pub enum CatalogError {
    /// The database said no.
    #[error("the catalog {path}: {action}")]
    Db {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: rusqlite::Error,
    },
    /// The PostgreSQL server said no, or could not be reached (the URL is
    /// shown without its password).
    #[error("the catalog {url}: {action}")]
    Pg {
        url: String,
        action: &'static str,
        #[source]
        source: postgres::Error,
    },
    /// A file or directory could not be read.
    #[error("{}: {action}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// A record could not be read.
    #[error(transparent)]
    Record(#[from] sled_record::RecordError),
    /// A filter expression does not parse.
    #[error("--where {text:?}: {why}")]
    BadCondition { text: String, why: String },
    /// A filter names a peak no record has.
    #[error("--where {name:?}: no record has this peak; the catalog has {}", if known.is_empty() { "no peaks".to_string() } else { known.join(", ") })]
    UnknownPeak { name: String, known: Vec<String> },
    /// A `--since` date does not parse.
    #[error("--since {0:?}: expected a date YYYY-MM-DD")]
    BadDate(String),
}

/// The catalog's result.
pub type Result<T> = std::result::Result<T, CatalogError>;
