//! The error type of the runtime library.

use std::path::PathBuf;

use thiserror::Error;

use crate::source::SourceError;

/// Everything that can stop a run (single bad frames are counted, not raised).
#[derive(Debug, Error)]
pub enum RuntimeError {
    /// The bundle could not be opened or read.
    #[error("{0}")]
    Bundle(#[from] irfront_bundle::BundleError),
    /// The radiometric calibration could not be fitted.
    #[error("{path}: radiometric calibration: {source}")]
    Calibration {
        /// The bundle or plates directory.
        path: PathBuf,
        /// Why.
        source: irfront_calib::radiometric::CalibError,
    },
    /// The pipeline refused the rig or calibration.
    #[error("{what}: {source}")]
    Pipeline {
        /// Which file or object.
        what: String,
        /// Why.
        source: irfront_core::CoreError,
    },
    /// Camera intrinsics calibration failed.
    #[error("calib intrinsics: {0}")]
    Intrinsics(#[from] irfront_calib::intrinsics::IntrinsicsError),
    /// A configuration key is invalid.
    #[error("{path}: {key}: {reason}")]
    Config {
        /// The configuration file.
        path: PathBuf,
        /// The dotted key.
        key: String,
        /// Why.
        reason: String,
    },
    /// A file could not be created, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: mcap: {source}")]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// Why.
        source: ::mcap::McapError,
    },
    /// The frame source failed beyond recovery.
    #[error("source: {0}")]
    Source(#[from] SourceError),
    /// The simulator could not be started (the simulator's own error, kept as the
    /// source; boxed so that this type does not name the simulator crate).
    #[error("simulator: {0}")]
    Simulator(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The telemetry thread could not be started.
    #[error("telemetry: {0}")]
    Telemetry(#[source] std::io::Error),
    /// A value could not be encoded for the log (e.g. the rig as TOML for the MCAP).
    #[error("{what}: {source}")]
    Encode {
        /// What was being encoded.
        what: &'static str,
        /// Why.
        source: toml::ser::Error,
    },
    /// `irfront detect` could not run.
    #[error("{0}")]
    Detect(#[from] crate::detect::DetectError),
    /// A worker thread panicked or could not be spawned.
    #[error("thread {0} failed")]
    Thread(&'static str),
}

impl RuntimeError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
