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
//! **Tracking.** [`FiducialDetector::detect`] keeps a track per fiducial: after a frame
//! that found at least [`MIN_LOCK`] quads, the next call searches only a window around
//! each one's *predicted* place, and falls back to a full search only when one of
//! them is not found in its window (a real loss: occluded, or moved further than it
//! ever did). Each track's [`motion::Motion`] predicts the next centroid from the last
//! [`motion::HISTORY`] ones (the last, their mean or their trend, whichever has
//! predicted best — under airframe vibration, whose jitter is close to independent
//! from frame to frame, that is the mean) and gives the window's motion allowance
//! (the *reach*) from the errors those predictions made; the window is the smallest
//! of a preallocated set of square sizes that holds the quad, the refinement's margin
//! and the reach (the high-pass there is the window mean). A full search's quads
//! continue the tracks they are near, so a fallback teaches the windows the larger
//! motion. The pipeline can therefore just call `detect` every frame;
//! [`FiducialDetector::set_tracks`] lets it narrow the tracks to the quads pose
//! identification used (keeping their motion), and [`FiducialDetector::reset_tracking`]
//! forces the next call to search the full frame. [`FiducialDetector::counts`] counts
//! tracked, fallback and full-search frames and their pixels.
//! [`FiducialDetector::detect_tracked`] is the stateless form: windows around given
//! quads, each expected where it was.
//!
//! All buffers are sized in `new`; detection allocates nothing.
//!
//! **Measured** (synthetic scenes of `synth`, feature `test-utils`; NETD 25 mK, 51 px fiducials): corner
//! RMS 0.013–0.026 px bright, dark, rolled, oblique, peeled and strongly distorted; on
//! the `sim` branch's `flight` frames 0.018–0.028 px (1024²). **Known limits:** a
//! sharp front crossing a fiducial costs ≈ 0.04–0.08 px there; the `sim` `tunnel`
//! scenario (oblique view of a curved surface) shows a systematic 0.13–0.25 px that
//! lens undistortion does not change — the sides are fitted as straight lines.

pub mod boxblur;
pub mod config;
pub mod contour;
pub mod detector;
pub mod motion;
pub mod polygon;
pub mod prefilter;
pub mod refine;
pub mod search;
#[cfg(any(test, feature = "test-utils"))]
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
    /// Side of the largest tracking window searched, px (0: none).
    pub window_px: usize,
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

/// Frames [`FiducialDetector::detect`] searched, by how, and the pixels each kind cost
/// (cumulative since the detector was made).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TrackCounts {
    /// Frames searched in full because nothing was tracked.
    pub full: u64,
    /// Frames found entirely in the tracking windows.
    pub tracked: u64,
    /// Frames whose tracking lost a fiducial and fell back to the full search.
    pub fallback: u64,
    /// Pixels pre-filtered in `full` frames.
    pub pixels_full: u64,
    /// Pixels pre-filtered in `tracked` frames.
    pub pixels_tracked: u64,
    /// Pixels pre-filtered in `fallback` frames (windows and full frame).
    pub pixels_fallback: u64,
}

impl TrackCounts {
    /// Counts one detection.
    pub fn add(&mut self, s: &DetectStats) {
        let px = s.pixels_searched as u64;
        match s.mode {
            SearchMode::Full => {
                self.full += 1;
                self.pixels_full += px;
            }
            SearchMode::Tracked => {
                self.tracked += 1;
                self.pixels_tracked += px;
            }
            SearchMode::TrackedFallback => {
                self.fallback += 1;
                self.pixels_fallback += px;
            }
        }
    }

    /// Frames counted.
    pub fn frames(&self) -> u64 {
        self.full + self.tracked + self.fallback
    }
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
