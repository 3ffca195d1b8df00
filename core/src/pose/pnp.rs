//! Perspective-n-point refinement by Levenberg–Marquardt on the pixel reprojection
//! error, with the analytic Jacobians of [`crate::camera`] (rvec through the Rodrigues
//! derivative). The cost is the one `cv2.solvePnP(SOLVEPNP_ITERATIVE)` minimises, the
//! update is additive in (rvec, t) as in OpenCV.
//!
//! Nothing is allocated: `JᵀJ` (6×6) and `Jᵀr` are accumulated point by point instead
//! of forming the 2N×6 Jacobian.
//!
//! The calibration's LM (`irfront-calib`, `intrinsics::lm`: intrinsics and every board
//! pose jointly) is a separate solver on purpose. It has `n_free + 6·views`
//! parameters known only at run time, so it needs dynamic matrices, per-view block
//! assembly, Jacobi column scaling and an eigen-decomposition for its covariance;
//! this one has six parameters, runs every frame and must not allocate. The two share
//! only the damping loop (about forty lines): a solver generic over the dimension would
//! bring a problem trait and nalgebra's allocator bounds into the flight loop for that,
//! and would change the convergence one of them was validated with (this one's
//! parity with `cv2.solvePnP`, the calibration's with `cv2.calibrateCamera`).

use nalgebra::{SMatrix, Vector3, Vector6};

use crate::camera::CameraModel;
use crate::transform::{Pose, RotationJacobian};

/// 6×6 matrix of the pose parameters `(rvec, t)`.
pub type Matrix6 = SMatrix<f64, 6, 6>;

/// Stopping rules of [`refine_pose_lm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmConfig {
    /// Most iterations (accepted or rejected steps).
    pub max_iterations: usize,
    /// Converged when the step is below this relative to the parameters.
    pub x_tol: f64,
    /// Converged when an accepted step lowers the cost by less than this fraction, or
    /// when the linear model predicts less than this fraction for a rejected one.
    pub f_tol: f64,
    /// Converged when the gradient's largest component is below this (px²).
    pub g_tol: f64,
}

impl Default for LmConfig {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            // The RMS is then exact to ~1e-10 relative, far below the 1e-4 px parity
            // bound with OpenCV; tighter tolerances only add rejected steps.
            x_tol: 1e-12,
            f_tol: 1e-10,
            g_tol: 1e-14,
        }
    }
}

/// A converged fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmFit {
    /// The refined pose (rvec folded into |rvec| ≤ π).
    pub pose: Pose,
    /// Sum of squared pixel residuals (both coordinates), px².
    pub sse: f64,
    /// RMS reprojection error per point, `sqrt(sse / n)`, px.
    pub rms_px: f64,
    /// `JᵀJ` at the solution (for the covariance).
    pub jtj: Matrix6,
    /// Iterations spent.
    pub iterations: usize,
}

/// Why the refinement failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LmError {
    /// Fewer than three points, or model and image counts differ.
    TooFewPoints,
    /// A point is behind the camera at the starting pose.
    BadStart,
    /// The iteration limit was hit before any stopping rule held.
    NoConvergence,
}

/// Cost, `JᵀJ` and `Jᵀr` at `pose`; `None` if a point is behind the camera.
fn evaluate(
    cam: &CameraModel,
    pose: &Pose,
    model: &[Vector3<f64>],
    image: &[[f64; 2]],
    with_jacobian: bool,
) -> Option<(f64, Matrix6, Vector6<f64>)> {
    let rot = RotationJacobian::new(&pose.rvec);
    let mut sse = 0.0;
    let mut jtj = Matrix6::zeros();
    let mut jtr = Vector6::zeros();
    for (pm, obs) in model.iter().zip(image) {
        if with_jacobian {
            let pj = cam.project_with_rotation_jacobian(&rot, &pose.t, pm)?;
            let r = nalgebra::Vector2::new(pj.uv[0] - obs[0], pj.uv[1] - obs[1]);
            let mut j = SMatrix::<f64, 2, 6>::zeros();
            j.fixed_view_mut::<2, 3>(0, 0).copy_from(&pj.d_rvec);
            j.fixed_view_mut::<2, 3>(0, 3).copy_from(&pj.d_t);
            sse += r.norm_squared();
            jtj += j.transpose() * j;
            jtr += j.transpose() * r;
        } else {
            let uv = cam.project_camera(&(rot.r * pm + pose.t))?;
            sse += (uv[0] - obs[0]).powi(2) + (uv[1] - obs[1]).powi(2);
        }
    }
    Some((sse, jtj, jtr))
}

fn step(p: &Pose, d: &Vector6<f64>) -> Pose {
    Pose {
        rvec: p.rvec + d.fixed_rows::<3>(0),
        t: p.t + d.fixed_rows::<3>(3),
    }
}

/// Minimises the pixel reprojection error of `model` (model frame, mm) against
/// `image` (px) from `start`, by Levenberg–Marquardt with Marquardt's diagonal scaling
/// and Nielsen's damping update.
pub fn refine_pose_lm(
    cam: &CameraModel,
    model: &[Vector3<f64>],
    image: &[[f64; 2]],
    start: &Pose,
    cfg: &LmConfig,
) -> Result<LmFit, LmError> {
    let n = model.len();
    if n < 3 || n != image.len() {
        return Err(LmError::TooFewPoints);
    }
    let mut pose = *start;
    let (mut sse, mut jtj, mut jtr) =
        evaluate(cam, &pose, model, image, true).ok_or(LmError::BadStart)?;
    // Damping relative to diag(JᵀJ) (Marquardt scaling), so λ is dimensionless.
    let mut lambda = 1e-3;
    let mut nu = 2.0;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < cfg.max_iterations {
        iterations += 1;
        if jtr.amax() < cfg.g_tol || sse < 1e-30 {
            converged = true;
            break;
        }
        let mut a = jtj;
        for i in 0..6 {
            a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
        }
        let Some(chol) = a.cholesky() else {
            lambda *= nu;
            nu *= 2.0;
            continue;
        };
        let d = chol.solve(&(-jtr));
        let pnorm = pose.rvec.norm() + pose.t.norm();
        if d.norm() <= cfg.x_tol * (pnorm + cfg.x_tol) {
            converged = true;
            break;
        }
        let cand = step(&pose, &d);
        let new_sse = evaluate(cam, &cand, model, image, false).map_or(f64::INFINITY, |e| e.0);
        // Predicted decrease of ½‖r‖² for this damped step: ½ dᵀ(λ D d − g).
        let mut lam_d = d;
        for i in 0..6 {
            lam_d[i] *= lambda * jtj[(i, i)].max(1e-12);
        }
        let predicted = 0.5 * d.dot(&(lam_d - jtr));
        let actual = 0.5 * (sse - new_sse);
        let rho = if predicted > 0.0 {
            actual / predicted
        } else {
            -1.0
        };
        if rho > 0.0 && new_sse.is_finite() {
            let Some(e) = evaluate(cam, &cand, model, image, true) else {
                lambda *= nu;
                nu *= 2.0;
                continue;
            };
            let rel = (sse - new_sse) / sse.max(1e-300);
            pose = cand;
            (sse, jtj, jtr) = e;
            lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
            nu = 2.0;
            if rel < cfg.f_tol {
                converged = true;
                break;
            }
        } else {
            lambda *= nu;
            nu *= 2.0;
            if predicted < cfg.f_tol * 0.5 * sse || !lambda.is_finite() || lambda > 1e30 {
                // No step lowers the cost any more: we sit at the minimum to precision.
                converged = true;
                break;
            }
        }
    }
    if !converged {
        return Err(LmError::NoConvergence);
    }
    Ok(LmFit {
        pose: pose.canonical(),
        sse,
        rms_px: (sse / n as f64).sqrt(),
        jtj,
        iterations,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn converges_from_a_rough_start() {
        let cam = CameraModel {
            fx: 2800.0,
            fy: 2800.0,
            cx: 511.5,
            cy: 511.5,
            dist: [-0.05, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            width: 1024,
            height: 1024,
        };
        let truth = Pose {
            rvec: Vector3::new(1.55, 0.05, -0.1),
            t: Vector3::new(-600.0, 20.0, 2800.0),
        };
        let model: Vec<Vector3<f64>> = (0..12)
            .map(|i| {
                Vector3::new(
                    100.0 * (i % 4) as f64 + 50.0 * (i / 4) as f64,
                    0.0,
                    120.0 * (i / 4) as f64 - 100.0,
                )
            })
            .collect();
        let image: Vec<[f64; 2]> = model
            .iter()
            .map(|x| cam.project(&truth, x).unwrap())
            .collect();
        let start = Pose {
            rvec: truth.rvec + Vector3::new(0.05, -0.03, 0.04),
            t: truth.t + Vector3::new(30.0, -20.0, 100.0),
        };
        let fit = refine_pose_lm(&cam, &model, &image, &start, &LmConfig::default()).unwrap();
        assert!(fit.rms_px < 1e-8, "{}", fit.rms_px);
        assert!((fit.pose.t - truth.t).norm() < 1e-5);
        assert!(
            refine_pose_lm(&cam, &model[..2], &image[..2], &start, &LmConfig::default()).is_err()
        );
    }
}
