//! Errors of the georef crate: every message names the file, the line or byte offset where known,
//! what was expected and what was found, and — for the time problems — both spans in UTC.

use std::path::{Path, PathBuf};

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Errors reading GNSS tracks and georeferencing clouds.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The operating system refused an operation on a file (missing file, permission...).
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A line of a text track (GRAP TXT, NMEA, CSV) that does not parse.
    #[error("{path}, line {line}: expected {expected}, found {found}")]
    Line {
        /// The file concerned.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What the format requires there.
        expected: String,
        /// What was there instead.
        found: String,
    },
    /// Bytes of a binary file (MCAP, CDR message) that do not follow the format.
    #[error("{path}, byte offset {offset}: expected {expected}, found {found}")]
    Binary {
        /// The file concerned.
        path: PathBuf,
        /// Byte offset (for a CDR message: the message's log time and the offset inside it are
        /// in `found`).
        offset: u64,
        /// What the format requires there.
        expected: String,
        /// What was there instead.
        found: String,
    },
    /// GNSS samples whose times go backwards (how to fix: sort the file, or set
    /// `gnss.reorder = true` to let fruitcloud sort it).
    #[error(
        "{path}, line {line}: GNSS time {found} is earlier than {previous} on an earlier line; \
         expected increasing times (sort the track or set gnss.reorder = true)"
    )]
    OutOfOrder {
        /// The file concerned.
        path: PathBuf,
        /// 1-based line (or message index for MCAP) of the offending sample.
        line: u64,
        /// Its time (UTC, ISO 8601 or time of day).
        found: String,
        /// The later time seen before it.
        previous: String,
    },
    /// The LiDAR and GNSS time spans do not overlap (how to fix: check the date/hour source, the
    /// `time_offset_s`, or that the right track was given).
    #[error(
        "no time overlap between the LiDAR points ({lidar}) and the GNSS track {path} ({gnss}); \
         check the track, the LiDAR clock (sensor vs capture time) or set time_offset_s"
    )]
    NoOverlap {
        /// The GNSS file.
        path: PathBuf,
        /// LiDAR span, UTC.
        lidar: String,
        /// GNSS span, UTC (after the time offset).
        gnss: String,
    },
    /// The input cloud lacks something georeferencing needs (a time column, the right frame...).
    #[error("invalid input cloud: {0}")]
    Input(String),
    /// A configuration value out of its domain.
    #[error("invalid georef configuration: {0}")]
    Config(String),
    /// An error of the pointcloud crate (concatenation, writers).
    #[error(transparent)]
    Cloud(#[from] pointcloud::Error),
    /// An output file could not be written (how to fix: check the directory and the free space).
    #[error("{}", write_message(.path, .source))]
    Write {
        /// The output file.
        path: PathBuf,
        /// The writer's error.
        source: pointcloud::Error,
    },
    /// An error of a LiDAR block source read by the streaming driver ([`crate::stream`]): the
    /// packet decoder or a cloud reader, kept as it is (its message names the file and offset).
    #[error(transparent)]
    Source(Box<dyn std::error::Error + Send + Sync + 'static>),
}

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// An [`Error::Line`].
    pub fn line(
        path: impl Into<PathBuf>,
        line: u64,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        Error::Line {
            path: path.into(),
            line,
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// An [`Error::Binary`].
    pub fn binary(
        path: impl Into<PathBuf>,
        offset: u64,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        Error::Binary {
            path: path.into(),
            offset,
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// True when the error says an input file is malformed (as opposed to I/O, usage or time
    /// spans).
    pub fn is_format(&self) -> bool {
        matches!(
            self,
            Error::Line { .. } | Error::Binary { .. } | Error::OutOfOrder { .. }
        )
    }
}

/// `writing PATH: why`, with the path once: the writer's own error usually starts with it.
fn write_message(path: &Path, source: &pointcloud::Error) -> String {
    let p = path.display().to_string();
    let why = source.to_string();
    let why = why.strip_prefix(&format!("{p}: ")).unwrap_or(&why);
    format!("writing {p}: {why}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_error_names_the_path_once() {
        let e = Error::Write {
            path: "off/cloud.las".into(),
            source: pointcloud::Error::io(
                "off/cloud.las",
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "the folder off does not exist",
                ),
            ),
        };
        assert_eq!(
            e.to_string(),
            "writing off/cloud.las: the folder off does not exist"
        );
    }
}
