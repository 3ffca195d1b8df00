//! # irfront-calib
//!
//! Fitting calibrations on the ground: the radiometric calibration from uniform-plate
//! stacks, and (later) camera intrinsics from chessboard images.
#![deny(missing_docs)]

pub mod intrinsics;
pub mod radiometric;
