//! Joint Levenberg–Marquardt refinement of intrinsics, distortion and all board
//! poses, minimising the summed squared reprojection error (as OpenCV's
//! `calibrateCamera`).
//!
//! - The Jacobian is analytic throughout: fx, fy, cx, cy and the eight distortion
//!   coefficients by the chain rule through OpenCV's model, the pose through
//!   [`CameraModel::project_with_jacobians`] (Rodrigues derivative).
//! - Any subset of the twelve intrinsics may be free (the others stay at their
//!   value): fixing k3..k6 or the rational terms is how [`super::calibrate`] keeps
//!   them from running away, and with none free the same code fits poses alone
//!   (held-out views).
//! - Conditioning: the normal equations are solved with Jacobi column scaling
//!   (every parameter measured in units of its own influence on the residuals), so
//!   fx (~10³ px) and k6 (which multiplies r⁶ ~ 10⁻³) are equally well resolved,
//!   and Marquardt damping ∝ diag JᵀJ on the scaled system.
//! - Each view's residuals depend only on the intrinsics and its own pose, so `JᵀJ`
//!   is assembled from per-view blocks; the dense `J` is never formed.
//!
//! Stops when a step gains less than [`REL_TOL`] of the cost.
//!
//! Why this is not core's pose LM (`irfront_core::pose::pnp::refine_pose_lm`), and why
//! the two are not one generic solver: they share only the damping loop (about forty
//! lines), and everything around it differs on purpose. The flight pose has six
//! parameters, runs every frame and must not allocate, so it works in fixed-size
//! `nalgebra` matrices (`6×6` `JᵀJ` accumulated point by point) with Nielsen's
//! gain-ratio damping and x/f/g tolerances tuned for parity with `cv2.solvePnP`. Here
//! the problem has `n_free + 6·views` parameters (12 intrinsics at most, six per view),
//! known only at run time: dynamic matrices assembled from per-view blocks, Jacobi
//! column scaling (fx ~10³ px beside k6 multiplying r⁶ ~10⁻³), a ×10 damping schedule
//! with the step re-solved until the cost falls, and the scaled system's
//! eigen-decomposition afterwards for the covariance and its degenerate directions. One
//! solver generic over the matrix dimension would put that generic machinery (and a
//! trait for the problem) into the flight loop for forty shared lines, and would change
//! either the flight pose's validated convergence (its 1e-8 px parity with
//! `cv2.solvePnP`) or this one's.

use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;
use nalgebra::{DMatrix, DVector, Vector3};

/// Maximum LM iterations.
const MAX_ITERS: usize = 500;
/// Stop when a step lowers the cost by less than this fraction.
const REL_TOL: f64 = 1e-12;
/// The intrinsics in parameter order: fx, fy, cx, cy, then `dist[0..8]`.
pub(crate) const N_INTR: usize = 12;

/// Intrinsic parameter `i` of `cam` (order of [`N_INTR`]).
#[cfg(test)]
pub(crate) fn intr_get(cam: &CameraModel, i: usize) -> f64 {
    match i {
        0 => cam.fx,
        1 => cam.fy,
        2 => cam.cx,
        3 => cam.cy,
        _ => cam.dist[i - 4],
    }
}

fn intr_add(cam: &mut CameraModel, i: usize, d: f64) {
    match i {
        0 => cam.fx += d,
        1 => cam.fy += d,
        2 => cam.cx += d,
        3 => cam.cy += d,
        _ => cam.dist[i - 4] += d,
    }
}

/// `∂(u, v)/∂(fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6)` at normalised
/// undistorted `(x, y)`.
pub(crate) fn intrinsics_jacobian_at(cam: &CameraModel, x: f64, y: f64) -> [[f64; N_INTR]; 2] {
    let [k1, k2, _, _, k3, k4, k5, k6] = cam.dist;
    let (r2, xy) = (x * x + y * y, x * y);
    let (r4, r6) = (r2 * r2, r2 * r2 * r2);
    let a = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
    let b = 1.0 + k4 * r2 + k5 * r4 + k6 * r6;
    let (xd, yd) = cam.distort_normalized(x, y);
    let (fx, fy) = (cam.fx, cam.fy);
    // ∂radial/∂k: numerator terms r^n / b, denominator terms −a r^n / b².
    let dn = [r2 / b, r4 / b, r6 / b];
    let dd = [-a * r2 / (b * b), -a * r4 / (b * b), -a * r6 / (b * b)];
    let mut j = [[0.0; N_INTR]; 2];
    j[0][0] = xd;
    j[0][2] = 1.0;
    j[1][1] = yd;
    j[1][3] = 1.0;
    // k1, k2, k3 at dist slots 0, 1, 4; k4, k5, k6 at 5, 6, 7.
    for (slot, d) in [
        (0usize, dn[0]),
        (1, dn[1]),
        (4, dn[2]),
        (5, dd[0]),
        (6, dd[1]),
        (7, dd[2]),
    ] {
        j[0][4 + slot] = fx * x * d;
        j[1][4 + slot] = fy * y * d;
    }
    // p1, p2.
    j[0][4 + 2] = fx * 2.0 * xy;
    j[1][4 + 2] = fy * (r2 + 2.0 * y * y);
    j[0][4 + 3] = fx * (r2 + 2.0 * x * x);
    j[1][4 + 3] = fy * 2.0 * xy;
    j
}

/// The problem: board points (Z = 0) and the observed pixels of each view.
#[derive(Clone, Copy)]
pub(crate) struct Problem<'a> {
    /// Board points, mm.
    pub obj: &'a [[f64; 2]],
    /// Observed pixels per view, same order as `obj`.
    pub views: &'a [Vec<[f64; 2]>],
    /// Free intrinsics (indices in the order of [`N_INTR`]).
    pub free: &'a [usize],
}

/// The state: camera and poses.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub cam: CameraModel,
    pub poses: Vec<Pose>,
}

/// The outcome of [`Problem::solve`].
#[derive(Debug, Clone)]
pub(crate) struct Solution {
    /// The refined state.
    pub state: State,
    /// Covariance of the free intrinsics (order of [`Problem::free`]), from
    /// `σ² (JᵀJ)⁺` with `σ²` the residual variance per coordinate; `None` when
    /// there are no degrees of freedom left.
    pub covariance: Option<DMatrix<f64>>,
    /// Parameter combinations the data do not determine (eigenvalues of the scaled
    /// `JᵀJ` below [`DEGENERATE_EIGEN`] of the largest), left out of the
    /// pseudo-inverse: with the rational model, k1..k6 trading off each other.
    pub degenerate: usize,
}

/// Relative eigenvalue of the scaled `JᵀJ` below which a direction counts as not
/// determined (f64 keeps ~16 digits; the scaled matrix has a unit diagonal).
pub(crate) const DEGENERATE_EIGEN: f64 = 1e-13;

impl Problem<'_> {
    fn n_params(&self) -> usize {
        self.free.len() + 6 * self.views.len()
    }

    /// Residuals `projected − observed` of view `v` appended to `out`
    /// (a point behind the camera counts a large residual).
    fn view_residuals(&self, cam: &CameraModel, pose: &Pose, v: usize, out: &mut Vec<f64>) {
        let r = pose.rotation();
        for (o, m) in self.obj.iter().zip(&self.views[v]) {
            // A missing corner (partial board) contributes nothing.
            if super::is_missing(m) {
                out.push(0.0);
                out.push(0.0);
                continue;
            }
            let pc = r * Vector3::new(o[0], o[1], 0.0) + pose.t;
            match cam.project_camera(&pc) {
                Some(p) => {
                    out.push(p[0] - m[0]);
                    out.push(p[1] - m[1]);
                }
                None => {
                    out.push(1e6);
                    out.push(1e6);
                }
            }
        }
    }

    /// All residuals, view after view (x then y per corner).
    pub(crate) fn residuals(&self, s: &State) -> Vec<f64> {
        let mut out = Vec::with_capacity(2 * self.obj.len() * self.views.len());
        for (v, pose) in s.poses.iter().enumerate() {
            self.view_residuals(&s.cam, pose, v, &mut out);
        }
        out
    }

    fn apply_step(&self, s: &State, d: &DVector<f64>) -> State {
        let mut n = s.clone();
        for (k, &i) in self.free.iter().enumerate() {
            intr_add(&mut n.cam, i, d[k]);
        }
        let b = self.free.len();
        for (v, p) in n.poses.iter_mut().enumerate() {
            let o = b + 6 * v;
            p.rvec += Vector3::new(d[o], d[o + 1], d[o + 2]);
            p.t += Vector3::new(d[o + 3], d[o + 4], d[o + 5]);
        }
        n
    }

    /// The Jacobian block of view `v`: `2n × (n_free + 6)`, free intrinsics then the
    /// view's own pose (the rest of its row is zero).
    fn view_jacobian(&self, s: &State, v: usize) -> DMatrix<f64> {
        let nf = self.free.len();
        let mut j = DMatrix::zeros(2 * self.obj.len(), nf + 6);
        let cam = &s.cam;
        let pose = &s.poses[v];
        let rj = pose.rotation_jacobian();
        for (k, o) in self.obj.iter().enumerate() {
            if super::is_missing(&self.views[v][k]) {
                continue;
            }
            let pm = Vector3::new(o[0], o[1], 0.0);
            let pc = rj.r * pm + pose.t;
            let Some(pj) = cam.project_with_rotation_jacobian(&rj, &pose.t, &pm) else {
                continue;
            };
            let ji = intrinsics_jacobian_at(cam, pc.x / pc.z, pc.y / pc.z);
            for row in 0..2 {
                for (c, &i) in self.free.iter().enumerate() {
                    j[(2 * k + row, c)] = ji[row][i];
                }
                for c in 0..3 {
                    j[(2 * k + row, nf + c)] = pj.d_rvec[(row, c)];
                    j[(2 * k + row, nf + 3 + c)] = pj.d_t[(row, c)];
                }
            }
        }
        j
    }

    /// `JᵀJ` and `Jᵀr`, assembled from the per-view blocks (the pose columns of
    /// different views never overlap, so the dense `J` is never formed).
    fn normal_equations(&self, s: &State, r: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>) {
        let nf = self.free.len();
        let np = self.n_params();
        let npts = self.obj.len();
        let mut a = DMatrix::zeros(np, np);
        let mut g = DVector::zeros(np);
        for v in 0..self.views.len() {
            let jv = self.view_jacobian(s, v);
            let rv = r.rows(2 * v * npts, 2 * npts);
            let jtj = jv.transpose() * &jv;
            let jtr = jv.transpose() * rv;
            let o = nf + 6 * v;
            let map = |c: usize| if c < nf { c } else { o + c - nf };
            for c1 in 0..nf + 6 {
                g[map(c1)] += jtr[c1];
                for c2 in 0..nf + 6 {
                    a[(map(c1), map(c2))] += jtj[(c1, c2)];
                }
            }
        }
        (a, g)
    }

    /// Runs LM from `s`.
    pub(crate) fn solve(&self, mut s: State) -> Solution {
        let np = self.n_params();
        let mut r = DVector::from_vec(self.residuals(&s));
        let mut cost = r.norm_squared();
        let mut lambda = 1e-3;
        for _ in 0..MAX_ITERS {
            let (jtj, g) = self.normal_equations(&s, &r);
            // Jacobi scaling: D⁻¹ JᵀJ D⁻¹ has a unit diagonal.
            let dinv: Vec<f64> = (0..np)
                .map(|i| 1.0 / jtj[(i, i)].max(1e-300).sqrt())
                .collect();
            let mut scaled = jtj.clone();
            for i in 0..np {
                for k in 0..np {
                    scaled[(i, k)] *= dinv[i] * dinv[k];
                }
            }
            let gs = DVector::from_iterator(np, (0..np).map(|i| g[i] * dinv[i]));
            let mut improved = false;
            while lambda < 1e12 {
                let mut a = scaled.clone();
                for i in 0..np {
                    a[(i, i)] += lambda;
                }
                let Some(ch) = a.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let ds = -ch.solve(&gs);
                let d = DVector::from_iterator(np, (0..np).map(|i| ds[i] * dinv[i]));
                let ns = self.apply_step(&s, &d);
                let nr = DVector::from_vec(self.residuals(&ns));
                let nc = nr.norm_squared();
                if nc.is_finite() && nc < cost {
                    let rel = (cost - nc) / cost.max(1e-300);
                    s = ns;
                    r = nr;
                    cost = nc;
                    lambda = (lambda / 10.0).max(1e-15);
                    improved = rel > REL_TOL;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        let (covariance, degenerate) = match self.covariance(&s, &r) {
            Some((c, d)) => (Some(c), d),
            None => (None, 0),
        };
        Solution {
            state: s,
            covariance,
            degenerate,
        }
    }

    /// `σ² (JᵀJ)⁺` restricted to the free intrinsics (a pseudo-inverse of the
    /// Jacobi-scaled matrix, so that badly scaled columns do not spoil it), and the
    /// number of degenerate directions left out.
    fn covariance(&self, s: &State, r: &DVector<f64>) -> Option<(DMatrix<f64>, usize)> {
        let nf = self.free.len();
        let np = self.n_params();
        let observed = 2 * self
            .views
            .iter()
            .flatten()
            .filter(|p| !super::is_missing(p))
            .count();
        let dof = observed.checked_sub(np).filter(|&d| d > 0)?;
        let (jtj, _) = self.normal_equations(s, r);
        let dinv: Vec<f64> = (0..np)
            .map(|i| 1.0 / jtj[(i, i)].max(1e-300).sqrt())
            .collect();
        let mut scaled = jtj;
        for i in 0..np {
            for k in 0..np {
                scaled[(i, k)] *= dinv[i] * dinv[k];
            }
        }
        let eig = scaled.symmetric_eigen();
        let lmax = eig.eigenvalues.max();
        if !(lmax.is_finite() && lmax > 0.0) {
            return None;
        }
        let mut degenerate = 0;
        let s2 = r.norm_squared() / dof as f64;
        let mut c = DMatrix::zeros(nf, nf);
        for (e, &l) in eig.eigenvalues.iter().enumerate() {
            if l <= DEGENERATE_EIGEN * lmax {
                degenerate += 1;
                continue;
            }
            let v = eig.eigenvectors.column(e);
            for i in 0..nf {
                for k in 0..nf {
                    c[(i, k)] += v[i] * v[k] / l;
                }
            }
        }
        for i in 0..nf {
            for k in 0..nf {
                c[(i, k)] *= s2 * dinv[i] * dinv[k];
            }
        }
        Some((c, degenerate))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    // `i` indexes the parameters of the camera and the Jacobian's columns alike.
    #[allow(clippy::needless_range_loop)]
    fn intrinsics_jacobian_matches_central_differences() {
        let cam = CameraModel {
            fx: 1000.0,
            fy: 990.0,
            cx: 320.0,
            cy: 250.0,
            dist: [-0.35, 0.16, 6e-4, -4e-4, -0.04, 0.05, 0.02, 0.01],
            width: 640,
            height: 512,
        };
        let (x, y) = (0.31, -0.22);
        let j = intrinsics_jacobian_at(&cam, x, y);
        for i in 0..N_INTR {
            let h = 1e-6 * intr_get(&cam, i).abs().max(1.0);
            let (mut cp, mut cm) = (cam, cam);
            intr_add(&mut cp, i, h);
            intr_add(&mut cm, i, -h);
            let (up, um) = (cp.normalized_to_pixel(x, y), cm.normalized_to_pixel(x, y));
            for row in 0..2 {
                let num = (up[row] - um[row]) / (2.0 * h);
                assert!(
                    (num - j[row][i]).abs() < 1e-6 * num.abs().max(1.0),
                    "param {i} row {row}: {num} vs {}",
                    j[row][i]
                );
            }
        }
    }
}
