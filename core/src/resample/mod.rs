//! Resampling of the sensor image onto the model grid (paper §5.3).
//!
//! [`GridMap`] holds, for every grid cell, the sensor position its model point
//! `(x, Y(x, z), z)` projects to under the current pose (NaN where the point is behind
//! the camera or off the sensor); [`Lanczos`] then interpolates the sensor image at those
//! exact floating-point positions.

pub mod lanczos;
pub mod map;

pub use lanczos::Lanczos;
pub use map::GridMap;
