//! A hard infrared calibration set (issue 12): a heated chessboard whose dark
//! squares have a low emissivity and reflect the room, seen through a wide lens with
//! strong rational distortion by an uncorrected 16-bit sensor. Every effect is a
//! knob of [`IrSetConfig`]; [`ir_set`] returns the images with the true camera,
//! poses and corners.
//!
//! The scene is rendered in kelvin-equivalent radiance (linear in temperature near
//! the plate's, which is what a microbolometer sees over 15 K): light squares
//! `ε_l·T_plate + (1 − ε_l)·T_room`, dark squares the same with `ε_d`, the room
//! behind the board at `T_room`; then the optics blur; then the sensor:
//! `counts = offset + offset_nu(u, v) + gain_nu(u, v)·vignetting(u, v)·k·radiance
//! + noise`, rounded to 16 bits.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use irfront_core::Image;
use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;
use nalgebra::{Rotation3, Unit, Vector3};

use super::IntrinsicsError;
use super::synth::{BoardRender, render_board, seeded};
use irfront_testkit::rng::{Generator, XorShift64};

/// Every knob of the simulated set. [`Default`] is the set of issue 12.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrSetConfig {
    /// The true camera (sensor size included).
    pub camera: CameraModel,
    /// Inner corners along the board's first axis.
    pub cols: usize,
    /// Inner corners along the board's second axis.
    pub rows: usize,
    /// Square size, mm.
    pub square_mm: f64,
    /// Views with the whole board inside the image.
    pub n_views: usize,
    /// Extra views with part of the board (some inner corners) outside the image.
    pub n_partial: usize,
    /// Largest board tilt, degrees (views spread from about a third of it up).
    pub max_tilt_deg: f64,
    /// Closest an inner corner of a full view comes to the image border, pixels.
    pub edge_margin_px: f64,
    /// Plate temperature, °C.
    pub plate_c: f64,
    /// Room temperature (reflected by the dark squares, and behind the board), °C.
    pub room_c: f64,
    /// Emissivity of the light squares.
    pub emissivity_light: f64,
    /// Emissivity of the dark squares.
    pub emissivity_dark: f64,
    /// Uneven heating of the plate: temperature change across the board, K.
    pub plate_gradient_k: f64,
    /// Optics blur, Gaussian σ in pixels.
    pub blur_sigma: f64,
    /// Sensor responsivity, counts per kelvin.
    pub counts_per_k: f64,
    /// Mean sensor offset, counts.
    pub offset_counts: f64,
    /// Per-pixel gain non-uniformity, relative σ (fixed over the set).
    pub gain_nu: f64,
    /// Per-pixel offset non-uniformity, σ in counts (fixed over the set), plus a
    /// smooth ramp of twice that across the sensor.
    pub offset_nu_counts: f64,
    /// Vignetting: relative loss of responsivity at the image corners (cos⁴-like).
    pub vignetting: f64,
    /// Temporal noise, σ in counts.
    pub noise_counts: f64,
    /// Sub-samples per pixel side of the renderer.
    pub supersample: usize,
    /// Seed of the poses, the non-uniformity and the noise.
    pub seed: u64,
}

impl Default for IrSetConfig {
    fn default() -> Self {
        Self {
            // A 17 mm lens on a 640 × 512, 17 µm sensor, strong rational distortion.
            camera: CameraModel {
                fx: 1003.0,
                fy: 1001.5,
                cx: 327.4,
                cy: 250.6,
                dist: [-0.35, 0.16, 6e-4, -4e-4, -0.04, 0.05, 0.02, 0.0],
                width: 640,
                height: 512,
            },
            cols: 9,
            rows: 6,
            square_mm: 40.0,
            n_views: 12,
            n_partial: 0,
            max_tilt_deg: 60.0,
            edge_margin_px: 10.0,
            plate_c: 35.0,
            room_c: 20.0,
            emissivity_light: 0.95,
            emissivity_dark: 0.12,
            plate_gradient_k: 0.8,
            blur_sigma: 0.5,
            counts_per_k: 90.0,
            offset_counts: 7000.0,
            gain_nu: 0.01,
            offset_nu_counts: 25.0,
            vignetting: 0.25,
            noise_counts: 6.0,
            // 10² samples per edge pixel: the rendered corners are exact to ~0.01 px
            // (5² leaves ~0.015 px of sampling error in the truth itself).
            supersample: 10,
            seed: 12,
        }
    }
}

/// One simulated view and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct IrView {
    /// Raw 16-bit sensor counts.
    pub image: Image<u16>,
    /// True board pose (board → camera, mm).
    pub pose: Pose,
    /// True pixel of every inner corner in the order of [`super::object_points`];
    /// `None` where it falls outside the image.
    pub corners: Vec<Option<[f64; 2]>>,
}

/// A simulated set.
#[derive(Debug, Clone, PartialEq)]
pub struct IrSet {
    /// The knobs it was made with (the true camera among them).
    pub config: IrSetConfig,
    /// Full views first, then the partial ones.
    pub views: Vec<IrView>,
}

/// The pose putting board `c`'s centre on the ray through pixel `at` at depth `z`,
/// rolled in its plane by `roll` and tilted by `tilt` about the in-image axis at
/// angle `axis` (radians).
fn board_pose(c: &IrSetConfig, at: [f64; 2], z: f64, roll: f64, tilt: f64, axis: f64) -> Pose {
    let cam = &c.camera;
    let (xn, yn) = cam.undistort_pixel(at[0], at[1]).unwrap_or((0.0, 0.0));
    let ax = Unit::new_normalize(Vector3::new(axis.cos(), axis.sin(), 0.0));
    let rot = Rotation3::from_axis_angle(&ax, tilt)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
    let centre = Vector3::new(
        0.5 * (c.cols - 1) as f64 * c.square_mm,
        0.5 * (c.rows - 1) as f64 * c.square_mm,
        0.0,
    );
    Pose::from_rt(rot.matrix(), Vector3::new(xn * z, yn * z, z) - rot * centre)
}

/// True corner pixels of `pose` (`None` off the sensor or behind the camera).
fn corners_of(c: &IrSetConfig, pose: &Pose) -> Vec<Option<[f64; 2]>> {
    super::object_points(c.cols, c.rows, c.square_mm)
        .iter()
        .map(|p| {
            c.camera
                .project(pose, &Vector3::new(p[0], p[1], 0.0))
                .filter(|&q| c.camera.contains(q, 0.0))
        })
        .collect()
}

/// Whether every corner is at least `m` px inside the image.
fn all_inside(c: &IrSetConfig, pose: &Pose, m: f64) -> bool {
    super::object_points(c.cols, c.rows, c.square_mm)
        .iter()
        .all(|p| {
            c.camera
                .project(pose, &Vector3::new(p[0], p[1], 0.0))
                .is_some_and(|q| c.camera.contains(q, m + 0.5))
        })
}

/// The poses: view `k` aims at one of nine image regions (centre, edges, corners),
/// with its own roll, tilt and tilt axis, as large as fits `edge_margin_px` inside
/// the image and pushed toward its region until it touches the border. Partial
/// views are pushed a further 15 % of the way out.
fn poses(c: &IrSetConfig, rng: &mut XorShift64) -> Vec<Pose> {
    let cam = &c.camera;
    let (w, h) = (cam.width as f64, cam.height as f64);
    let centre = [cam.cx, cam.cy];
    // Board diagonal, mm, for the starting depth.
    let diag = ((c.cols + 1) as f64 * c.square_mm).hypot((c.rows + 1) as f64 * c.square_mm);
    let regions = [
        [-1.0, -1.0],
        [1.0, 1.0],
        [1.0, -1.0],
        [-1.0, 1.0],
        [0.0, 0.0],
        [0.0, -1.0],
        [1.0, 0.0],
        [0.0, 1.0],
        [-1.0, 0.0],
    ];
    let mut out = Vec::new();
    for k in 0..c.n_views + c.n_partial {
        let partial = k >= c.n_views;
        let reg = regions[k % regions.len()];
        let target = [
            centre[0] + reg[0] * (0.5 * w - c.edge_margin_px),
            centre[1] + reg[1] * (0.5 * h - c.edge_margin_px),
        ];
        let frac = k as f64 / (c.n_views + c.n_partial).max(2) as f64;
        let tilt = c.max_tilt_deg.to_radians() * (0.35 + 0.65 * ((frac * 7.3).fract()));
        let tilt = if k % 2 == 0 { tilt } else { -tilt };
        let axis = std::f64::consts::PI * rng.uniform();
        // Off-centre views keep the board's edges roughly along the image's (within
        // ±12°), so that its outer corners reach into the image corners.
        let roll = if reg == [0.0, 0.0] {
            std::f64::consts::TAU * rng.uniform()
        } else {
            std::f64::consts::FRAC_PI_2 * (k % 4) as f64
                + (24.0 * rng.uniform() - 12.0).to_radians()
        };
        // A view filling 50..85 % of the image diagonal when fronto-parallel.
        let fill = 0.5 + 0.35 * rng.uniform();
        let mut z = cam.fx * diag / (fill * w.hypot(h));
        let mut pose = board_pose(c, centre, z, roll, tilt, axis);
        for _ in 0..60 {
            if all_inside(c, &pose, c.edge_margin_px) {
                break;
            }
            z *= 1.05;
            pose = board_pose(c, centre, z, roll, tilt, axis);
        }
        // Push toward the region while the board still fits: along x, then along
        // y (bisection each), so a corner-aimed board ends in the image corner.
        let at = |sx: f64, sy: f64| {
            [
                centre[0] + sx * (target[0] - centre[0]),
                centre[1] + sy * (target[1] - centre[1]),
            ]
        };
        let fits = |sx: f64, sy: f64| {
            all_inside(
                c,
                &board_pose(c, at(sx, sy), z, roll, tilt, axis),
                c.edge_margin_px,
            )
        };
        let push = |fixed: f64, along_x: bool| {
            let (mut lo, mut hi) = (0.0, 1.5);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                let ok = if along_x {
                    fits(mid, fixed)
                } else {
                    fits(fixed, mid)
                };
                if ok {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        };
        let sx = if reg[0] != 0.0 { push(0.0, true) } else { 0.0 };
        let sy = if reg[1] != 0.0 { push(sx, false) } else { 0.0 };
        let extra = if partial { 0.15 } else { 0.0 };
        let (sx, sy) = (
            sx + if reg[0] != 0.0 { extra } else { 0.0 },
            sy + if reg[1] != 0.0 { extra } else { 0.0 },
        );
        pose = board_pose(c, at(sx, sy), z, roll, tilt, axis);
        out.push(pose);
    }
    out
}

/// Renders the set described by `c` (deterministic for a given seed).
pub fn ir_set(c: &IrSetConfig) -> IrSet {
    let mut rng = seeded(c.seed);
    let poses = poses(c, &mut rng);
    let cam = &c.camera;
    let (w, h) = (cam.width, cam.height);
    // Fixed-pattern non-uniformity and vignetting of the sensor.
    let (cxs, cys) = (0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0));
    let rmax2 = cxs * cxs + cys * cys;
    let mut gain = Vec::with_capacity(w * h);
    let mut offset = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x as f64 - cxs, y as f64 - cys);
            let rho2 = (dx * dx + dy * dy) / rmax2;
            // cos⁴-like falloff scaled so the corners lose `vignetting`.
            let vig = 1.0 - c.vignetting * rho2 * (2.0 - rho2);
            gain.push(vig * (1.0 + c.gain_nu * rng.normal()));
            let ramp = 2.0 * c.offset_nu_counts * (dx / cxs.max(1.0));
            offset.push(c.offset_counts + ramp + c.offset_nu_counts * rng.normal());
        }
    }
    let t = |eps: f64| eps * c.plate_c + (1.0 - eps) * c.room_c;
    // Plate gradient along the board's first axis and a third of it along the second.
    let width_mm = (c.cols + 1) as f64 * c.square_mm;
    let slope = c.emissivity_light * c.plate_gradient_k / width_mm;
    let mut views = Vec::with_capacity(poses.len());
    for (k, pose) in poses.into_iter().enumerate() {
        let r = BoardRender {
            cols: c.cols,
            rows: c.rows,
            square_mm: c.square_mm,
            dark: t(c.emissivity_dark) as f32,
            light: t(c.emissivity_light) as f32,
            background: c.room_c as f32,
            supersample: c.supersample,
            blur_sigma: c.blur_sigma,
            noise_sigma: 0.0,
            seed: 1,
            light_slope: [slope as f32, (slope / 3.0) as f32],
        };
        let radiance = render_board(cam, &pose, &r);
        let mut noise =
            XorShift64::new((c.seed ^ (k as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03)) | 1);
        let px = radiance
            .as_slice()
            .iter()
            .zip(gain.iter().zip(&offset))
            .map(|(&l, (&g, &o))| {
                let v = o + g * c.counts_per_k * l as f64 + c.noise_counts * noise.normal();
                v.round().clamp(0.0, 65535.0) as u16
            })
            .collect();
        let image = Image::from_vec(w, h, px).unwrap_or_else(|_| Image::new(w, h, 0));
        let corners = corners_of(c, &pose);
        views.push(IrView {
            image,
            pose,
            corners,
        });
    }
    IrSet { config: *c, views }
}

/// Writes the set into `dir`: `view_NN.pgm` (16-bit PGM, FORMAT.md §2) per view and
/// `truth.json`: `{"camera": {"width", "height", "fx", "fy", "cx", "cy", "dist"},
/// "cols", "rows", "square_mm", "views": [{"file", "rvec", "t", "corners": [[u, v]
/// or null, …]}]}`. Returns the image paths in view order.
pub fn write_set(set: &IrSet, dir: &Path) -> Result<Vec<PathBuf>, IntrinsicsError> {
    let werr = |p: &Path, e: String| IntrinsicsError::Write {
        path: p.to_path_buf(),
        reason: e,
    };
    std::fs::create_dir_all(dir).map_err(|e| werr(dir, e.to_string()))?;
    let c = &set.config;
    let cam = &c.camera;
    let f = |v: f64| format!("{v:?}");
    let list = |v: &[f64]| v.iter().map(|&x| f(x)).collect::<Vec<_>>().join(", ");
    let mut json = format!(
        "{{\"camera\": {{\"width\": {}, \"height\": {}, \"fx\": {}, \"fy\": {}, \"cx\": {}, \"cy\": {}, \"dist\": [{}]}},\n \"cols\": {}, \"rows\": {}, \"square_mm\": {},\n \"views\": [",
        cam.width,
        cam.height,
        f(cam.fx),
        f(cam.fy),
        f(cam.cx),
        f(cam.cy),
        list(&cam.dist),
        c.cols,
        c.rows,
        f(c.square_mm)
    );
    let mut paths = Vec::with_capacity(set.views.len());
    for (k, v) in set.views.iter().enumerate() {
        let name = format!("view_{k:02}.pgm");
        let p = dir.join(&name);
        irfront_bundle::write_pgm16(&p, &v.image).map_err(|e| werr(&p, e.to_string()))?;
        paths.push(p);
        let corners: Vec<String> = v
            .corners
            .iter()
            .map(|q| q.map_or("null".into(), |q| format!("[{}, {}]", f(q[0]), f(q[1]))))
            .collect();
        let _ = write!(
            json,
            "{}\n  {{\"file\": \"{name}\", \"rvec\": [{}], \"t\": [{}], \"corners\": [{}]}}",
            if k == 0 { "" } else { "," },
            list(v.pose.rvec.as_slice()),
            list(v.pose.t.as_slice()),
            corners.join(", ")
        );
    }
    json.push_str("\n ]}\n");
    let tp = dir.join("truth.json");
    std::fs::write(&tp, json).map_err(|e| werr(&tp, e.to_string()))?;
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_views_fit_and_touch_the_border_partial_views_do_not_fit() {
        let c = IrSetConfig {
            n_views: 9,
            n_partial: 2,
            supersample: 1,
            ..IrSetConfig::default()
        };
        let mut rng = XorShift64::new(3);
        let ps = poses(&c, &mut rng);
        assert_eq!(ps.len(), 11);
        let cam = &c.camera;
        for (k, p) in ps.iter().enumerate() {
            let cs = corners_of(&c, p);
            let n_in = cs.iter().flatten().count();
            if k < 9 {
                assert_eq!(n_in, 54, "view {k}");
                // The closest corner is near the border for off-centre views.
                let m = cs
                    .iter()
                    .flatten()
                    .map(|q| {
                        (q[0] + 0.5)
                            .min(q[1] + 0.5)
                            .min(cam.width as f64 - 0.5 - q[0])
                            .min(cam.height as f64 - 0.5 - q[1])
                    })
                    .fold(f64::MAX, f64::min);
                assert!(m >= c.edge_margin_px, "view {k}: {m}");
                if k != 4 {
                    assert!(m < c.edge_margin_px + 1.0, "view {k}: {m}");
                }
            } else {
                assert!(n_in < 54 && n_in > 27, "view {k}: {n_in}");
            }
        }
    }
}
