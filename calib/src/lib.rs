//! # irfront-calib
//!
//! Fitting calibrations on the ground: the radiometric calibration from uniform-plate
//! stacks, and (later) camera intrinsics from chessboard images; the calibration
//! directory the runtime loads.
#![deny(missing_docs)]

pub mod bad_pixels;
pub mod error;
pub mod file;
pub mod npy;
pub mod planck_fit;
pub mod plate_stats;
pub mod radiometric;
pub mod synth;

pub use error::CalibError;
