//! Radiometric front-end (paper §4): raw counts → gain/offset → bad pixels rebuilt →
//! temperature → minus freestream → divided by its Gaussian low-pass: the local
//! variation of shear stress.

pub mod calibration;

pub use calibration::{BadPixel, PlanckCurve, RadiometricCalibration};
