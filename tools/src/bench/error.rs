//! The error type of the benchmark harness.

use thiserror::Error;

/// Everything that can stop a benchmark run.
#[derive(Debug, Error)]
pub enum BenchError {
    /// The simulator could not build the scenario.
    #[error("simulator: {0}")]
    Sim(#[from] crate::sim::SimError),
    /// The radiometric calibration fit failed.
    #[error("calibration fit: {0}")]
    Calib(#[from] irfront_calib::error::CalibError),
    /// A pipeline stage or kernel failed.
    #[error("pipeline: {0}")]
    Core(#[from] irfront_core::CoreError),
    /// A rayon pool could not be built.
    #[error("rayon pool of {threads} threads: {source}")]
    Pool {
        /// Requested threads.
        threads: usize,
        /// The cause.
        source: rayon::ThreadPoolBuildError,
    },
    /// A configuration value is out of range.
    #[error("invalid option {name} = {value}: {reason}")]
    Option {
        /// The option.
        name: &'static str,
        /// Its value.
        value: String,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// Writing the OpenCV inputs or running the script failed.
    #[error("OpenCV side-by-side: {what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The cause.
        source: std::io::Error,
    },
    /// `irfront replay` failed (end-to-end part).
    #[error("irfront replay: {0}")]
    Replay(String),
    /// The OpenCV script failed or printed something that is not its JSON.
    #[error("OpenCV side-by-side script: {0}")]
    Script(String),
}
