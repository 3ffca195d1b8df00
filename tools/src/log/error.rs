//! Errors of the log tools.

use std::path::PathBuf;

/// What can go wrong reading, exporting or plotting a flight log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A file could not be read or written.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause (in the message, not chained: one line).
        cause: std::io::Error,
    },
    /// The file is not MCAP, or its records are broken where they cannot be skipped.
    #[error("{path}: not a readable MCAP log: {cause}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The cause (in the message, not chained: one line).
        cause: mcap::McapError,
    },
    /// A message could not be decoded.
    #[error("{path}: {topic}: undecodable message: {reason}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Why.
        reason: String,
    },
    /// The log does not hold what the command needs (an older log, or a cut one).
    #[error("{what}")]
    Missing {
        /// What is missing, in words.
        what: String,
    },
    /// An image or figure could not be encoded.
    #[error("{path}: {reason}")]
    Encode {
        /// The output file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl LogError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            cause: source,
        }
    }
}
