//! Resampling of the sensor image onto the model grid (paper §5.3).
//!
//! [`GridMap`] holds, for every grid cell, the sensor position its model point
//! `(x, Y(x, z), z)` projects to under the current pose (NaN where the point is behind
//! the camera or off the sensor); [`Lanczos`] then interpolates the sensor image at those
//! exact floating-point positions. The pipeline builds the map exactly on an adaptive
//! lattice and bilinearly in between, within [`MAP_TOL_PX`] of the exact map
//! ([`lattice`]).

#[cfg(target_arch = "x86_64")]
mod avx;
pub mod lanczos;
pub mod lattice;
pub mod map;

pub use lanczos::Lanczos;
pub use map::{CellProjector, GridMap};

/// The pipeline's bound on |interpolated − exact| map position, sensor pixels
/// ([`GridMap::build_interpolated`]): 0.01 px moves a Lanczos sample by at most
/// 0.01 × the local image gradient per pixel, far below the sensor noise.
pub const MAP_TOL_PX: f64 = 0.01;
