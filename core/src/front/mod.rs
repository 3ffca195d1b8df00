//! Transition-front detection on the grid image (paper §6).
//!
//! The chain, on a copy of the %-variation grid image: float histogram equalisation →
//! median → Gaussian low-pass at the configured cutoff wavelength → Sobel → projection
//! onto the characteristic directions ([`feature`]) → iterative selection with
//! turbulent-wedge suppression and a span-wise median ([`select`]).

pub mod coarse;
pub mod detector;
pub mod feature;
pub mod masked;
pub mod select;
#[cfg(any(test, feature = "test-utils"))]
pub mod synth;

#[cfg(test)]
pub(crate) mod tests;

pub use detector::{FrontDetector, FrontStats, FrontTimings};
pub use masked::MaskedBlur;
