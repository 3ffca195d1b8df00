//! # irfront-calib
//!
//! Fitting calibrations on the ground: the radiometric calibration from uniform-plate
//! stacks, camera intrinsics from chessboard images (`irfront calib intrinsics`), and the calibration
//! directory the runtime loads.
#![deny(missing_docs)]

pub mod bad_pixels;
pub mod error;
pub mod file;
pub mod intrinsics;
pub mod npy;
pub mod planck_fit;
pub mod plate_stats;
pub mod radiometric;

pub use error::CalibError;
