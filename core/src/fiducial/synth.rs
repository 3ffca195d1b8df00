//! Synthetic fiducial scenes for tests and benches: square fiducials on the model plane
//! `Y = 0`, projected through a [`CameraModel`] and [`Pose`], with exact anti-aliasing
//! (each pixel's coverage is the exact area of the projected polygon inside it), a
//! smooth background with a front-like step, and Gaussian noise at a given NETD.
//!
//! Rendering allocates; it is not part of the frame loop.

use irfront_testkit::rng::{Generator, SplitMix64};
use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::camera::CameraModel;
use crate::image::Image;
use crate::rig::{
    CameraSpec, DetectionSpec, FiducialSpec, FiducialsSpec, GridSpec, ModelSpec, Polarity,
    ProcessingSpec, Rig,
};
use crate::transform::Pose;

/// A polygon painted directly in pixel coordinates (e.g. a distractor).
#[derive(Debug, Clone, PartialEq)]
pub struct PixelPolygon {
    /// Vertices, px (any simple polygon, convex or not).
    pub vertices: Vec<[f64; 2]>,
    /// Its temperature, °C.
    pub temp_c: f64,
}

/// A synthetic scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The camera.
    pub camera: CameraModel,
    /// Model → camera.
    pub pose: Pose,
    /// Fiducial corners in the model frame (on `Y = 0`), counterclockwise in (X, Z).
    pub fiducials: Vec<[[f64; 3]; 4]>,
    /// Apparent fiducial temperature, °C.
    pub fiducial_c: f64,
    /// Polarity the rig declares.
    pub polarity: Polarity,
    /// Background mean temperature, °C.
    pub background_c: f64,
    /// Background gradient on the model, K per mm along X and Z.
    pub background_grad: [f64; 2],
    /// Height of the front-like step (laminar → turbulent), K, rising toward +X.
    pub front_step_k: f64,
    /// Where the front crosses Z = 0, model X in mm; it wanders ±8 mm with Z and
    /// tilts by 0.05 mm/mm. It lies on the model, so it moves with the pose.
    pub front_x_mm: f64,
    /// Fiducials not painted at all (occluded).
    pub hidden: Vec<usize>,
    /// Peeled corners: (fiducial, corner, leg length mm) — a triangle of that leg is
    /// missing at that corner.
    pub peeled: Vec<(usize, usize, f64)>,
    /// Extra polygons painted in pixel space.
    pub distractors: Vec<PixelPolygon>,
    /// Noise standard deviation, K.
    pub netd_k: f64,
    /// Noise seed.
    pub seed: u64,
}

/// A camera looking at the point `target` (X, Z on `Y = 0`) from `distance_mm`, with
/// the image's u along +X and −v along +Z before `roll_deg` about the optical axis and
/// `tilt_deg` about the image's u axis (through the target).
pub fn look_at(target: [f64; 2], distance_mm: f64, roll_deg: f64, tilt_deg: f64) -> Pose {
    // Rows: x_c = X, y_c = −Z, z_c = Y  (a proper rotation, det = +1).
    let r0 = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), roll_deg.to_radians()).into_inner();
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), tilt_deg.to_radians()).into_inner();
    let r = rz * rx * r0;
    let p = Vector3::new(target[0], 0.0, target[1]);
    let t = Vector3::new(0.0, 0.0, distance_mm) - r * p;
    Pose::from_rt(&r, t)
}

fn square(cx: f64, cz: f64, side: f64) -> [[f64; 3]; 4] {
    let h = 0.5 * side;
    [
        [cx - h, 0.0, cz - h],
        [cx + h, 0.0, cz - h],
        [cx + h, 0.0, cz + h],
        [cx - h, 0.0, cz + h],
    ]
}

impl Scene {
    /// Three 51 mm fiducials about (0, 0) seen from 2.8 m by a `size`² camera with
    /// fx = 2800 px (≈ 51 px sides), a front between them, NETD 25 mK.
    pub fn standard(size: usize, polarity: Polarity, roll_deg: f64) -> Self {
        let c = 0.5 * size as f64 - 0.5;
        let spread = 0.28 * size as f64; // mm ≈ px at this scale
        let (bg, fid) = match polarity {
            Polarity::Bright => (25.0, 30.0),
            Polarity::Dark => (25.0, 20.0),
        };
        Self {
            camera: CameraModel {
                fx: 2800.0,
                fy: 2800.0,
                cx: c,
                cy: c,
                dist: [0.0; 8],
                width: size,
                height: size,
            },
            pose: look_at([0.0, 0.0], 2800.0, roll_deg, 8.0),
            fiducials: vec![
                square(-spread, 0.8 * spread, 51.0),
                square(-spread, -0.8 * spread, 51.0),
                square(spread, 0.1 * spread, 51.0),
            ],
            fiducial_c: fid,
            polarity,
            background_c: bg,
            background_grad: [0.002, -0.001],
            front_step_k: 1.5,
            front_x_mm: 0.05 * size as f64,
            hidden: vec![],
            peeled: vec![],
            distractors: vec![],
            netd_k: 0.025,
            seed: 1,
        }
    }

    /// A rig for this scene (camera, fiducials, a grid between the fiducials).
    pub fn rig(&self) -> Rig {
        let c = &self.camera;
        Rig {
            camera: CameraSpec {
                width: c.width,
                height: c.height,
                fx: c.fx,
                fy: c.fy,
                cx: c.cx,
                cy: c.cy,
                dist: c.dist,
            },
            model: ModelSpec {
                chord_mm: 1000.0,
                le_x0_mm: -500.0,
                le_dxdz: 0.0,
                surface: None,
            },
            fiducial: self
                .fiducials
                .iter()
                .map(|f| FiducialSpec {
                    corners_mm: f.to_vec(),
                })
                .collect(),
            fiducials: FiducialsSpec {
                polarity: self.polarity,
            },
            grid: GridSpec {
                x_min_mm: -100.0,
                x_max_mm: 100.0,
                z_min_mm: -100.0,
                z_max_mm: 100.0,
                pitch_mm: 1.0,
            },
            detection: DetectionSpec::default(),
            processing: ProcessingSpec::default(),
        }
    }

    /// The true projected corners of every fiducial (hidden ones included), in rig order.
    pub fn true_corners(&self) -> Vec<[[f64; 2]; 4]> {
        self.fiducials
            .iter()
            .map(|f| {
                let mut q = [[f64::NAN; 2]; 4];
                for (k, p) in f.iter().enumerate() {
                    if let Some(px) = self.camera.project(&self.pose, &Vector3::from(*p)) {
                        q[k] = px;
                    }
                }
                q
            })
            .collect()
    }

    /// Background temperature at pixel (u, v): the model-plane point it sees.
    fn background(&self, u: f64, v: f64, centre: &Vector3<f64>, rt: &Matrix3<f64>) -> f64 {
        let (x, z) = self
            .model_point(u, v, centre, rt)
            .unwrap_or([0.0, 0.0])
            .into();
        let fx = self.front_x_mm + 8.0 * (z / 60.0).sin() + 0.05 * z;
        let step = 0.5 * (1.0 + ((x - fx) / 4.0).tanh());
        self.background_c
            + self.background_grad[0] * x
            + self.background_grad[1] * z
            + self.front_step_k * step
    }

    /// (X, Z) where the ray through pixel (u, v) meets the plane Y = 0.
    fn model_point(
        &self,
        u: f64,
        v: f64,
        centre: &Vector3<f64>,
        rt: &Matrix3<f64>,
    ) -> Option<[f64; 2]> {
        let (x, y) = self.camera.undistort_pixel(u, v)?;
        let d = rt * Vector3::new(x, y, 1.0);
        if d.y.abs() < 1e-12 {
            return None;
        }
        let s = -centre.y / d.y;
        (s > 0.0).then(|| [centre.x + s * d.x, centre.z + s * d.z])
    }

    /// Fiducial `i` as an image polygon: its projected corners, with each peeled
    /// corner replaced by the two projected ends of its cut.
    pub fn image_polygon(&self, i: usize) -> Vec<[f64; 2]> {
        let f = &self.fiducials[i];
        let mut model: Vec<[f64; 3]> = Vec::new();
        for k in 0..4 {
            let leg = self
                .peeled
                .iter()
                .find(|p| p.0 == i && p.1 == k)
                .map(|p| p.2);
            match leg {
                None => model.push(f[k]),
                Some(leg) => {
                    let c = f[k];
                    for q in [f[(k + 3) % 4], f[(k + 1) % 4]] {
                        let d = [q[0] - c[0], q[1] - c[1], q[2] - c[2]];
                        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        model.push([
                            c[0] + leg * d[0] / l,
                            c[1] + leg * d[1] / l,
                            c[2] + leg * d[2] / l,
                        ]);
                    }
                }
            }
        }
        // With distortion the projected sides are curves: subdivide them.
        let steps = if self.camera.dist.iter().any(|&d| d != 0.0) {
            64
        } else {
            1
        };
        let mut out = Vec::with_capacity(model.len() * steps);
        for k in 0..model.len() {
            let (a, b) = (model[k], model[(k + 1) % model.len()]);
            for s in 0..steps {
                let t = s as f64 / steps as f64;
                let p = Vector3::new(
                    a[0] + t * (b[0] - a[0]),
                    a[1] + t * (b[1] - a[1]),
                    a[2] + t * (b[2] - a[2]),
                );
                if let Some(px) = self.camera.project(&self.pose, &p) {
                    out.push(px);
                }
            }
        }
        out
    }

    /// Renders the temperature image, °C. Coverage of every pixel by a fiducial or
    /// distractor is the exact area of the polygon clipped to the pixel square (no
    /// sub-sample quantisation: a 16×16 supersampling would put axis-aligned edges
    /// on a 1/16 px lattice, a 0.015 px "error" in the truth itself). Projected sides
    /// are exact without distortion; with distortion each side is a 64-segment
    /// polyline of projected points (sagitta error < 1e-4 px for 50 px sides).
    pub fn render(&self) -> Image<f32> {
        let (w, h) = (self.camera.width, self.camera.height);
        let mut img = Image::new(w, h, 0.0f32);
        let centre = self.pose.camera_centre();
        let rt = self.pose.rotation().transpose();
        let mut temp: Vec<f64> = (0..w * h)
            .map(|i| self.background((i % w) as f64, (i / w) as f64, &centre, &rt))
            .collect();
        let mut layers: Vec<(Vec<[f64; 2]>, f64)> = Vec::new();
        for i in 0..self.fiducials.len() {
            if !self.hidden.contains(&i) {
                layers.push((self.image_polygon(i), self.fiducial_c));
            }
        }
        for d in &self.distractors {
            layers.push((d.vertices.clone(), d.temp_c));
        }
        for (poly, tc) in &layers {
            if poly.len() < 3 {
                continue;
            }
            let (u0, u1, v0, v1) = bbox(poly, 2.0, w, h);
            for y in v0..v1 {
                for x in u0..u1 {
                    let m = pixel_coverage(poly, x as f64, y as f64);
                    let t = &mut temp[y * w + x];
                    *t = (1.0 - m) * *t + m * tc;
                }
            }
        }
        let mut rng = SplitMix64::new(self.seed);
        for (o, t) in img.as_mut_slice().iter_mut().zip(&temp) {
            *o = (t + self.netd_k * gauss(&mut rng)) as f32;
        }
        img
    }
}

fn bbox(q: &[[f64; 2]], pad: f64, w: usize, h: usize) -> (usize, usize, usize, usize) {
    let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in q {
        u0 = u0.min(p[0]);
        v0 = v0.min(p[1]);
        u1 = u1.max(p[0]);
        v1 = v1.max(p[1]);
    }
    let cl = |a: f64, n: usize| a.clamp(0.0, n as f64) as usize;
    (
        cl((u0 - pad).floor(), w),
        cl((u1 + pad).ceil() + 1.0, w),
        cl((v0 - pad).floor(), h),
        cl((v1 + pad).ceil() + 1.0, h),
    )
}

/// Area of `poly` inside the unit pixel square centred on (u, v)
/// (Sutherland–Hodgman clipping; exact for any simple polygon).
fn pixel_coverage(poly: &[[f64; 2]], u: f64, v: f64) -> f64 {
    let mut cur: Vec<[f64; 2]> = poly.to_vec();
    let planes = [
        (0usize, u - 0.5, 1.0),
        (0, u + 0.5, -1.0),
        (1, v - 0.5, 1.0),
        (1, v + 0.5, -1.0),
    ];
    for (axis, at, sign) in planes {
        let inside = |p: &[f64; 2]| sign * (p[axis] - at) >= 0.0;
        let mut next = Vec::with_capacity(cur.len() + 4);
        for i in 0..cur.len() {
            let (a, b) = (cur[i], cur[(i + 1) % cur.len()]);
            let (ia, ib) = (inside(&a), inside(&b));
            if ia {
                next.push(a);
            }
            if ia != ib {
                let t = (at - a[axis]) / (b[axis] - a[axis]);
                next.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        cur = next;
        if cur.is_empty() {
            return 0.0;
        }
    }
    let mut area = 0.0;
    for i in 0..cur.len() {
        let (a, b) = (cur[i], cur[(i + 1) % cur.len()]);
        area += a[0] * b[1] - b[0] * a[1];
    }
    (0.5 * area).abs().min(1.0)
}

/// A standard normal by Box–Muller on two SplitMix64 draws mapped to the open interval
/// (0, 1) (mid-points of the 2⁻⁵³ cells, so no clamp; the numbers this scene has always
/// drawn).
fn gauss(rng: &mut SplitMix64) -> f64 {
    let mut open = || ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64);
    let (a, b) = (open(), open());
    (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}
