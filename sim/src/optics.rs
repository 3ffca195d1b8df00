//! Backward mapping from sensor to model: a lattice of undistorted normalised ray
//! directions at the pixel corners (computed once per camera with
//! `CameraModel::undistort_pixel`), bilinearly interpolated for any sub-pixel sample,
//! and ray–surface intersection.
//!
//! The lattice trades 16 B per pixel for not running a Newton iteration per sample
//! every frame; its bilinear interpolation error is below 1e-4 px even for the
//! tunnel's strong distortion (the map's curvature over one pixel is tiny).

use irfront_core::camera::CameraModel;
use irfront_core::surface::Surface;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// Undistorted normalised coordinates at every pixel corner `(u − ½, v − ½)`.
#[derive(Debug, Clone)]
pub struct RayLattice {
    w: usize,
    h: usize,
    xy: Vec<[f64; 2]>,
}

impl RayLattice {
    /// Builds the lattice for `cam`; a corner that does not undistort is NaN.
    pub fn new(cam: &CameraModel) -> Self {
        let (w, h) = (cam.width, cam.height);
        let mut xy = vec![[f64::NAN; 2]; (w + 1) * (h + 1)];
        xy.par_chunks_mut(w + 1).enumerate().for_each(|(j, row)| {
            for (i, p) in row.iter_mut().enumerate() {
                if let Some((x, y)) = cam.undistort_pixel(i as f64 - 0.5, j as f64 - 0.5) {
                    *p = [x, y];
                }
            }
        });
        Self { w, h, xy }
    }

    /// Normalised undistorted ray at pixel position (u, v) (within the sensor).
    #[inline]
    pub fn ray(&self, u: f64, v: f64) -> [f64; 2] {
        let gx = (u + 0.5).clamp(0.0, self.w as f64);
        let gy = (v + 0.5).clamp(0.0, self.h as f64);
        let i = (gx as usize).min(self.w - 1);
        let j = (gy as usize).min(self.h - 1);
        let tx = gx - i as f64;
        let ty = gy - j as f64;
        let s = self.w + 1;
        let a = self.xy[j * s + i];
        let b = self.xy[j * s + i + 1];
        let c = self.xy[(j + 1) * s + i];
        let d = self.xy[(j + 1) * s + i + 1];
        let top = [a[0] + (b[0] - a[0]) * tx, a[1] + (b[1] - a[1]) * tx];
        let bot = [c[0] + (d[0] - c[0]) * tx, c[1] + (d[1] - c[1]) * tx];
        [
            top[0] + (bot[0] - top[0]) * ty,
            top[1] + (bot[1] - top[1]) * ty,
        ]
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.xy.len() * 16
    }
}

/// A camera placed in the model frame for one frame: centre and Rᵀ.
#[derive(Debug, Clone, Copy)]
pub struct Viewer {
    /// Camera centre, model frame, mm.
    pub centre: Vector3<f64>,
    /// Rᵀ: camera-frame directions → model frame.
    pub rt: Matrix3<f64>,
}

impl Viewer {
    /// Where the ray through normalised (x, y) meets `surface`: model (X, Y, Z), or
    /// `None` when it misses (parallel, or behind the camera).
    #[inline]
    pub fn hit(&self, xy: [f64; 2], surface: &Surface) -> Option<[f64; 3]> {
        if !xy[0].is_finite() {
            return None;
        }
        let d = self.rt * Vector3::new(xy[0], xy[1], 1.0);
        if d.y.abs() < 1e-12 {
            return None;
        }
        let c = &self.centre;
        let mut lambda = -c.y / d.y;
        if !surface.is_plane() {
            // Root of g(λ) = c.y + λ·d.y − Y(c + λ·d): one fixed-point step from the
            // plane, then secant steps (2–4 surface evaluations to 1e-7 mm).
            let g = |l: f64| c.y + l * d.y - surface.y(c.x + l * d.x, c.z + l * d.z);
            let (mut l0, mut g0) = (lambda, g(lambda));
            let mut l1 = l0 - g0 / d.y;
            for _ in 0..12 {
                let g1 = g(l1);
                if g1.abs() < 1e-7 || g1 == g0 {
                    break;
                }
                let l2 = l1 - g1 * (l1 - l0) / (g1 - g0);
                (l0, g0, l1) = (l1, g1, l2);
            }
            lambda = l1;
        }
        if lambda <= 0.0 {
            return None;
        }
        Some([c.x + lambda * d.x, c.y + lambda * d.y, c.z + lambda * d.z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Scenario, ScenarioKind};

    #[test]
    fn backward_map_inverts_projection() {
        for kind in [ScenarioKind::Flight, ScenarioKind::Tunnel] {
            let sc = Scenario::new(kind, Some(256)).unwrap();
            let cam = CameraModel::from(&sc.rig.camera);
            let lat = RayLattice::new(&cam);
            let pose = sc.nominal;
            let v = Viewer {
                centre: pose.camera_centre(),
                rt: pose.rotation().transpose(),
            };
            for &(u, vv) in &[(128.3, 121.7), (40.25, 200.5), (220.0, 30.0)] {
                let p = v.hit(lat.ray(u, vv), &sc.surface).unwrap();
                assert!((p[1] - sc.surface.y(p[0], p[2])).abs() < 1e-5);
                let q = cam.project(&pose, &Vector3::new(p[0], p[1], p[2])).unwrap();
                assert!(
                    (q[0] - u).abs() < 1e-3 && (q[1] - vv).abs() < 1e-3,
                    "{kind:?} {q:?}"
                );
            }
        }
    }
}
