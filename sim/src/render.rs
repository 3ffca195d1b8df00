//! Renders one frame's ideal (noise-free, array-average) counts by backward mapping:
//! every pixel is supersampled 2×2; pixels on a fiducial's edge or corner are
//! resampled with a 233-point Fibonacci lattice so partial-pixel coverage is right to
//! ~1/233 of a pixel along both axes (fiducial corners are checked to 0.05 px).
//! Samples are averaged in counts (radiance), not in temperature.

use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;
use nalgebra::Vector3;

use super::optics::{RayLattice, Viewer};
use super::raster::WallRaster;
use super::rows::for_rows;
use super::scenario::Scenario;
use super::sensor::CURVE;

/// Regular supersampling per axis (edges of fiducials get the dense lattice instead;
/// everything else in the scene is smooth on the scale of a pixel after conduction).
const SS: usize = 2;
/// Points of the dense Fibonacci lattice used on fiducial edges (a Fibonacci number).
const DENSE_N: usize = 233;
/// Its generator (the previous Fibonacci number).
const DENSE_STRIDE: usize = 144;
/// Radius of the cold patch painted over an occluded fiducial, mm.
pub const PATCH_RADIUS_MM: f64 = 45.0;
const KELVIN: f64 = 273.15;

/// Where a sample landed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    /// Off the model: sky / tunnel wall.
    Background,
    /// On the heated model surface.
    Model,
    /// On a visible fiducial.
    Fiducial,
    /// On the cold patch over an occluded fiducial.
    Patch,
}

/// One fiducial as the renderer sees it in one frame.
///
/// Its outline is the quadrilateral of straight 3-D chords between its corners, as
/// FORMAT.md §2 lets the pipeline assume: membership is tested in undistorted
/// normalised image coordinates, where those chords project to straight lines. (On the
/// tunnel's curved surface, tape following the surface would sag ~0.16 mm mid-edge,
/// which a straight-edge detector turns into a ~0.2 px corner bias.)
#[derive(Debug, Clone, Copy)]
pub struct FidGeom {
    nc: [[f64; 2]; 4],
    nbox: [f64; 4],
    orient: f64,
    centroid: [f64; 2],
    occluded: bool,
    px_bbox: [f64; 4],
    corners_px: [[f64; 2]; 4],
}

impl FidGeom {
    /// From the model corners, the frame's pose and the corners' projection.
    pub fn new(
        corners_mm: &[[f64; 3]],
        pose: &Pose,
        corners_px: [[f64; 2]; 4],
        occluded: bool,
    ) -> Self {
        let mut nc = [[0.0; 2]; 4];
        let mut nbox = [f64::MAX, f64::MIN, f64::MAX, f64::MIN];
        let mut px_bbox = [f64::MAX, f64::MIN, f64::MAX, f64::MIN];
        let mut centroid = [0.0; 2];
        for k in 0..4 {
            let c = corners_mm[k];
            let pc = pose.apply(&Vector3::new(c[0], c[1], c[2]));
            nc[k] = [pc.x / pc.z, pc.y / pc.z];
            nbox = [
                nbox[0].min(nc[k][0]),
                nbox[1].max(nc[k][0]),
                nbox[2].min(nc[k][1]),
                nbox[3].max(nc[k][1]),
            ];
            let p = corners_px[k];
            px_bbox = [
                px_bbox[0].min(p[0]),
                px_bbox[1].max(p[0]),
                px_bbox[2].min(p[1]),
                px_bbox[3].max(p[1]),
            ];
            centroid[0] += c[0] / 4.0;
            centroid[1] += c[2] / 4.0;
        }
        let mut area = 0.0;
        for k in 0..4 {
            let (p, q) = (nc[k], nc[(k + 1) % 4]);
            area += p[0] * q[1] - q[0] * p[1];
        }
        let m = 3.0;
        px_bbox = [
            px_bbox[0] - m,
            px_bbox[1] + m,
            px_bbox[2] - m,
            px_bbox[3] + m,
        ];
        Self {
            nc,
            nbox,
            orient: area.signum(),
            centroid,
            occluded,
            px_bbox,
            corners_px,
        }
    }

    /// Whether the ray through normalised (x, y) passes inside the fiducial.
    #[inline]
    fn contains(&self, xy: [f64; 2]) -> bool {
        let (x, y) = (xy[0], xy[1]);
        if x < self.nbox[0] || x > self.nbox[1] || y < self.nbox[2] || y > self.nbox[3] {
            return false;
        }
        (0..4).all(|k| {
            let p = self.nc[k];
            let q = self.nc[(k + 1) % 4];
            self.orient * ((q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0])) >= 0.0
        })
    }
}

/// Projects the rig's fiducial corners with `pose` (12 points, rig order).
pub fn project_corners(cam: &CameraModel, pose: &Pose, sc: &Scenario) -> [[f64; 2]; 12] {
    let mut out = [[f64::NAN; 2]; 12];
    for (i, f) in sc.rig.fiducial.iter().enumerate() {
        for (k, c) in f.corners_mm.iter().enumerate() {
            if let Some(p) = cam.project(pose, &Vector3::new(c[0], c[1], c[2])) {
                out[i * 4 + k] = p;
            }
        }
    }
    out
}

/// Everything needed to render one frame.
#[derive(Debug)]
pub struct FrameRender<'a> {
    /// Pixel-corner ray lattice.
    pub lattice: &'a RayLattice,
    /// The frame's camera placement.
    pub viewer: Viewer,
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The burst's blurred wall ΔT.
    pub raster: &'a WallRaster,
    /// The three fiducials.
    pub fids: [FidGeom; 3],
    /// Freestream, °C.
    pub freestream_c: f64,
    s_bg: f64,
    s_env: f64,
    s_patch: f64,
    dense: &'a [[f64; 2]],
}

/// The dense sub-pixel pattern for edge pixels (offsets from the pixel centre).
pub fn dense_pattern() -> Vec<[f64; 2]> {
    (0..DENSE_N)
        .map(|k| {
            let a = (k as f64 + 0.5) / DENSE_N as f64;
            let b = ((k * DENSE_STRIDE) % DENSE_N) as f64 / DENSE_N as f64 + 0.5 / DENSE_N as f64;
            [a - 0.5, b - 0.5]
        })
        .collect()
}

impl<'a> FrameRender<'a> {
    /// Prepares a frame.
    pub fn new(
        lattice: &'a RayLattice,
        pose: &Pose,
        scenario: &'a Scenario,
        raster: &'a WallRaster,
        fids: [FidGeom; 3],
        freestream_c: f64,
        dense: &'a [[f64; 2]],
    ) -> Self {
        let t_fs = freestream_c + KELVIN;
        let env = scenario.fiducial_env_c(freestream_c);
        Self {
            lattice,
            viewer: Viewer {
                centre: pose.camera_centre(),
                rt: pose.rotation().transpose(),
            },
            scenario,
            raster,
            fids,
            freestream_c,
            s_bg: CURVE.counts(t_fs + scenario.background_dk),
            s_env: CURVE.counts(env + KELVIN),
            s_patch: CURVE.counts(t_fs),
            dense,
        }
    }

    /// Region, model point and true temperature (°C) along the ray through (u, v).
    pub fn probe(&self, u: f64, v: f64) -> (Region, Option<[f64; 2]>, f64) {
        let t_fs = self.freestream_c;
        let t_bg = t_fs + self.scenario.background_dk;
        let xy = self.lattice.ray(u, v);
        let Some(p) = self.viewer.hit(xy, &self.scenario.surface) else {
            return (Region::Background, None, t_bg);
        };
        let (x, z) = (p[0], p[2]);
        let xz = Some([x, z]);
        for f in &self.fids {
            if f.occluded {
                let d2 = (x - f.centroid[0]).powi(2) + (z - f.centroid[1]).powi(2);
                if d2 < PATCH_RADIUS_MM * PATCH_RADIUS_MM {
                    return (Region::Patch, xz, t_fs);
                }
            } else if f.contains(xy) {
                let eps = self.scenario.fid_emissivity;
                let s = eps * (self.raster.counts(x, z) - CURVE.o)
                    + (1.0 - eps) * (self.s_env - CURVE.o)
                    + CURVE.o;
                return (Region::Fiducial, xz, CURVE.temperature_k(s) - KELVIN);
            }
        }
        if self.scenario.on_model(x, z) {
            (Region::Model, xz, self.raster.temperature_k(x, z) - KELVIN)
        } else {
            (Region::Background, xz, t_bg)
        }
    }

    /// Ideal counts of one sample at (u, v).
    #[inline]
    fn sample(&self, u: f64, v: f64) -> f64 {
        let xy = self.lattice.ray(u, v);
        let Some(p) = self.viewer.hit(xy, &self.scenario.surface) else {
            return self.s_bg;
        };
        let (x, z) = (p[0], p[2]);
        for f in &self.fids {
            if f.occluded {
                let d2 = (x - f.centroid[0]).powi(2) + (z - f.centroid[1]).powi(2);
                if d2 < PATCH_RADIUS_MM * PATCH_RADIUS_MM {
                    return self.s_patch;
                }
            } else if f.contains(xy) {
                let eps = self.scenario.fid_emissivity;
                return eps * (self.raster.counts(x, z) - CURVE.o)
                    + (1.0 - eps) * (self.s_env - CURVE.o)
                    + CURVE.o;
            }
        }
        if self.scenario.on_model(x, z) {
            self.raster.counts(x, z)
        } else {
            self.s_bg
        }
    }

    fn in_fid(&self, u: f64, v: f64, f: &FidGeom) -> bool {
        f.contains(self.lattice.ray(u, v))
    }

    /// Whether pixel (u, v) straddles a visible fiducial's edge or holds a corner.
    fn needs_dense(&self, u: f64, v: f64) -> bool {
        for f in &self.fids {
            if f.occluded
                || u < f.px_bbox[0]
                || u > f.px_bbox[1]
                || v < f.px_bbox[2]
                || v > f.px_bbox[3]
            {
                continue;
            }
            if f.corners_px
                .iter()
                .any(|c| (c[0] - u).abs() < 1.5 && (c[1] - v).abs() < 1.5)
            {
                return true;
            }
            let first = self.in_fid(u - 0.5, v - 0.5, f);
            let probes = [(0.5, -0.5), (-0.5, 0.5), (0.5, 0.5), (0.0, 0.0)];
            if probes
                .iter()
                .any(|&(du, dv)| self.in_fid(u + du, v + dv, f) != first)
            {
                return true;
            }
        }
        false
    }

    /// Mean ideal counts over pixel (u, v).
    pub fn pixel(&self, u: usize, v: usize) -> f64 {
        let (uf, vf) = (u as f64, v as f64);
        if self.needs_dense(uf, vf) {
            let s: f64 = self
                .dense
                .iter()
                .map(|o| self.sample(uf + o[0], vf + o[1]))
                .sum();
            return s / self.dense.len() as f64;
        }
        let mut s = 0.0;
        for j in 0..SS {
            let dv = (j as f64 + 0.5) / SS as f64 - 0.5;
            for i in 0..SS {
                let du = (i as f64 + 0.5) / SS as f64 - 0.5;
                s += self.sample(uf + du, vf + dv);
            }
        }
        s / (SS * SS) as f64
    }

    /// Renders every pixel's ideal counts into `out` (row-major, sensor-sized).
    pub fn render(&self, width: usize, out: &mut [f32], parallel: bool) {
        for_rows(out, width, parallel, |v, row| {
            for (u, o) in row.iter_mut().enumerate() {
                *o = self.pixel(u, v) as f32;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use irfront_core::Image;
    use nalgebra::Vector3;

    use crate::sensor::CURVE;
    use crate::{SimCamera, SimOptions};

    /// The rendered partial-pixel coverage of each fiducial matches its true projected
    /// outline: area within 0.02 px × perimeter and centroid within 0.01 px. (The
    /// detector is held to 0.05 px on corners; an edge bias would show here first.)
    fn check_coverage(name: &str, px: usize) {
        let mut cam = SimCamera::new(
            name,
            SimOptions {
                sensor_px: Some(px),
                bursts: 1,
                frames_per_burst: 1,
                truth_samples: 0,
                ..SimOptions::default()
            },
        )
        .unwrap();
        let mut img = Image::new(px, px, 0u16);
        let info = cam.render_frame(0, &mut img);
        let sc = cam.scenario().clone();
        let s_env = CURVE.counts(sc.fiducial_env_c(info.freestream_c) + 273.15);
        let ideal = cam.ideal_counts().to_vec();
        let cm = irfront_core::camera::CameraModel::from(&sc.rig.camera);
        let pose = cam.true_pose(0).unwrap();
        for f in 0..3 {
            // True outline: the straight 3-D chords between the corners, densely
            // projected (curved in the image by the lens distortion).
            let c = &sc.rig.fiducial[f].corners_mm;
            let mut poly = Vec::new();
            for k in 0..4 {
                let (a, b) = (c[k], c[(k + 1) % 4]);
                for s in 0..200 {
                    let t = s as f64 / 200.0;
                    let p = Vector3::new(
                        a[0] + t * (b[0] - a[0]),
                        a[1] + t * (b[1] - a[1]),
                        a[2] + t * (b[2] - a[2]),
                    );
                    poly.push(cm.project(&pose, &p).unwrap());
                }
            }
            let (mut area, mut cx, mut cy, mut per) = (0.0, 0.0, 0.0, 0.0);
            for i in 0..poly.len() {
                let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
                let cr = p[0] * q[1] - q[0] * p[1];
                area += cr / 2.0;
                cx += (p[0] + q[0]) * cr / 6.0;
                cy += (p[1] + q[1]) * cr / 6.0;
                per += ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
            }
            let (cx, cy) = (cx / area, cy / area);
            let area = area.abs();
            let (u0, u1) = poly
                .iter()
                .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
            let (v0, v1) = poly
                .iter()
                .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
            let (mut m, mut mu, mut mv) = (0.0, 0.0, 0.0);
            for v in (v0.floor() as usize - 2)..=(v1.ceil() as usize + 2) {
                for u in (u0.floor() as usize - 2)..=(u1.ceil() as usize + 2) {
                    let q = cam.model_point(0, u as f64, v as f64).unwrap();
                    let s_w = cam.wall_counts_at(q[0], q[2]);
                    let eps = sc.fid_emissivity;
                    let cov = (ideal[v * px + u] as f64 - s_w) / ((1.0 - eps) * (s_env - s_w));
                    m += cov;
                    mu += cov * u as f64;
                    mv += cov * v as f64;
                }
            }
            let (mu, mv) = (mu / m, mv / m);
            eprintln!(
                "{name} fid {f}: area err {:.4} px² (perimeter {per:.1} px), centroid err ({:.5}, {:.5}) px",
                m - area,
                mu - cx,
                mv - cy
            );
            assert!(
                (m - area).abs() < 0.02 * per,
                "{name} fid {f}: coverage {m} vs area {area}"
            );
            assert!(
                (mu - cx).abs() < 0.01 && (mv - cy).abs() < 0.01,
                "{name} fid {f}: centroid ({mu}, {mv}) vs ({cx}, {cy})"
            );
        }
    }

    #[test]
    fn fiducial_coverage_matches_projection_flight() {
        check_coverage("flight", 256);
    }

    #[test]
    fn fiducial_coverage_matches_projection_tunnel() {
        check_coverage("tunnel", 256);
    }
}
