//! Fiducial detection and tracking (paper §5.1).
//!
//! [`FiducialDetector`] finds the square fiducials in a temperature image (°C) and
//! returns them as [`Quad`](crate::quad::Quad)s with sub-pixel corners:
//!
//! 1. **Pre-filter** ([`prefilter`]): high-pass at the fiducial scale (image minus an
//!    approximately Gaussian blur of σ ≈ 2 × the fiducial side, [`boxblur`]), sign
//!    flip for dark fiducials, 3×3 median, σ = 1 px Gaussian; Sobel gradients kept.
//! 2. **Multi-threshold contours** ([`contour`]): at a series of levels from low to
//!    high, the outer borders of the bright components are followed.
//! 3. **Quads** ([`polygon`]): Ramer–Douglas–Peucker to polygons; four-vertex ones (and
//!    five-vertex ones with one short side — a peeled corner) are kept unless their fit
//!    error is large, they are concave (a square always projects to a convex quad; the
//!    paper's "convex" is an erratum), highly skewed or out of size.
//! 4. **Refinement** ([`refine`]): per-pixel gradient slices across each side, Gaussian
//!    sub-pixel peaks, robust line fits ignoring the corners, corners = intersections.
//! 5. **Merging** ([`search`]): duplicates across levels keep the best-scoring one.
//!
//! **Tracking.** [`FiducialDetector::detect_tracked`] searches only windows around
//! given quads (the previous frame's; square windows from a preallocated set of sizes,
//! the smallest that holds the quad with a margin; the high-pass there is the
//! window mean) and falls back to a full search when any of them
//! is not found again. [`FiducialDetector::detect`] keeps that state itself: after a
//! frame that found at least [`MIN_LOCK`] quads, the next call tracks them; the
//! pipeline can therefore just call `detect` every frame. [`FiducialDetector::set_tracks`]
//! lets the caller narrow the tracks to the quads pose identification used, and
//! [`FiducialDetector::reset_tracking`] forces the next call to search the full frame.
//!
//! All buffers are sized in `new`; detection allocates nothing.
//!
//! **Measured** (synthetic scenes of [`synth`], NETD 25 mK, 51 px fiducials): corner
//! RMS 0.013–0.026 px bright, dark, rolled, oblique, peeled and strongly distorted; on
//! the `sim` branch's `flight` frames 0.018–0.028 px (1024²). **Known limits:** a
//! sharp front crossing a fiducial costs ≈ 0.04–0.08 px there; the `sim` `tunnel`
//! scenario (oblique view of a curved surface) shows a systematic 0.13–0.25 px that
//! lens undistortion does not change — the sides are fitted as straight lines.

pub mod boxblur;
pub mod config;
pub mod contour;
pub mod detector;
pub mod polygon;
pub mod prefilter;
pub mod refine;
pub mod search;
pub mod synth;

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests;

pub use config::{FiducialConfig, MedianSize};
pub use detector::FiducialDetector;

use polygon::Reject;

/// Most candidates one detection returns (best score first).
pub const MAX_CANDIDATES: usize = 16;

/// Most quads tracked from one frame to the next.
pub const MAX_TRACKS: usize = 8;

/// Quads a frame must yield before [`FiducialDetector::detect`] tracks them.
pub const MIN_LOCK: usize = 3;

/// How a detection searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SearchMode {
    /// The whole frame.
    #[default]
    Full,
    /// Only windows around the tracked quads, and every one was found again.
    Tracked,
    /// Tracking lost a quad, so the whole frame was searched as well.
    TrackedFallback,
}

/// What one detection did (for diagnostics and tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DetectStats {
    /// How the frame was searched.
    pub mode: SearchMode,
    /// Pixels run through the pre-filter (windows and/or full frame).
    pub pixels_searched: usize,
    /// Closed outer borders of plausible length examined, over all levels.
    pub contours: usize,
    /// Not four sides.
    pub rejected_not_quad: usize,
    /// Concave.
    pub rejected_concave: usize,
    /// Out of size limits.
    pub rejected_size: usize,
    /// Too skewed.
    pub rejected_skew: usize,
    /// Contour too far from its quad.
    pub rejected_fit: usize,
    /// Refinement failed (too few edge samples, bad lines, or edge RMS too high).
    pub rejected_refine: usize,
    /// Coarse quads not refined because a clean candidate was already at their place.
    pub duplicates: usize,
    /// Candidates returned.
    pub candidates: usize,
}

impl DetectStats {
    /// Adds the contour and shape-rejection counts of one traced level.
    fn add_shape_counts(&mut self, o: &DetectStats) {
        self.contours += o.contours;
        self.rejected_not_quad += o.rejected_not_quad;
        self.rejected_concave += o.rejected_concave;
        self.rejected_size += o.rejected_size;
        self.rejected_skew += o.rejected_skew;
        self.rejected_fit += o.rejected_fit;
    }

    fn count(&mut self, r: Reject) {
        match r {
            Reject::NotQuad => self.rejected_not_quad += 1,
            Reject::Concave => self.rejected_concave += 1,
            Reject::Size => self.rejected_size += 1,
            Reject::Skew => self.rejected_skew += 1,
            Reject::FitError => self.rejected_fit += 1,
        }
    }
}
