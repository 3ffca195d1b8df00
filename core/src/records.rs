//! The compact results the pipeline hands to its sinks (MCAP, CSV, telemetry).
//! Sizes are fixed at start-up from the rig: one front slot per grid row.

use crate::transform::Pose;

/// The transition front of one frame: for each grid row i (z = z_max − i·pitch),
/// the front's x in mm, or NaN where no front was found or it left the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontLine {
    /// Front x per grid row, mm (NaN = none). Length = grid height, fixed.
    pub x_mm: Vec<f32>,
    /// Chord fraction per grid row (NaN = none).
    pub xc: Vec<f32>,
}

impl FrontLine {
    /// An empty front for a grid of `rows` rows.
    pub fn new(rows: usize) -> Self {
        Self {
            x_mm: vec![f32::NAN; rows],
            xc: vec![f32::NAN; rows],
        }
    }

    /// Marks every row as "none".
    pub fn clear(&mut self) {
        self.x_mm.fill(f32::NAN);
        self.xc.fill(f32::NAN);
    }

    /// How many rows have a front.
    pub fn n_valid(&self) -> usize {
        self.x_mm.iter().filter(|x| x.is_finite()).count()
    }
}

/// Why a frame has no pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoPoseReason {
    /// Fewer than three fiducial candidates survived.
    FiducialsNotFound,
    /// The three candidates could not be identified unambiguously.
    Ambiguous,
    /// The fit converged but its reprojection error is too high.
    HighReprojection,
    /// The solver failed.
    SolverFailed,
}

/// The pose of one frame with its quality figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// Model → camera.
    pub pose: Pose,
    /// RMS reprojection error of the 12 fiducial corners, px.
    pub reproj_rms_px: f64,
    /// 6×6 covariance of (rvec, t), row-major.
    pub covariance: [f64; 36],
    /// RMS mapping uncertainty on the grid induced by the pose covariance, mm.
    pub mapping_sigma_mm: f64,
    /// The 12 detected corners in pixels, in rig order (fiducial-major).
    pub corners_px: [[f64; 2]; 12],
}

/// The per-burst summary (FORMAT.md `summary.csv` plus the per-frame dominants).
#[derive(Debug, Clone, PartialEq)]
pub struct BurstSummary {
    /// Burst number.
    pub burst: i64,
    /// Frames in the burst.
    pub n_frames: usize,
    /// Frames that produced a front.
    pub n_used: usize,
    /// Abscissa of the maximum of the aggregate PDF, x/c (NaN if none).
    pub dominant_xc: f64,
    /// SEM of the per-frame dominants combined with the mapping uncertainty, x/c.
    pub uncertainty_xc: f64,
    /// SEM of the per-frame dominants, x/c.
    pub sem_xc: f64,
    /// Mean of all front points, x/c.
    pub mean_xc: f64,
    /// Median of all front points, x/c.
    pub median_xc: f64,
    /// First frame's time, s.
    pub t_start_s: f64,
    /// Last frame's time, s.
    pub t_end_s: f64,
    /// Per-frame dominant x/c of the frames used.
    pub frame_dominants_xc: Vec<f64>,
    /// Signal-quality and contamination figures (FORMAT.md §3 quality columns).
    pub quality: BurstQuality,
}

/// Signal-quality and contamination figures of one burst: the quality columns of
/// FORMAT.md §3 `summary.csv` (`rows_decided, contrast_k, cnr, wedges, span_lost`).
/// NaN where the burst gives no basis for a figure (no used frame, no decided row).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BurstQuality {
    /// Fraction of grid rows whose front was decided, mean over the used frames.
    pub rows_decided: f64,
    /// |laminar − turbulent| wall temperature just either side of the front, K (median
    /// over the burst's decided rows).
    pub contrast_k: f64,
    /// `contrast_k` over the temporal noise of one sensor pixel (K) measured on the frames.
    pub cnr: f64,
    /// Turbulent wedges (bugstrikes, roughness) located in the burst.
    pub wedges: u32,
    /// Fraction of the grid's span whose front is cut short by those wedges.
    pub span_lost: f64,
}

impl BurstQuality {
    /// No figures yet: every number NaN, no wedges.
    pub const UNKNOWN: Self = Self {
        rows_decided: f64::NAN,
        contrast_k: f64::NAN,
        cnr: f64::NAN,
        wedges: 0,
        span_lost: f64::NAN,
    };
}

impl Default for BurstQuality {
    fn default() -> Self {
        Self::UNKNOWN
    }
}

impl BurstSummary {
    /// An empty summary (burst 0, no frames, every number NaN) whose per-frame list
    /// holds `capacity` dominants without reallocating (the pipeline uses
    /// [`crate::pipeline::MAX_FRAMES_PER_BURST`]).
    pub fn empty(capacity: usize) -> Self {
        Self {
            burst: 0,
            n_frames: 0,
            n_used: 0,
            dominant_xc: f64::NAN,
            uncertainty_xc: f64::NAN,
            sem_xc: f64::NAN,
            mean_xc: f64::NAN,
            median_xc: f64::NAN,
            t_start_s: f64::NAN,
            t_end_s: f64::NAN,
            frame_dominants_xc: Vec::with_capacity(capacity),
            quality: BurstQuality::UNKNOWN,
        }
    }
}
