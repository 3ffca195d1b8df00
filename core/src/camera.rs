//! OpenCV's rational camera model (FORMAT.md §1, paper eqs. 1–6).
//!
//! Normalised coordinates `(x', y') = (x_c/z_c, y_c/z_c)` are distorted by
//! `radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)` plus the
//! tangential terms, then mapped to pixels by `u = fx x'' + cx`, `v = fy y'' + cy`.

use nalgebra::{Matrix2, Matrix2x3, Vector3};

use crate::rig::CameraSpec;
use crate::transform::{Pose, RotationJacobian};

/// Newton iterations [`CameraModel::undistort_pixel`] may spend (it typically needs
/// 3–6 even with strong distortion).
const UNDISTORT_MAX_ITER: usize = 50;

/// A projected pixel with its analytic Jacobians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionJacobian {
    /// The pixel (u, v).
    pub uv: [f64; 2],
    /// `∂(u, v)/∂rvec`.
    pub d_rvec: Matrix2x3<f64>,
    /// `∂(u, v)/∂t`.
    pub d_t: Matrix2x3<f64>,
    /// `∂(u, v)/∂X` for the model point X.
    pub d_point: Matrix2x3<f64>,
}

/// Intrinsics and distortion of one camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// Focal length in x, pixels.
    pub fx: f64,
    /// Focal length in y, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// `[k1, k2, p1, p2, k3, k4, k5, k6]`.
    pub dist: [f64; 8],
    /// Sensor width, pixels.
    pub width: usize,
    /// Sensor height, pixels.
    pub height: usize,
}

impl From<&CameraSpec> for CameraModel {
    fn from(c: &CameraSpec) -> Self {
        Self {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            dist: c.dist,
            width: c.width,
            height: c.height,
        }
    }
}

impl CameraModel {
    /// Applies the distortion of eqs. 3–5 to normalised coordinates.
    #[inline]
    pub fn distort_normalized(&self, x: f64, y: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3, k4, k5, k6] = self.dist;
        let r2 = x * x + y * y;
        let r4 = r2 * r2;
        let r6 = r4 * r2;
        let radial = (1.0 + k1 * r2 + k2 * r4 + k3 * r6) / (1.0 + k4 * r2 + k5 * r4 + k6 * r6);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        (xd, yd)
    }

    /// Normalised (undistorted) coordinates → pixel.
    #[inline]
    pub fn normalized_to_pixel(&self, x: f64, y: f64) -> [f64; 2] {
        let (xd, yd) = self.distort_normalized(x, y);
        [self.fx * xd + self.cx, self.fy * yd + self.cy]
    }

    /// A camera-frame point → pixel; `None` behind the camera.
    #[inline]
    pub fn project_camera(&self, pc: &Vector3<f64>) -> Option<[f64; 2]> {
        if pc.z <= 1e-9 {
            return None;
        }
        Some(self.normalized_to_pixel(pc.x / pc.z, pc.y / pc.z))
    }

    /// A model-frame point seen with `pose` → pixel; `None` behind the camera.
    #[inline]
    pub fn project(&self, pose: &Pose, pm: &Vector3<f64>) -> Option<[f64; 2]> {
        self.project_camera(&pose.apply(pm))
    }

    /// Applies the distortion of eqs. 3–5 and returns its 2×2 Jacobian
    /// `∂(x'', y'')/∂(x', y')` with it (analytic).
    #[inline]
    pub fn distort_normalized_with_jacobian(&self, x: f64, y: f64) -> ((f64, f64), Matrix2<f64>) {
        let [k1, k2, p1, p2, k3, k4, k5, k6] = self.dist;
        let r2 = x * x + y * y;
        let r4 = r2 * r2;
        let r6 = r4 * r2;
        let a = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
        let b = 1.0 + k4 * r2 + k5 * r4 + k6 * r6;
        let radial = a / b;
        // d(radial)/d(r²) by the quotient rule.
        let da = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
        let db = k4 + 2.0 * k5 * r2 + 3.0 * k6 * r4;
        let drad = (da * b - a * db) / (b * b);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let cross = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x,
            cross,
            cross,
            radial + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x,
        );
        ((xd, yd), j)
    }

    /// A camera-frame point → pixel with the Jacobian `∂(u, v)/∂x_c`; `None` behind
    /// the camera.
    #[inline]
    pub fn project_camera_with_jacobian(
        &self,
        pc: &Vector3<f64>,
    ) -> Option<([f64; 2], Matrix2x3<f64>)> {
        if pc.z <= 1e-9 {
            return None;
        }
        let iz = 1.0 / pc.z;
        let (x, y) = (pc.x * iz, pc.y * iz);
        let ((xd, yd), jd) = self.distort_normalized_with_jacobian(x, y);
        // ∂(x', y')/∂x_c of the perspective division.
        let jp = Matrix2x3::new(iz, 0.0, -x * iz, 0.0, iz, -y * iz);
        let mut j = jd * jp;
        j.row_mut(0).scale_mut(self.fx);
        j.row_mut(1).scale_mut(self.fy);
        Some(([self.fx * xd + self.cx, self.fy * yd + self.cy], j))
    }

    /// A model-frame point → pixel with the Jacobians with respect to the pose and the
    /// point, given R and `∂R/∂rvec` already computed (the PnP solver computes them
    /// once per iteration); `None` behind the camera.
    #[inline]
    pub fn project_with_rotation_jacobian(
        &self,
        rot: &RotationJacobian,
        t: &Vector3<f64>,
        pm: &Vector3<f64>,
    ) -> Option<ProjectionJacobian> {
        let pc = rot.r * pm + t;
        let (uv, j) = self.project_camera_with_jacobian(&pc)?;
        let mut d_rvec = Matrix2x3::zeros();
        for i in 0..3 {
            d_rvec.set_column(i, &(j * (rot.dr[i] * pm)));
        }
        Some(ProjectionJacobian {
            uv,
            d_rvec,
            d_t: j,
            d_point: j * rot.r,
        })
    }

    /// A model-frame point seen with `pose` → pixel with the analytic Jacobians with
    /// respect to `rvec` (through the Rodrigues derivative), `t` and the point;
    /// `None` behind the camera.
    pub fn project_with_jacobians(
        &self,
        pose: &Pose,
        pm: &Vector3<f64>,
    ) -> Option<ProjectionJacobian> {
        self.project_with_rotation_jacobian(&pose.rotation_jacobian(), &pose.t, pm)
    }

    /// Pixel → normalised undistorted coordinates, by Newton iteration on the
    /// distortion map with its analytic 2×2 Jacobian (and step halving when a full
    /// step does not reduce the residual). Iterates to 1e-15 in normalised units (or the
    /// rounding floor below 1e-12); `None` if it does not converge to 1e-12 within 50
    /// iterations (1e-10 is accepted at the end), or if the Jacobian is singular (a fold
    /// of the distortion map).
    pub fn undistort_pixel(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let xd = (u - self.cx) / self.fx;
        let yd = (v - self.cy) / self.fy;
        let (mut x, mut y) = (xd, yd);
        let ((mut fx0, mut fy0), mut j) = self.distort_normalized_with_jacobian(x, y);
        let mut e2 = (fx0 - xd).powi(2) + (fy0 - yd).powi(2);
        for _ in 0..UNDISTORT_MAX_ITER {
            if !e2.is_finite() {
                return None;
            }
            if e2 < 1e-30 {
                return Some((x, y));
            }
            let (ex, ey) = (fx0 - xd, fy0 - yd);
            let det = j[(0, 0)] * j[(1, 1)] - j[(0, 1)] * j[(1, 0)];
            if det.abs() < 1e-15 {
                return None;
            }
            let sx = (j[(1, 1)] * ex - j[(0, 1)] * ey) / det;
            let sy = (-j[(1, 0)] * ex + j[(0, 0)] * ey) / det;
            if e2 < 1e-24 && sx.abs().max(sy.abs()) < 1e-16 {
                // At the rounding floor: the residual is < 1e-12 and the step is noise.
                return Some((x, y));
            }
            // Damped Newton: halve the step until the residual drops (strong rational
            // distortion can make the full step overshoot far from the centre).
            let mut step = 1.0;
            loop {
                let (nx, ny) = (x - step * sx, y - step * sy);
                let ((gx, gy), nj) = self.distort_normalized_with_jacobian(nx, ny);
                let ne2 = (gx - xd).powi(2) + (gy - yd).powi(2);
                if ne2 < e2 || step < 1.0 / 1024.0 {
                    (x, y, fx0, fy0, j, e2) = (nx, ny, gx, gy, nj, ne2);
                    break;
                }
                step *= 0.5;
            }
        }
        (e2.sqrt() < 1e-10).then_some((x, y))
    }

    /// Whether the pixel lies on the sensor, with `margin` pixels to spare.
    #[inline]
    pub fn contains(&self, p: [f64; 2], margin: f64) -> bool {
        p[0] >= -0.5 + margin
            && p[1] >= -0.5 + margin
            && p[0] <= self.width as f64 - 0.5 - margin
            && p[1] <= self.height as f64 - 0.5 - margin
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn cam() -> CameraModel {
        CameraModel {
            fx: 2800.0,
            fy: 2790.0,
            cx: 511.5,
            cy: 515.0,
            dist: [-0.12, 0.05, 0.001, -0.0005, 0.01, 0.02, 0.001, 0.0005],
            width: 1024,
            height: 1024,
        }
    }

    #[test]
    fn undistort_inverts_distort() {
        let c = cam();
        for &(x, y) in &[(0.0, 0.0), (0.1, -0.12), (-0.17, 0.17), (0.05, 0.2)] {
            let p = c.normalized_to_pixel(x, y);
            let (xu, yu) = c.undistort_pixel(p[0], p[1]).unwrap();
            assert!((xu - x).abs() < 1e-10 && (yu - y).abs() < 1e-10);
        }
    }

    #[test]
    fn distortion_jacobian_matches_finite_differences() {
        let c = cam();
        let h = 1e-7;
        for &(x, y) in &[(0.0, 0.0), (0.1, -0.12), (-0.17, 0.17), (0.25, 0.2)] {
            let (_, j) = c.distort_normalized_with_jacobian(x, y);
            let (ax, ay) = c.distort_normalized(x + h, y);
            let (bx, by) = c.distort_normalized(x - h, y);
            let (cx_, cy_) = c.distort_normalized(x, y + h);
            let (dx_, dy_) = c.distort_normalized(x, y - h);
            let fd = Matrix2::new(
                (ax - bx) / (2.0 * h),
                (cx_ - dx_) / (2.0 * h),
                (ay - by) / (2.0 * h),
                (cy_ - dy_) / (2.0 * h),
            );
            assert!((fd - j).abs().max() < 1e-7, "{fd} vs {j}");
        }
    }

    #[test]
    fn projection_jacobians_match_finite_differences() {
        let c = cam();
        let pose = Pose {
            rvec: Vector3::new(1.4, 0.2, -0.3),
            t: Vector3::new(-500.0, 200.0, 2800.0),
        };
        let pm = Vector3::new(300.0, 10.0, -150.0);
        let pj = c.project_with_jacobians(&pose, &pm).unwrap();
        assert_eq!(pj.uv, c.project(&pose, &pm).unwrap());
        let proj = |p: &Pose, x: &Vector3<f64>| c.project(p, x).unwrap();
        for i in 0..3 {
            let (hr, ht, hp) = (1e-7, 1e-5, 1e-5);
            let (mut a, mut b) = (pose, pose);
            a.rvec[i] += hr;
            b.rvec[i] -= hr;
            let (pa, pb) = (proj(&a, &pm), proj(&b, &pm));
            for r in 0..2 {
                let fd = (pa[r] - pb[r]) / (2.0 * hr);
                assert!((fd - pj.d_rvec[(r, i)]).abs() < 1e-4 * fd.abs().max(1.0));
            }
            let (mut a, mut b) = (pose, pose);
            a.t[i] += ht;
            b.t[i] -= ht;
            let (pa, pb) = (proj(&a, &pm), proj(&b, &pm));
            for r in 0..2 {
                let fd = (pa[r] - pb[r]) / (2.0 * ht);
                assert!((fd - pj.d_t[(r, i)]).abs() < 1e-6 * fd.abs().max(1.0));
            }
            let (mut a, mut b) = (pm, pm);
            a[i] += hp;
            b[i] -= hp;
            let (pa, pb) = (proj(&pose, &a), proj(&pose, &b));
            for r in 0..2 {
                let fd = (pa[r] - pb[r]) / (2.0 * hp);
                assert!((fd - pj.d_point[(r, i)]).abs() < 1e-6 * fd.abs().max(1.0));
            }
        }
    }

    #[test]
    fn undistort_strong_rational_distortion() {
        let c = CameraModel {
            fx: 950.0,
            fy: 950.0,
            cx: 511.5,
            cy: 511.5,
            dist: [-0.3, 0.1, 0.002, -0.001, -0.01, 0.05, 0.01, 0.002],
            width: 1024,
            height: 1024,
        };
        for i in 0..21 {
            for k in 0..21 {
                let (u, v) = (i as f64 * 51.15, k as f64 * 51.15);
                let (x, y) = c.undistort_pixel(u, v).unwrap();
                let p = c.normalized_to_pixel(x, y);
                assert!((p[0] - u).abs() < 1e-7 && (p[1] - v).abs() < 1e-7);
            }
        }
        assert!(c.undistort_pixel(f64::NAN, 3.0).is_none());
    }
}
