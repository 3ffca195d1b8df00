//! The error type of `irfront-calib`.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong fitting, saving or loading a calibration.
#[derive(Debug, Error)]
pub enum CalibError {
    /// Not enough data.
    #[error("radiometric calibration needs {need}, got {got}")]
    NotEnoughData {
        /// What was needed.
        need: &'static str,
        /// What was given.
        got: String,
    },
    /// Frames or arrays of different sizes.
    #[error("size mismatch in {what}: expected {expected_w}x{expected_h}, got {got_w}x{got_h}")]
    SizeMismatch {
        /// Which data.
        what: String,
        /// Expected width.
        expected_w: usize,
        /// Expected height.
        expected_h: usize,
        /// Actual width.
        got_w: usize,
        /// Actual height.
        got_h: usize,
    },
    /// The counts → temperature fit failed.
    #[error("Planck curve fit failed: {reason}")]
    CurveFit {
        /// Why.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file's bytes do not match the checksum recorded in `calibration.toml`.
    #[error("{path}: CRC32 mismatch (expected {expected:08X}, got {got:08X})")]
    Checksum {
        /// The file.
        path: PathBuf,
        /// Recorded CRC32.
        expected: u32,
        /// CRC32 of the bytes read.
        got: u32,
    },
    /// A file is malformed.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}
