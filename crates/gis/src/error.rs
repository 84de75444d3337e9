//! Errors of the map writers: every message names the output file, and for bad input the layer,
//! the feature and what was expected.

use std::path::PathBuf;

/// Errors writing a GeoPackage or a GeoJSON file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GisError {
    /// The operating system refused an operation on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// SQLite failed while writing the GeoPackage.
    #[error("{path}: SQLite: {source}")]
    Sqlite {
        /// The GeoPackage being written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: rusqlite::Error,
    },
    /// A layer, a field or a feature cannot be written as given (how to fix: the message says
    /// what was expected; nothing was written).
    #[error("{path}: layer {layer:?}{}: expected {expected}, found {found}", feature.map(|f| format!(", feature {f}")).unwrap_or_default())]
    Invalid {
        /// The file that was to be written.
        path: PathBuf,
        /// The layer concerned.
        layer: String,
        /// 0-based index of the feature concerned, if one.
        feature: Option<usize>,
        /// What the writer requires.
        expected: String,
        /// What was given instead.
        found: String,
    },
}
