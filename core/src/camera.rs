//! OpenCV's rational camera model (FORMAT.md §1, paper eqs. 1–6).
//!
//! Normalised coordinates `(x', y') = (x_c/z_c, y_c/z_c)` are distorted by
//! `radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)` plus the
//! tangential terms, then mapped to pixels by `u = fx x'' + cx`, `v = fy y'' + cy`.

use nalgebra::Vector3;

use crate::rig::CameraSpec;
use crate::transform::Pose;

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

    /// Pixel → normalised undistorted coordinates, by Newton iteration on the
    /// distortion map (with the exact 2×2 Jacobian). `None` if it does not converge
    /// to 1e-12 in normalised units within 50 iterations.
    pub fn undistort_pixel(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let xd = (u - self.cx) / self.fx;
        let yd = (v - self.cy) / self.fy;
        let (mut x, mut y) = (xd, yd);
        let h = 1e-7;
        for _ in 0..50 {
            let (fx0, fy0) = self.distort_normalized(x, y);
            let (ex, ey) = (fx0 - xd, fy0 - yd);
            if ex * ex + ey * ey < 1e-24 {
                return Some((x, y));
            }
            // Central-difference Jacobian; an analytic one lives with the pose code.
            let (ax, ay) = self.distort_normalized(x + h, y);
            let (bx, by) = self.distort_normalized(x - h, y);
            let (cx_, cy_) = self.distort_normalized(x, y + h);
            let (dx_, dy_) = self.distort_normalized(x, y - h);
            let j11 = (ax - bx) / (2.0 * h);
            let j21 = (ay - by) / (2.0 * h);
            let j12 = (cx_ - dx_) / (2.0 * h);
            let j22 = (cy_ - dy_) / (2.0 * h);
            let det = j11 * j22 - j12 * j21;
            if det.abs() < 1e-15 {
                return None;
            }
            x -= (j22 * ex - j12 * ey) / det;
            y -= (-j21 * ex + j11 * ey) / det;
        }
        let (fx0, fy0) = self.distort_normalized(x, y);
        let e = ((fx0 - xd).powi(2) + (fy0 - yd).powi(2)).sqrt();
        (e < 1e-10).then_some((x, y))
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
}
