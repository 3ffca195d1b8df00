//! Fiducial and vertex identification (paper §5.2, generalised to any camera roll).
//!
//! The three rig fiducials are listed counterclockwise about their centroid and each
//! fiducial's corners counterclockwise (FORMAT.md §2); a camera cannot see the model
//! through its back, so both orders survive into the image (as displayed). What is left
//! is one cyclic shift of the fiducials (3 options) and one cyclic shift of each
//! fiducial's corners (4 options each).
//!
//! * Each candidate quad is fitted as each rig fiducial by its exact four-point plane
//!   homography; this gives the fiducial's centroid in the camera frame (independent of
//!   the corner shift for a square) and, per corner shift, its rotation.
//! * For a fiducial shift, the camera-frame centroid triangle must be congruent with
//!   the rig's (a rigid-body check on the three side lengths — it needs no assumption
//!   on the camera roll, unlike the paper's affine-sign test, and rejects distractor
//!   triples cheaply); the TRIAD rotation of the centroids then picks each fiducial's
//!   corner shift as the one whose rotation is closest (paper §5.2).
//! * The caller then runs the 12-corner PnP for every surviving fiducial shift and
//!   declares the frame ambiguous unless the best is clearly better than the next.

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Vector3};

use super::homography::{decompose, unit_square_to_quad};
use super::triad::triad_points;
use crate::CoreError;
use crate::camera::CameraModel;
use crate::quad::Quad;
use crate::rig::Rig;
use crate::transform::rotation_angle_between;

/// Largest relative side-length error of the camera-frame centroid triangle against the
/// rig's that still counts as congruent. The per-fiducial range comes from the affine
/// part of a 4-point homography: with 0.05 px corner noise the correct order scored at
/// most 1 % in the synthetic tests (flight and oblique tunnel views, all rolls), wrong
/// orders 35 %–270 %; 15 % leaves room for poorer corners and smaller fiducials. A
/// wrong order that slips through is caught by the final PnP and the ambiguity test.
pub const SCREEN_TOL: f64 = 0.15;

/// Deviation from the best-fit plane, relative to the corners' RMS radius, below which
/// the 12 corners count as coplanar (plane-homography start instead of the DLT).
pub const PLANAR_TOL: f64 = 0.02;

/// One rig fiducial prepared for matching.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigFiducial {
    /// The four corners, model frame, mm, in rig order.
    pub corners: [Vector3<f64>; 4],
    /// Mean of the corners.
    pub centroid: Vector3<f64>,
    /// Model ← local rotation: columns `e1`, `e2` in the fiducial's plane, normal
    /// `e1 × e2` toward the camera side.
    pub basis: Matrix3<f64>,
    /// Local plane coordinates → unit square (inverse of the unit-square map).
    pub to_unit: Matrix3<f64>,
}

/// The best-fit plane of the 12 corners, when they are coplanar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFrame {
    /// Origin (mean of the corners), model frame.
    pub origin: Vector3<f64>,
    /// Model ← plane rotation (columns `e1`, `e2`, normal).
    pub basis: Matrix3<f64>,
    /// Plane coordinates of the 12 corners, rig order.
    pub coords: [[f64; 2]; 12],
}

/// The rig's fiducials prepared once for identification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigTarget {
    /// The three fiducials, rig order.
    pub fiducials: [RigFiducial; 3],
    /// All 12 corners, rig order (fiducial-major).
    pub corners: [Vector3<f64>; 12],
    /// Centroid triangle sides `|C1−C0|, |C2−C1|, |C0−C2|`, mm.
    pub sides: [f64; 3],
    /// The corners' plane, if they are coplanar within [`PLANAR_TOL`].
    pub plane: Option<PlaneFrame>,
}

fn rig_err(key: String, reason: &str) -> CoreError {
    CoreError::InvalidRig {
        key,
        reason: reason.into(),
    }
}

impl RigTarget {
    /// Prepares a (validated) rig's fiducials.
    pub fn new(rig: &Rig) -> Result<Self, CoreError> {
        if rig.fiducial.len() != 3 || rig.fiducial.iter().any(|f| f.corners_mm.len() != 4) {
            return Err(rig_err(
                "fiducial".into(),
                "needs three fiducials of four corners",
            ));
        }
        let mut fids = [RigFiducial {
            corners: [Vector3::zeros(); 4],
            centroid: Vector3::zeros(),
            basis: Matrix3::identity(),
            to_unit: Matrix3::identity(),
        }; 3];
        let mut corners = [Vector3::zeros(); 12];
        for (j, f) in rig.fiducial.iter().enumerate() {
            let c: [Vector3<f64>; 4] = [0, 1, 2, 3].map(|m| Vector3::from(f.corners_mm[m]));
            let centroid = (c[0] + c[1] + c[2] + c[3]) / 4.0;
            // Normal from the diagonals; for corners CCW as seen from the camera it
            // points toward the camera (−Y on a flat model).
            let n = (c[2] - c[0]).cross(&(c[3] - c[1]));
            let n = n
                .try_normalize(1e-9)
                .ok_or_else(|| rig_err(format!("fiducial[{j}].corners_mm"), "degenerate quad"))?;
            let e1 = (c[1] - c[0]) - n * n.dot(&(c[1] - c[0]));
            let e1 = e1
                .try_normalize(1e-9)
                .ok_or_else(|| rig_err(format!("fiducial[{j}].corners_mm"), "degenerate quad"))?;
            let e2 = n.cross(&e1);
            let basis = Matrix3::from_columns(&[e1, e2, n]);
            let local = c.map(|p| {
                let d = p - centroid;
                [d.dot(&e1), d.dot(&e2)]
            });
            let to_unit = unit_square_to_quad(&local)
                .and_then(|h| h.try_inverse())
                .ok_or_else(|| rig_err(format!("fiducial[{j}].corners_mm"), "degenerate quad"))?;
            fids[j] = RigFiducial {
                corners: c,
                centroid,
                basis,
                to_unit,
            };
            corners[4 * j..4 * j + 4].copy_from_slice(&c);
        }
        let cs = fids.map(|f| f.centroid);
        let sides = [
            (cs[1] - cs[0]).norm(),
            (cs[2] - cs[1]).norm(),
            (cs[0] - cs[2]).norm(),
        ];
        if sides.iter().any(|&s| s < 1e-6) {
            return Err(rig_err("fiducial".into(), "two fiducials share a centroid"));
        }
        Ok(Self {
            fiducials: fids,
            corners,
            sides,
            plane: fit_plane(&corners),
        })
    }

    /// Camera-frame centroids → TRIAD rotation (model → camera).
    pub fn triad(&self, centres_c: &[Vector3<f64>; 3]) -> Option<Matrix3<f64>> {
        triad_points(&self.fiducials.map(|f| f.centroid), centres_c)
    }
}

/// The corners' plane if they are coplanar within [`PLANAR_TOL`].
fn fit_plane(pts: &[Vector3<f64>; 12]) -> Option<PlaneFrame> {
    let mut origin = Vector3::zeros();
    for p in pts {
        origin += p / 12.0;
    }
    let mut scatter = Matrix3::zeros();
    for p in pts {
        let d = p - origin;
        scatter += d * d.transpose();
    }
    let eig = SymmetricEigen::new(scatter);
    let n = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
    let e1 = eig.eigenvectors.column(eig.eigenvalues.imax()).into_owned();
    let e2 = n.cross(&e1);
    let radius = (eig.eigenvalues.sum() / 12.0).sqrt();
    let dev = pts
        .iter()
        .map(|p| (p - origin).dot(&n).abs())
        .fold(0.0, f64::max);
    if dev > PLANAR_TOL * radius {
        return None;
    }
    let coords = pts.map(|p| {
        let d = p - origin;
        [d.dot(&e1), d.dot(&e2)]
    });
    Some(PlaneFrame {
        origin,
        basis: Matrix3::from_columns(&[e1, e2, n]),
        coords,
    })
}

/// A candidate quad fitted as one rig fiducial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiducialFit {
    /// The fiducial's centroid in the camera frame (mean over the corner shifts), mm.
    pub centre_c: Vector3<f64>,
    /// Model → camera rotation for each corner shift `k` (rig corner m ↔ quad corner
    /// `(m + k) % 4`).
    pub rot: [Matrix3<f64>; 4],
}

/// A candidate quad prepared for identification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CandidateView {
    /// Index into the caller's candidate slice.
    pub index: usize,
    /// Corners, px (the quad's order).
    pub px: [[f64; 2]; 4],
    /// Corners in normalised undistorted coordinates.
    pub norm: [[f64; 2]; 4],
    /// Centroid, px.
    pub centroid_px: [f64; 2],
    /// The fit as each rig fiducial (`None` where it failed).
    pub fits: [Option<FiducialFit>; 3],
}

impl CandidateView {
    /// Undistorts the quad and fits it as each rig fiducial; `None` if a corner
    /// cannot be undistorted or no fit succeeds. A quad handed over clockwise (against
    /// the [`Quad`] contract) is taken in reverse order rather than dropped.
    pub fn new(index: usize, q: &Quad, cam: &CameraModel, target: &RigTarget) -> Option<Self> {
        let px = if q.signed_area_displayed() < 0.0 {
            [q.corners[0], q.corners[3], q.corners[2], q.corners[1]]
        } else {
            q.corners
        };
        let mut norm = [[0.0; 2]; 4];
        for (n, p) in norm.iter_mut().zip(&px) {
            let (x, y) = cam.undistort_pixel(p[0], p[1])?;
            *n = [x, y];
        }
        let fits = target.fiducials.map(|f| fit_fiducial(&norm, &f));
        if fits.iter().all(Option::is_none) {
            return None;
        }
        let mut c = [0.0; 2];
        for p in &px {
            c[0] += p[0] / 4.0;
            c[1] += p[1] / 4.0;
        }
        Some(Self {
            index,
            px,
            norm,
            centroid_px: c,
            fits,
        })
    }

    /// The pixel corner matched to rig corner `m` under corner shift `k`.
    #[inline]
    pub fn corner_px(&self, m: usize, k: usize) -> [f64; 2] {
        self.px[(m + k) % 4]
    }

    /// The normalised corner matched to rig corner `m` under corner shift `k`.
    #[inline]
    pub fn corner_norm(&self, m: usize, k: usize) -> [f64; 2] {
        self.norm[(m + k) % 4]
    }
}

/// Per-fiducial PnP of a planar quad (exact 4-point homography) for each corner shift.
///
/// The rotation of each shift comes from the homography's decomposition. The centroid
/// position does not: for a small target the perspective terms of the homography (and
/// with them the tilt and the decomposition's scale) are noisy, so — as the paper does —
/// the centroid is put on its viewing ray, at the range given by the affine part of the
/// homography seen from a camera turned to look straight at the centroid: there
/// `∂(x, y)/∂(a, b) = (top 2×2 of a 3×2 orthonormal matrix) / range`, whose largest
/// singular value is exactly `1 / range` whatever the tilt.
fn fit_fiducial(norm: &[[f64; 2]; 4], f: &RigFiducial) -> Option<FiducialFit> {
    let mut rot = [Matrix3::zeros(); 4];
    let mut centre = Vector3::zeros();
    for (k, r) in rot.iter_mut().enumerate() {
        let img = [0, 1, 2, 3].map(|m| norm[(m + k) % 4]);
        let h = unit_square_to_quad(&img)? * f.to_unit;
        let (r_loc, _) = decompose(&h)?;
        *r = r_loc * f.basis.transpose();
        centre += centroid_on_ray(&h)? / 4.0;
    }
    Some(FiducialFit {
        centre_c: centre,
        rot,
    })
}

/// The camera-frame position of the plane origin of homography `h` (plane mm →
/// normalised image): on the ray through `h·(0, 0, 1)`, at the affine range.
fn centroid_on_ray(h: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let c = h.column(2);
    if c.z.abs() < 1e-300 {
        return None;
    }
    let d = Vector3::new(c.x / c.z, c.y / c.z, 1.0).normalize();
    let turn = Rotation3::rotation_between(&d, &Vector3::z())?;
    let hp = turn.matrix() * h;
    let w = hp[(2, 2)];
    let (x0, y0) = (hp[(0, 2)] / w, hp[(1, 2)] / w);
    let j11 = (hp[(0, 0)] - x0 * hp[(2, 0)]) / w;
    let j12 = (hp[(0, 1)] - x0 * hp[(2, 1)]) / w;
    let j21 = (hp[(1, 0)] - y0 * hp[(2, 0)]) / w;
    let j22 = (hp[(1, 1)] - y0 * hp[(2, 1)]) / w;
    // Largest singular value of the 2×2 Jacobian, closed form.
    let fro2 = j11 * j11 + j12 * j12 + j21 * j21 + j22 * j22;
    let det = j11 * j22 - j12 * j21;
    let s2 = 0.5 * (fro2 + (fro2 * fro2 - 4.0 * det * det).max(0.0).sqrt());
    let smax = s2.sqrt();
    (smax > 0.0 && smax.is_finite()).then(|| d / smax)
}

/// One identification of a triple: which view is which rig fiducial, and each one's
/// corner shift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Identification {
    /// View index (into the caller's view list) of rig fiducial j.
    pub view: [usize; 3],
    /// Corner shift of rig fiducial j.
    pub shift: [usize; 3],
    /// Largest relative side error of the centroid triangle.
    pub screen_err: f64,
    /// TRIAD rotation, model → camera.
    pub r_triad: Matrix3<f64>,
    /// Translation consistent with `r_triad` and the camera-frame centroids, mm.
    pub t_triad: Vector3<f64>,
}

/// Orders three views counterclockwise as displayed (signed area on (u, −v) > 0).
pub fn order_ccw(views: &[CandidateView], tri: [usize; 3]) -> [usize; 3] {
    let p = tri.map(|i| views[i].centroid_px);
    let mut a = 0.0;
    for i in 0..3 {
        let (u0, v0) = (p[i][0], -p[i][1]);
        let (u1, v1) = (p[(i + 1) % 3][0], -p[(i + 1) % 3][1]);
        a += u0 * v1 - u1 * v0;
    }
    if a >= 0.0 {
        tri
    } else {
        [tri[0], tri[2], tri[1]]
    }
}

/// Tries fiducial shift `s` (rig fiducial j ↔ `ccw[(j + s) % 3]`): the rigid-triangle
/// screen, the TRIAD rotation and the corner shifts. `None` if it fails the screen.
pub fn identify(
    target: &RigTarget,
    views: &[CandidateView],
    ccw: [usize; 3],
    s: usize,
) -> Option<Identification> {
    let view = [0, 1, 2].map(|j| ccw[(j + s) % 3]);
    let (Some(f0), Some(f1), Some(f2)) = (
        views[view[0]].fits[0],
        views[view[1]].fits[1],
        views[view[2]].fits[2],
    ) else {
        return None;
    };
    let fits = [f0, f1, f2];
    let centres = fits.map(|f| f.centre_c);
    let mut screen_err: f64 = 0.0;
    for (e, side) in target.sides.iter().enumerate() {
        let d = (centres[(e + 1) % 3] - centres[e]).norm();
        screen_err = screen_err.max((d - side).abs() / side);
    }
    if screen_err > SCREEN_TOL {
        return None;
    }
    let r_triad = target.triad(&centres)?;
    let mut shift = [0; 3];
    for j in 0..3 {
        let mut best = f64::INFINITY;
        for (k, r) in fits[j].rot.iter().enumerate() {
            let a = rotation_angle_between(r, &r_triad);
            if a < best {
                best = a;
                shift[j] = k;
            }
        }
    }
    let mut mc = Vector3::zeros();
    let mut pc = Vector3::zeros();
    for (f, c) in target.fiducials.iter().zip(&centres) {
        mc += f.centroid / 3.0;
        pc += c / 3.0;
    }
    Some(Identification {
        view,
        shift,
        screen_err,
        r_triad,
        t_triad: pc - r_triad * mc,
    })
}
