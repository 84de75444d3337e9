//! Errors of the simulator.

use std::path::PathBuf;

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Errors configuring or running a simulation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is out of its valid range; the message names the field.
    #[error("invalid simulation config: {0}")]
    Config(String),
    /// A pass name is not `h1-e`, `h1-w`, `h2-e`, `h2-w`, optionally with `-af`.
    #[error("unknown pass {name:?}: expected h1-e, h1-w, h2-e or h2-w, optionally followed by -af")]
    Pass {
        /// The name given.
        name: String,
    },
    /// Writing an output file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A cloud, ground-truth or packet writer failed.
    #[error(transparent)]
    PointCloud(#[from] pointcloud::Error),
    /// The packet encoder or a container writer failed.
    #[error(transparent)]
    Velodyne(#[from] pcap_velodyne::Error),
    /// A camera file writer (COLMAP, Metashape, Bundler) or a camera model failed.
    #[error(transparent)]
    Project(#[from] project::Error),
    /// Encoding an image failed.
    #[error("{0}: encoding the image failed: {1}")]
    Image(String, String),
}

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
