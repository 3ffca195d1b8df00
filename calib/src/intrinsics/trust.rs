//! Whether a calibration can be trusted: the warnings [`super::calibrate`] attaches
//! (and `calib intrinsics` prints on stderr and in its report) when the RMS, the
//! worst view, the coverage of the sensor or the parameters' σ say it cannot.
//!
//! Thresholds (named below) are for a chessboard detected to a few hundredths of a
//! pixel: a good calibration of the issue-12 set has RMS ≈ 0.02–0.06 px, every view
//! within 2× of it, corners in most of the sensor and σ(fx) ≈ 0.01 %.

use irfront_core::camera::CameraModel;
use nalgebra::DMatrix;

use super::IntrinsicsResult;

/// RMS reprojection error above which the corners or the model are suspect, px.
pub const MAX_RMS_PX: f64 = 0.3;
/// A view whose RMS exceeds this multiple of the median view's RMS (and
/// [`WORST_VIEW_FLOOR_PX`]) is reported: a mis-detected board or a moved one (the
/// median, because the bad view itself inflates the overall RMS).
pub const WORST_VIEW_FACTOR: f64 = 3.0;
/// Below this a view's RMS is never reported, px.
pub const WORST_VIEW_FLOOR_PX: f64 = 0.1;
/// Sensor cells per side of the coverage grid.
pub const COVERAGE_CELLS: usize = 8;
/// Fraction of the coverage cells that must hold corners.
pub const MIN_COVERAGE: f64 = 0.5;
/// Warn when this many of the sensor's four corner cells hold no corner.
pub const MIN_EMPTY_CORNER_CELLS: usize = 2;
/// Largest relative σ of fx or fy.
pub const MAX_REL_SIGMA_F: f64 = 0.002;
/// Largest σ of cx or cy, px.
pub const MAX_SIGMA_C_PX: f64 = 2.0;
/// Largest σ of the distortion displacement (all distortion terms' uncertainty
/// together, with their correlations), over the covered area, px.
pub const MAX_SIGMA_PROJECTION_PX: f64 = 0.25;

/// Fraction of the [`COVERAGE_CELLS`]² sensor cells that hold at least one corner.
pub fn coverage(r: &IntrinsicsResult) -> f64 {
    let n = COVERAGE_CELLS;
    let (w, h) = (r.camera.width as f64, r.camera.height as f64);
    let mut hit = vec![false; n * n];
    for p in r.image_points.iter().flatten() {
        let i = ((p[0] + 0.5) / w * n as f64).floor();
        let j = ((p[1] + 0.5) / h * n as f64).floor();
        if (0.0..n as f64).contains(&i) && (0.0..n as f64).contains(&j) {
            hit[j as usize * n + i as usize] = true;
        }
    }
    hit.iter().filter(|&&b| b).count() as f64 / (n * n) as f64
}

/// Whether each of the sensor's four corner cells holds a corner.
fn corner_cells_covered(r: &IntrinsicsResult) -> [bool; 4] {
    let n = COVERAGE_CELLS as f64;
    let (cw, ch) = (r.camera.width as f64 / n, r.camera.height as f64 / n);
    let (w, h) = (r.camera.width as f64, r.camera.height as f64);
    let mut out = [false; 4];
    for p in r.image_points.iter().flatten() {
        let (u, v) = (p[0] + 0.5, p[1] + 0.5);
        let (l, t, rt, b) = (u < cw, v < ch, u > w - cw, v > h - ch);
        out[0] |= l && t;
        out[1] |= rt && t;
        out[2] |= rt && b;
        out[3] |= l && b;
    }
    out
}

/// The largest σ of the distortion displacement at the corners of the calibration,
/// from the covariance block of the free distortion terms, px. (The focal length
/// and principal point are left out: with the poses held fixed their σ would be
/// inflated by their strong correlation with the board distances.)
pub fn projection_sigma_px(r: &IntrinsicsResult, cov: &DMatrix<f64>) -> f64 {
    let cam = CameraModel::from(&r.camera);
    let free = r.model.free_params();
    let mut worst: f64 = 0.0;
    for p in r.image_points.iter().flatten() {
        let Some((x, y)) = cam.undistort_pixel(p[0], p[1]) else {
            continue;
        };
        let j = super::lm::intrinsics_jacobian_at(&cam, x, y);
        for row in j {
            let mut v = 0.0;
            for (a, &ia) in free.iter().enumerate().filter(|(_, i)| **i >= 4) {
                for (b, &ib) in free.iter().enumerate().filter(|(_, i)| **i >= 4) {
                    v += row[ia] * cov[(a, b)] * row[ib];
                }
            }
            worst = worst.max(v.max(0.0).sqrt());
        }
    }
    worst
}

/// The reasons `r` cannot be trusted (empty when none); `cov` is the covariance of
/// the free intrinsics, `None` when it could not be computed (itself a warning).
pub fn assess(r: &IntrinsicsResult, cov: Option<&DMatrix<f64>>) -> Vec<String> {
    let mut w = Vec::new();
    if r.rms_px > MAX_RMS_PX {
        w.push(format!(
            "calibration not trusted: RMS reprojection error {:.3} px > {MAX_RMS_PX} px (corners mis-detected, or the wrong distortion model)",
            r.rms_px
        ));
    }
    let mut sorted = r.per_view_rms_px.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let floor = (WORST_VIEW_FACTOR * median).max(WORST_VIEW_FLOOR_PX);
    for (v, &e) in r.per_view_rms_px.iter().enumerate() {
        if e > floor {
            let name = r.view_names.get(v).map_or("?", String::as_str);
            w.push(format!(
                "calibration not trusted: {name} has RMS {e:.3} px, {:.1}x the median view's {median:.3} px (a mis-detected or moving board; drop it)",
                e / median.max(1e-12),
            ));
        }
    }
    if r.coverage < MIN_COVERAGE {
        w.push(format!(
            "calibration not trusted: corners cover only {:.0} % of the sensor (in {COVERAGE_CELLS}x{COVERAGE_CELLS} cells; want {:.0} %): the distortion is extrapolated elsewhere; add views near the edges",
            100.0 * r.coverage,
            100.0 * MIN_COVERAGE
        ));
    }
    let cc = corner_cells_covered(r);
    let names = ["top-left", "top-right", "bottom-right", "bottom-left"];
    let missing: Vec<&str> = names
        .iter()
        .zip(cc)
        .filter(|(_, c)| !c)
        .map(|(n, _)| *n)
        .collect();
    if missing.len() >= MIN_EMPTY_CORNER_CELLS {
        w.push(format!(
            "no board reached the {} corner(s) of the sensor: the distortion there is extrapolated; add views reaching into them",
            missing.join(", ")
        ));
    }
    let s = &r.sigma;
    let c = &r.camera;
    match cov {
        None => w.push(
            "calibration not trusted: no parameter covariance (no more corners than parameters)"
                .into(),
        ),
        Some(cov) => {
            if s.fx > MAX_REL_SIGMA_F * c.fx || s.fy > MAX_REL_SIGMA_F * c.fy {
                w.push(format!(
                    "calibration not trusted: σ(fx) {:.3} px, σ(fy) {:.3} px exceed {:.1} % of the focal length; tilt the board more",
                    s.fx,
                    s.fy,
                    100.0 * MAX_REL_SIGMA_F
                ));
            }
            if s.cx > MAX_SIGMA_C_PX || s.cy > MAX_SIGMA_C_PX {
                w.push(format!(
                    "calibration not trusted: σ(cx) {:.2} px, σ(cy) {:.2} px exceed {MAX_SIGMA_C_PX} px",
                    s.cx, s.cy
                ));
            }
            let sp = projection_sigma_px(r, cov);
            if sp > MAX_SIGMA_PROJECTION_PX {
                w.push(format!(
                    "calibration not trusted: the distortion terms' uncertainty moves a corner by up to {sp:.2} px (σ) where the boards were (> {MAX_SIGMA_PROJECTION_PX} px); they are poorly determined: more views, or a simpler model"
                ));
            }
        }
    }
    w
}
