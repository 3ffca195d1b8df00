//! Radiometric front-end (paper §4): raw counts → gain/offset → temperature → bad pixels
//! rebuilt → minus freestream → divided by its Gaussian low-pass: the local fractional
//! variation of heat transfer, hence of shear stress.

pub mod badfix;
pub mod calibration;
pub mod lut;
pub mod stage;

pub use calibration::{BadPixel, PlanckCurve, RadiometricCalibration};
pub use stage::{Radiometry, RadiometryStats};

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests;
