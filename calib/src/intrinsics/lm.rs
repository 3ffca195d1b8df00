//! Joint Levenberg–Marquardt refinement of intrinsics, distortion and all board
//! poses, minimising the summed squared reprojection error (as OpenCV's
//! `calibrateCamera`). Jacobian: analytic for fx, fy, cx, cy; central differences
//! for the distortion terms and the six pose parameters of each view (each view's
//! pose perturbs only that view's residuals, so the cost is a few projections per
//! parameter). Marquardt scaling (damping ∝ diag JᵀJ).

use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;
use nalgebra::{DMatrix, DVector, Vector3};

/// Maximum LM iterations.
const MAX_ITERS: usize = 500;

/// The problem: board points (Z = 0) and the observed pixels of each view.
pub(crate) struct Problem<'a> {
    /// Board points, mm.
    pub obj: &'a [[f64; 2]],
    /// Observed pixels per view, same order as `obj`.
    pub views: &'a [Vec<[f64; 2]>],
    /// Distortion slots that are free (indices into `[k1 … k6]`).
    pub free_dist: &'a [usize],
}

/// The state: camera and poses.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub cam: CameraModel,
    pub poses: Vec<Pose>,
}

impl Problem<'_> {
    fn n_intr(&self) -> usize {
        4 + self.free_dist.len()
    }

    fn n_params(&self) -> usize {
        self.n_intr() + 6 * self.views.len()
    }

    /// Residuals `projected − observed` of view `v` appended to `out`
    /// (a point behind the camera counts a large residual).
    fn view_residuals(&self, cam: &CameraModel, pose: &Pose, v: usize, out: &mut Vec<f64>) {
        let r = pose.rotation();
        for (o, m) in self.obj.iter().zip(&self.views[v]) {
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

    pub(crate) fn residuals(&self, s: &State) -> Vec<f64> {
        let mut out = Vec::with_capacity(2 * self.obj.len() * self.views.len());
        for (v, pose) in s.poses.iter().enumerate() {
            self.view_residuals(&s.cam, pose, v, &mut out);
        }
        out
    }

    fn apply_step(&self, s: &State, d: &DVector<f64>) -> State {
        let mut n = s.clone();
        n.cam.fx += d[0];
        n.cam.fy += d[1];
        n.cam.cx += d[2];
        n.cam.cy += d[3];
        for (k, &slot) in self.free_dist.iter().enumerate() {
            n.cam.dist[slot] += d[4 + k];
        }
        let b = self.n_intr();
        for (v, p) in n.poses.iter_mut().enumerate() {
            let o = b + 6 * v;
            p.rvec += Vector3::new(d[o], d[o + 1], d[o + 2]);
            p.t += Vector3::new(d[o + 3], d[o + 4], d[o + 5]);
        }
        n
    }

    fn jacobian(&self, s: &State) -> DMatrix<f64> {
        let npts = self.obj.len();
        let nres = 2 * npts * self.views.len();
        let mut j = DMatrix::zeros(nres, self.n_params());
        let cam = &s.cam;
        // Intrinsics: analytic.
        for (v, pose) in s.poses.iter().enumerate() {
            let r = pose.rotation();
            for (k, o) in self.obj.iter().enumerate() {
                let pc = r * Vector3::new(o[0], o[1], 0.0) + pose.t;
                if pc.z <= 1e-9 {
                    continue;
                }
                let (xd, yd) = cam.distort_normalized(pc.x / pc.z, pc.y / pc.z);
                let row = 2 * (v * npts + k);
                j[(row, 0)] = xd;
                j[(row, 2)] = 1.0;
                j[(row + 1, 1)] = yd;
                j[(row + 1, 3)] = 1.0;
            }
        }
        // Distortion: central differences over all views.
        let (mut rp, mut rm) = (Vec::with_capacity(nres), Vec::with_capacity(nres));
        for (c, &slot) in self.free_dist.iter().enumerate() {
            let h = 1e-6;
            let (mut cp, mut cm) = (*cam, *cam);
            cp.dist[slot] += h;
            cm.dist[slot] -= h;
            rp.clear();
            rm.clear();
            for (v, pose) in s.poses.iter().enumerate() {
                self.view_residuals(&cp, pose, v, &mut rp);
                self.view_residuals(&cm, pose, v, &mut rm);
            }
            for i in 0..nres {
                j[(i, 4 + c)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        // Poses: central differences, one view at a time.
        let b = self.n_intr();
        for (v, pose) in s.poses.iter().enumerate() {
            let tscale = pose.t.norm().max(1.0);
            for q in 0..6 {
                let h = if q < 3 { 1e-6 } else { 1e-6 * tscale };
                let (mut pp, mut pm) = (*pose, *pose);
                if q < 3 {
                    pp.rvec[q] += h;
                    pm.rvec[q] -= h;
                } else {
                    pp.t[q - 3] += h;
                    pm.t[q - 3] -= h;
                }
                rp.clear();
                rm.clear();
                self.view_residuals(cam, &pp, v, &mut rp);
                self.view_residuals(cam, &pm, v, &mut rm);
                let row0 = 2 * v * npts;
                for i in 0..2 * npts {
                    j[(row0 + i, b + 6 * v + q)] = (rp[i] - rm[i]) / (2.0 * h);
                }
            }
        }
        j
    }

    /// Runs LM from `s`; returns the refined state.
    pub(crate) fn solve(&self, mut s: State) -> State {
        let mut r = DVector::from_vec(self.residuals(&s));
        let mut cost = r.norm_squared();
        let mut lambda = 1e-3;
        for _ in 0..MAX_ITERS {
            let j = self.jacobian(&s);
            let jt = j.transpose();
            let jtj = &jt * &j;
            let g = &jt * &r;
            let mut improved = false;
            while lambda < 1e12 {
                let mut a = jtj.clone();
                for i in 0..a.nrows() {
                    a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
                }
                let Some(ch) = a.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let d = -ch.solve(&g);
                let ns = self.apply_step(&s, &d);
                let nr = DVector::from_vec(self.residuals(&ns));
                let nc = nr.norm_squared();
                if nc.is_finite() && nc < cost {
                    let rel = (cost - nc) / cost.max(1e-300);
                    s = ns;
                    r = nr;
                    cost = nc;
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = rel > 1e-14;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        s
    }
}
