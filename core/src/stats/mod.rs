//! Statistical quantification of the front (paper §8): per-frame and per-burst
//! dominant transition location from the PDF of the front's x/c, with mean and median.
//!
//! **Estimator.** The PDF is a Gaussian kernel density of the x/c values (equivalently
//! the derivative of the CDF smoothed by that Gaussian) with a fixed bandwidth in chord
//! units, [`DEFAULT_BANDWIDTH_XC`] = 0.005 c, a physical choice independent of the grid
//! pitch and of the number of points. It is evaluated on a fixed x/c grid of step
//! bandwidth/10 by linear binning followed by an exact Gaussian convolution truncated
//! at 4 bandwidths; the dominant location is the maximum with a parabolic refinement
//! through the three bins around it. Everything is preallocated at construction.

pub mod burst;
pub mod frame;
pub mod kde;
pub mod quality;

pub use burst::BurstStats;
pub use frame::{FrameStats, FrameSummary};
pub use kde::Kde;
pub use quality::{NetdProbe, QualityStats};

/// How far either side of the front the contrast is read, mm: ΔT at `x_tr − d` minus
/// ΔT at `x_tr + d` (past the transitional ramp and the conduction blur, inside the
/// turbulent overshoot). The simulator's truth reads it at the same offset.
pub const CONTRAST_OFFSET_MM: f64 = 6.0;

/// Default KDE bandwidth, chord fractions.
pub const DEFAULT_BANDWIDTH_XC: f64 = 0.005;

/// The x/c range a rig's grid can produce: the min and max of x/c over the grid corners
/// (x/c is affine in (x, z)).
pub fn xc_range(rig: &crate::Rig) -> (f64, f64) {
    let g = &rig.grid;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for x in [g.x_min_mm, g.x_max_mm] {
        for z in [g.z_min_mm, g.z_max_mm] {
            let v = rig.xc(x, z);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}
