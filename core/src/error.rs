//! The error type of `irfront-core`.

use thiserror::Error;

/// Everything that can go wrong inside the pipeline crate.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// Two buffers that must have the same shape do not.
    #[error("size mismatch in {what}: expected {expected_w}x{expected_h}, got {got_w}x{got_h}")]
    SizeMismatch {
        /// Which buffer.
        what: &'static str,
        /// Expected width.
        expected_w: usize,
        /// Expected height.
        expected_h: usize,
        /// Actual width.
        got_w: usize,
        /// Actual height.
        got_h: usize,
    },
    /// A rig or configuration value is invalid.
    #[error("invalid rig: {key}: {reason}")]
    InvalidRig {
        /// The dotted key, e.g. `camera.fx` or `fiducial[1].corners_mm`.
        key: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A numerical routine did not converge.
    #[error("{what} did not converge after {iterations} iterations")]
    NoConvergence {
        /// Which routine.
        what: &'static str,
        /// Iterations spent.
        iterations: usize,
    },
    /// A parameter is outside its valid range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Why.
        reason: &'static str,
    },
}

impl CoreError {
    /// `Ok` if `got` (width, height) is `expected`, else [`CoreError::SizeMismatch`]
    /// naming `what`.
    pub fn check_size(
        what: &'static str,
        expected: (usize, usize),
        got: (usize, usize),
    ) -> Result<(), CoreError> {
        if got == expected {
            return Ok(());
        }
        Err(CoreError::SizeMismatch {
            what,
            expected_w: expected.0,
            expected_h: expected.1,
            got_w: got.0,
            got_h: got.1,
        })
    }
}
