//! Errors of the orchard runner: each names the file (the manifest, an input, a step's output)
//! and what was expected.

use std::path::PathBuf;

/// What went wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The manifest cannot be read, parsed or resolved: `path` is the manifest, `message` names
    /// the key (and line where known) and what was expected.
    #[error("{}: {message}", path.display())]
    Manifest {
        /// The manifest.
        path: PathBuf,
        /// What is wrong, with the key.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A stage failed on one row.
    #[error("row {row:?}, step {step}: {message}")]
    Step {
        /// The row id.
        row: String,
        /// The step (georef, detect, canopy, trees, orchard).
        step: String,
        /// The stage's error.
        message: String,
    },
    /// A cloud, detection or annotation file could not be read or written.
    #[error(transparent)]
    Cloud(#[from] pointcloud::Error),
    /// A map file could not be written.
    #[error(transparent)]
    Gis(#[from] gis::GisError),
    /// Bad parameters (outside the manifest, e.g. `simulate_rows`).
    #[error("{0}")]
    Parameter(String),
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
