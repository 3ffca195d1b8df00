//! [`select_model`]: the distortion model chosen by held-out residual.
//!
//! The views are split into [`FOLDS`] folds (view `v` in fold `v mod F`); for each
//! candidate model and fold the camera is fitted on the other folds, then every
//! held-out view gets its own pose fitted with that camera fixed, and its corners'
//! residuals are summed. The held-out RMS rewards a model that predicts boards it
//! was not fitted to, so terms that only chase noise (the rational terms running
//! away together, k1 and k4 cancelling) lose. Among models within
//! [`TIE_FRACTION`] of the best, the simplest wins.

use irfront_core::camera::CameraModel;
use nalgebra::Matrix3;

use super::IntrinsicsError;
use super::calibrate::{DistortionModel, fit};
use super::lm::{Problem, State};
use super::zhang::{homography, pose_from_homography};

/// Folds of the cross-validation (fewer when there are fewer views than
/// `FOLDS · 2`).
pub const FOLDS: usize = 4;
/// Models whose held-out RMS is within this fraction of the best count as tied.
pub const TIE_FRACTION: f64 = 0.01;

/// The summed squared residual of `view` with its pose fitted to `cam`
/// (`None` if no pose could be started).
fn held_out_cost(cam: &CameraModel, obj: &[[f64; 2]], view: &[[f64; 2]]) -> Option<f64> {
    // Start from the homography of the undistorted (normalised) corners.
    let (o, found) = super::present(obj, view);
    let und: Option<Vec<[f64; 2]>> = found
        .iter()
        .map(|p| cam.undistort_pixel(p[0], p[1]).map(|(x, y)| [x, y]))
        .collect();
    let hm: Matrix3<f64> = homography(&o, &und?)?;
    let pose = pose_from_homography(&hm, [1.0, 1.0, 0.0, 0.0])?;
    let views = [view.to_vec()];
    let p = Problem {
        obj,
        views: &views,
        free: &[],
    };
    let s = p
        .solve(State {
            cam: *cam,
            poses: vec![pose],
        })
        .state;
    Some(p.residuals(&s).iter().map(|e| e * e).sum())
}

/// Held-out RMS of `model` on `image_points`, pixels.
pub fn held_out_rms(
    obj: &[[f64; 2]],
    image_points: &[Vec<[f64; 2]>],
    width: usize,
    height: usize,
    model: DistortionModel,
) -> Result<f64, IntrinsicsError> {
    let n = image_points.len();
    let folds = FOLDS.min(n / 2).max(2);
    let (mut sum, mut count) = (0.0, 0usize);
    for f in 0..folds {
        let train: Vec<Vec<[f64; 2]>> = (0..n)
            .filter(|v| v % folds != f)
            .map(|v| image_points[v].clone())
            .collect();
        let sol = fit(obj, &train, width, height, model)?;
        for v in (0..n).filter(|v| v % folds == f) {
            let c = held_out_cost(&sol.state.cam, obj, &image_points[v]).ok_or_else(|| {
                IntrinsicsError::Degenerate {
                    reason: format!("view {v}: no pose with the camera of the other views"),
                }
            })?;
            sum += c;
            count += image_points[v]
                .iter()
                .filter(|p| !super::is_missing(p))
                .count();
        }
    }
    Ok((sum / count.max(1) as f64).sqrt())
}

/// Chooses among `candidates` (simplest first) by held-out RMS; returns the choice
/// and every candidate's held-out RMS. A candidate whose fit fails is left out; if
/// all fail, the first error is returned.
pub fn select_model(
    obj: &[[f64; 2]],
    image_points: &[Vec<[f64; 2]>],
    width: usize,
    height: usize,
    candidates: &[DistortionModel],
) -> Result<(DistortionModel, Vec<(DistortionModel, f64)>), IntrinsicsError> {
    let mut scores = Vec::new();
    let mut first_err = None;
    for &m in candidates {
        match held_out_rms(obj, image_points, width, height, m) {
            Ok(r) if r.is_finite() => scores.push((m, r)),
            Ok(r) => {
                first_err.get_or_insert(IntrinsicsError::Degenerate {
                    reason: format!("{}: held-out RMS {r}", m.name()),
                });
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    let Some(best) = scores.iter().map(|s| s.1).reduce(f64::min) else {
        return Err(first_err.unwrap_or(IntrinsicsError::InvalidArgument(
            "no distortion model to choose from".into(),
        )));
    };
    let choice = scores
        .iter()
        .find(|s| s.1 <= best * (1.0 + TIE_FRACTION))
        .map_or(candidates[0], |s| s.0);
    Ok((choice, scores))
}
