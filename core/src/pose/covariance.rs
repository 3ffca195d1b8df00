//! Pose covariance `σ² (JᵀJ)⁻¹` and its effect on the mapping: the RMS displacement on
//! the model surface of a handful of grid points (the corners and the centre of
//! `rig.grid`) when the pose varies within that covariance.
//!
//! The displacement of a grid point is found by holding its pixel fixed, i.e. its ray
//! in the camera frame, and intersecting that ray, moved with the perturbed pose, with
//! the plane `Y = Y(point)` parallel to `Y = 0` through the point (the local surface
//! height from the rig's table). Its derivative with respect to the six pose
//! parameters is taken by central differences.

use nalgebra::{Matrix2, SMatrix, Vector3};

use super::pnp::Matrix6;
use crate::rig::Rig;
use crate::surface::Surface;
use crate::transform::Pose;

/// The per-coordinate residual σ never goes below this (px), so a perfect synthetic
/// fit still reports the uncertainty of a real corner detector.
pub const SIGMA_FLOOR_PX: f64 = 0.02;

/// Grid points sampled for the mapping uncertainty: four corners and the centre.
pub const N_MAPPING_SAMPLES: usize = 5;

/// `σ² (JᵀJ)⁻¹` with `σ² = max(sse / (2n − 6), SIGMA_FLOOR_PX²)`; `None` if `JᵀJ` is
/// singular.
pub fn pose_covariance(jtj: &Matrix6, sse: f64, n_points: usize) -> Option<Matrix6> {
    let dof = (2 * n_points).saturating_sub(6).max(1) as f64;
    let sigma2 = (sse / dof).max(SIGMA_FLOOR_PX * SIGMA_FLOOR_PX);
    let inv = jtj.cholesky()?.inverse();
    Some(inv * sigma2)
}

/// The model-surface points whose displacement defines `mapping_sigma_mm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MappingSampler {
    points: [Vector3<f64>; N_MAPPING_SAMPLES],
}

/// Where the camera-frame ray `dir_c` (through the camera centre) of pose `p` meets
/// the plane `Y = y0`, as model (X, Z); `None` if the ray is parallel to it.
fn intersect(p: &Pose, dir_c: &Vector3<f64>, y0: f64) -> Option<[f64; 2]> {
    let rt = p.rotation().transpose();
    let o = -(rt * p.t);
    let d = rt * dir_c;
    if d.y.abs() < 1e-12 {
        return None;
    }
    let s = (y0 - o.y) / d.y;
    let x = o + d * s;
    Some([x.x, x.z])
}

impl MappingSampler {
    /// The corners and centre of the rig's grid, on the rig's surface.
    pub fn new(rig: &Rig) -> Self {
        let g = &rig.grid;
        let surface = Surface::from_spec(rig.model.surface.as_ref());
        let xc = 0.5 * (g.x_min_mm + g.x_max_mm);
        let zc = 0.5 * (g.z_min_mm + g.z_max_mm);
        let xz = [
            (g.x_min_mm, g.z_min_mm),
            (g.x_max_mm, g.z_min_mm),
            (g.x_max_mm, g.z_max_mm),
            (g.x_min_mm, g.z_max_mm),
            (xc, zc),
        ];
        Self {
            points: xz.map(|(x, z)| Vector3::from(surface.point(x, z))),
        }
    }

    /// The sample points (model frame, mm).
    pub fn points(&self) -> &[Vector3<f64>; N_MAPPING_SAMPLES] {
        &self.points
    }

    /// RMS over the sample points of the 1-σ displacement (mm, in X and Z on the
    /// surface) caused by the pose covariance `cov` of `(rvec, t)` about `pose`;
    /// `None` if a sample point is behind the camera or seen edge-on.
    pub fn mapping_sigma_mm(&self, pose: &Pose, cov: &Matrix6) -> Option<f64> {
        const H_ROT: f64 = 1e-6;
        const H_T: f64 = 1e-3;
        let r = pose.rotation();
        let mut sum = 0.0;
        for pm in &self.points {
            let pc = r * pm + pose.t;
            if pc.z <= 0.0 {
                return None;
            }
            let dir = pc / pc.z;
            let mut j = SMatrix::<f64, 2, 6>::zeros();
            for k in 0..6 {
                let h = if k < 3 { H_ROT } else { H_T };
                let (mut a, mut b) = (*pose, *pose);
                if k < 3 {
                    a.rvec[k] += h;
                    b.rvec[k] -= h;
                } else {
                    a.t[k - 3] += h;
                    b.t[k - 3] -= h;
                }
                let pa = intersect(&a, &dir, pm.y)?;
                let pb = intersect(&b, &dir, pm.y)?;
                j[(0, k)] = (pa[0] - pb[0]) / (2.0 * h);
                j[(1, k)] = (pa[1] - pb[1]) / (2.0 * h);
            }
            let s: Matrix2<f64> = j * cov * j.transpose();
            sum += s.trace();
        }
        Some((sum / N_MAPPING_SAMPLES as f64).max(0.0).sqrt())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn pure_translation_uncertainty_maps_one_to_one() {
        // Camera looking straight at the plane Y = 0: a translation of the camera along
        // X (σ = 1 mm) moves every mapped point by 1 mm along X.
        let pose = Pose {
            rvec: Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
            t: Vector3::new(-600.0, 0.0, 2800.0),
        };
        let rig_pts = [
            Vector3::new(205.0, 0.0, -203.0),
            Vector3::new(1029.0, 0.0, -203.0),
            Vector3::new(1029.0, 0.0, 203.0),
            Vector3::new(205.0, 0.0, 203.0),
            Vector3::new(617.0, 0.0, 0.0),
        ];
        let s = MappingSampler { points: rig_pts };
        let mut cov = Matrix6::zeros();
        cov[(3, 3)] = 1.0;
        let m = s.mapping_sigma_mm(&pose, &cov).unwrap();
        assert!((m - 1.0).abs() < 1e-6, "{m}");
        let jtj = Matrix6::identity() * 4.0;
        let c = pose_covariance(&jtj, 0.0, 12).unwrap();
        assert!((c[(0, 0)] - SIGMA_FLOOR_PX * SIGMA_FLOOR_PX / 4.0).abs() < 1e-15);
    }
}
