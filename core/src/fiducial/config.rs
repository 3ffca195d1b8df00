//! Detector settings, derived from the rig with documented defaults.

use crate::CoreError;
use crate::camera::CameraModel;
use crate::rig::{Polarity, Rig};

/// Which median filter the pre-filter uses (§5.1: "spatially median-filtered").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MedianSize {
    /// No median filter.
    None,
    /// 3×3 median.
    Three,
    /// 5×5 median.
    Five,
}

/// Every knob of the fiducial detector. Build with [`FiducialConfig::from_rig`] and
/// adjust fields as needed; [`FiducialConfig::validate`] runs in the detector's `new`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiducialConfig {
    /// Fiducial polarity after which the filtered image is made "fiducials bright".
    pub polarity: Polarity,
    /// Expected fiducial side in the image, px. Default: the rig's mean fiducial side
    /// (mm) × an image scale that assumes the layout of fiducials and grid spans 80 %
    /// of the sensor's longer side.
    pub expected_side_px: f64,
    /// σ of the low-pass subtracted for the high-pass, px. Default 2 × expected side.
    pub highpass_sigma_px: f32,
    /// Median filter after the high-pass. Default 3×3.
    pub median: MedianSize,
    /// σ of the final Gaussian smoothing, px. Default 1.0.
    pub smooth_sigma_px: f32,
    /// Number of threshold levels, spread evenly over `level_range` × the filtered
    /// image's maximum. Default 12.
    pub n_levels: usize,
    /// Number of levels in a tracking window (same range). Default 6: a window holds
    /// one known fiducial, so fewer levels suffice, and border following is the
    /// largest cost of a window search after the pre-filter.
    pub track_levels: usize,
    /// Lowest and highest level as fractions of the filtered maximum. Default 0.08..0.85.
    pub level_range: (f32, f32),
    /// Shortest accepted quad side, px. Default max(6, expected/4).
    pub min_side_px: f64,
    /// Longest accepted quad side, px. Default min(4 × expected, sensor's shorter side / 2).
    pub max_side_px: f64,
    /// Smallest accepted interior angle, degrees (skew limit). Default 35°.
    pub min_angle_deg: f64,
    /// Largest accepted ratio of the longest to the shortest side. Default 3.5.
    pub max_aspect: f64,
    /// Douglas–Peucker tolerance as a fraction of the contour perimeter. Default 0.025.
    pub rdp_frac: f64,
    /// Largest RMS distance of the contour from its quad, as a fraction of the mean side
    /// (at least 0.75 px). Default 0.04.
    pub max_fit_frac: f64,
    /// Samples within this fraction of the side length from a corner are ignored by the
    /// refinement (at least 2 px), so a peeled corner does not bias the lines. Default 0.15.
    pub corner_margin_frac: f64,
    /// Largest accepted RMS of the refined edge samples, px. Default 0.5.
    pub max_edge_rms_px: f64,
    /// Side of the square search window used by tracking, px. Default
    /// clamp(4 × expected side, 64, sensor's shorter side).
    pub track_window_px: usize,
    /// The camera whose lens distortion the refinement removes before fitting the
    /// (then straight) sides; `None` fits straight lines in the distorted image.
    /// Default: the rig's camera when any distortion coefficient is non-zero.
    pub camera: Option<CameraModel>,
    /// The motion allowance (reach, either axis) of a track before any motion has been
    /// observed, as a fraction of its mean side; from the second frame on the reach comes
    /// from the observed frame-to-frame motion ([`super::motion::Motion`]), which it
    /// learns from the first tracked frame on. Default 0.12 (≈ 6 px for a 50 px
    /// fiducial: with the refinement's 16 px margin a rolled fiducial still fits the
    /// 108 px window, under a quarter of a 512² frame's pixels for three).
    pub track_match_frac: f64,
}

impl FiducialConfig {
    /// Defaults derived from the rig (see each field).
    pub fn from_rig(rig: &Rig) -> Self {
        let (w, h) = (rig.camera.width, rig.camera.height);
        let mut side_mm = 0.0;
        let mut n = 0usize;
        let (mut x0, mut x1) = (rig.grid.x_min_mm, rig.grid.x_max_mm);
        let (mut z0, mut z1) = (rig.grid.z_min_mm, rig.grid.z_max_mm);
        for f in &rig.fiducial {
            let c = &f.corners_mm;
            for i in 0..c.len() {
                let p = c[i];
                let q = c[(i + 1) % c.len()];
                side_mm +=
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                n += 1;
                x0 = x0.min(p[0]);
                x1 = x1.max(p[0]);
                z0 = z0.min(p[2]);
                z1 = z1.max(p[2]);
            }
        }
        let side_mm = if n > 0 { side_mm / n as f64 } else { 51.0 };
        let extent = (x1 - x0).max(z1 - z0).max(1.0);
        let px_per_mm = 0.8 * w.max(h) as f64 / extent;
        let expected = (side_mm * px_per_mm).clamp(8.0, w.min(h) as f64 / 3.0);
        let mut cfg = Self::with_expected_side(rig.fiducials.polarity, expected, w, h);
        if rig.camera.dist.iter().any(|&d| d != 0.0) {
            cfg.camera = Some(CameraModel::from(&rig.camera));
        }
        cfg
    }

    /// Defaults for a given expected side length (px) on a `width × height` sensor.
    pub fn with_expected_side(
        polarity: Polarity,
        expected_side_px: f64,
        width: usize,
        height: usize,
    ) -> Self {
        let short = width.min(height);
        Self {
            polarity,
            expected_side_px,
            highpass_sigma_px: (2.0 * expected_side_px) as f32,
            median: MedianSize::Three,
            smooth_sigma_px: 1.0,
            n_levels: 12,
            track_levels: 6,
            level_range: (0.08, 0.85),
            min_side_px: (expected_side_px / 4.0).max(6.0),
            max_side_px: (4.0 * expected_side_px).min(short as f64 / 2.0),
            min_angle_deg: 35.0,
            max_aspect: 3.5,
            rdp_frac: 0.025,
            max_fit_frac: 0.04,
            corner_margin_frac: 0.15,
            max_edge_rms_px: 0.5,
            track_window_px: ((4.0 * expected_side_px).ceil() as usize).clamp(64.min(short), short),
            camera: None,
            track_match_frac: 0.12,
        }
    }

    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(CoreError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(self.expected_side_px.is_finite() && self.expected_side_px >= 4.0) {
            return bad("expected_side_px", self.expected_side_px, "must be >= 4");
        }
        if !(self.highpass_sigma_px.is_finite() && self.highpass_sigma_px >= 2.0) {
            return bad(
                "highpass_sigma_px",
                self.highpass_sigma_px as f64,
                "must be >= 2",
            );
        }
        if !(self.smooth_sigma_px.is_finite() && self.smooth_sigma_px > 0.0) {
            return bad(
                "smooth_sigma_px",
                self.smooth_sigma_px as f64,
                "must be positive",
            );
        }
        if !(1..=64).contains(&self.n_levels) {
            return bad("n_levels", self.n_levels as f64, "must be 1..=64");
        }
        if !(1..=64).contains(&self.track_levels) {
            return bad("track_levels", self.track_levels as f64, "must be 1..=64");
        }
        let (lo, hi) = self.level_range;
        if !(lo > 0.0 && hi < 1.0 && lo <= hi) {
            return bad("level_range", lo as f64, "needs 0 < low <= high < 1");
        }
        if !(self.min_side_px >= 3.0 && self.max_side_px > self.min_side_px) {
            return bad("min_side_px", self.min_side_px, "needs 3 <= min < max");
        }
        if !(self.min_angle_deg > 0.0 && self.min_angle_deg < 90.0) {
            return bad("min_angle_deg", self.min_angle_deg, "must be in (0, 90)");
        }
        if self.max_aspect.is_nan() || self.max_aspect < 1.0 {
            return bad("max_aspect", self.max_aspect, "must be >= 1");
        }
        if !(self.rdp_frac > 0.0 && self.rdp_frac < 0.2) {
            return bad("rdp_frac", self.rdp_frac, "must be in (0, 0.2)");
        }
        if self.max_fit_frac.is_nan() || self.max_fit_frac <= 0.0 {
            return bad("max_fit_frac", self.max_fit_frac, "must be positive");
        }
        if !(self.corner_margin_frac >= 0.0 && self.corner_margin_frac < 0.4) {
            return bad(
                "corner_margin_frac",
                self.corner_margin_frac,
                "must be in [0, 0.4)",
            );
        }
        if self.max_edge_rms_px.is_nan() || self.max_edge_rms_px <= 0.0 {
            return bad("max_edge_rms_px", self.max_edge_rms_px, "must be positive");
        }
        if self.track_window_px < 16 {
            return bad(
                "track_window_px",
                self.track_window_px as f64,
                "must be >= 16",
            );
        }
        if self.track_match_frac.is_nan() || self.track_match_frac <= 0.0 {
            return bad(
                "track_match_frac",
                self.track_match_frac,
                "must be positive",
            );
        }
        Ok(())
    }
}
