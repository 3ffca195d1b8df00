//! The simulator's error type.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong building a simulated camera or writing a bundle.
#[derive(Debug, Error)]
pub enum SimError {
    /// The scenario name is not one of the built-in scenarios.
    #[error(
        "unknown scenario {name:?} (expected one of: flight, tunnel, bugstrike, weak-heating, ts)"
    )]
    UnknownScenario {
        /// The name given.
        name: String,
    },
    /// An option is out of range.
    #[error("invalid option {name}: {reason}")]
    InvalidOption {
        /// Option name.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// The scenario's rig does not validate, or does not fit the sensor.
    #[error("scenario rig is invalid: {0}")]
    Rig(#[from] irfront_core::CoreError),
    /// A geometric check of the scenario failed (e.g. a fiducial off the sensor).
    #[error("scenario geometry: {0}")]
    Geometry(String),
    /// Writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The bundle writer failed.
    #[error(transparent)]
    Bundle(#[from] irfront_bundle::BundleError),
    /// Serialising `truth.json` failed.
    #[error("truth.json: {0}")]
    Json(#[from] serde_json::Error),
    /// Encoding a PNG preview failed.
    #[error("{path}: PNG encoding: {source}")]
    Png {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: png::EncodingError,
    },
}
