//! Sub-pixel corners (§5.1): march along each side one pixel at a time, take the slice
//! of the edge gradient across it, locate the slice's maximum to sub-pixel precision,
//! fit a line to the maxima robustly, and intersect consecutive lines.
//!
//! Slices run along the pixel axis closest to the side's normal (columns for a
//! mostly horizontal side, rows for a mostly vertical one), so every sample sits on the
//! pixel lattice and no interpolation biases the peak. The slice value is the gradient
//! component along the inward normal (the Sobel magnitude where the gradient is normal
//! to the side, and blind to edges of the opposite polarity). The slice's maximum is
//! located to sub-pixel precision by the centroid of the slice around its peak
//! sample (unbiased for any symmetric edge-spread profile; a parabolic or Gaussian
//! three-point fit is biased by up to 0.045 px depending on the sub-pixel phase).
//! Samples near the corners are skipped and outliers rejected (median absolute
//! residual), so a peeled or damaged corner does not bend its sides.

use crate::image::Image;

use super::config::FiducialConfig;
use super::polygon::{check_shape, signed_area_displayed};

/// A refined quad in the coordinates of the image it was refined on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    /// Sub-pixel corners, same order as the coarse quad.
    pub corners: [[f64; 2]; 4],
    /// Mean inward edge gradient at the accepted samples.
    pub score: f64,
    /// RMS distance of the accepted samples from their lines, px.
    pub edge_rms_px: f64,
}

/// A line `n · p = c` with unit normal `n`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Line {
    n: [f64; 2],
    c: f64,
}

impl Line {
    fn intersect(&self, o: &Line) -> Option<[f64; 2]> {
        let det = self.n[0] * o.n[1] - self.n[1] * o.n[0];
        if det.abs() < 1e-6 {
            return None;
        }
        Some([
            (self.c * o.n[1] - self.n[1] * o.c) / det,
            (self.n[0] * o.c - self.c * o.n[0]) / det,
        ])
    }
}

/// Edge refinement with preallocated sample buffers.
#[derive(Debug, Clone)]
pub struct EdgeRefiner {
    /// Edge samples: u, v, peak response, spread (second moment of the slice, px²).
    pts: Vec<[f64; 4]>,
    inlier: Vec<bool>,
    scratch: Vec<f64>,
}

/// Refinement passes: the first searches ±`SEARCH_FIRST` px around the coarse side,
/// the second ±`SEARCH_SECOND` around the first pass's lines.
const SEARCH_FIRST: i32 = 4;
const SEARCH_SECOND: i32 = 2;

/// Largest centroid half-window, px, and the slice buffer it needs.
const MAX_HALF: i32 = 10;
const MAX_WINDOW: usize = 2 * MAX_HALF as usize + 1;

/// Samples whose slice spread exceeds this multiple of the side's median are dropped.
const SPREAD_FACTOR: f64 = 1.3;

impl EdgeRefiner {
    /// Buffers for sides of up to `max_side_px` px.
    pub fn new(max_side_px: f64) -> Self {
        let n = (max_side_px * 1.5).ceil() as usize + 8;
        Self {
            pts: Vec::with_capacity(n),
            inlier: Vec::with_capacity(n),
            scratch: Vec::with_capacity(n),
        }
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.pts.capacity() * 32 + self.inlier.capacity() + self.scratch.capacity() * 8
    }

    /// Refines the coarse `quad` (counterclockwise as displayed) on the gradients
    /// `gx`, `gy` of an image whose fiducials are bright; the image's pixel (0, 0) is
    /// sensor pixel `offset`. With `cfg.camera` set, the edge samples are undistorted
    /// before the lines are fitted (the sides of a square are straight only in the
    /// undistorted image) and the corners distorted back. `None` if a side has too few
    /// good samples or the result is not a sane quad.
    pub fn refine(
        &mut self,
        gx: &Image<f32>,
        gy: &Image<f32>,
        quad: &[[f64; 2]; 4],
        cfg: &FiducialConfig,
        offset: [f64; 2],
    ) -> Option<Refined> {
        let first = self.pass(gx, gy, quad, cfg, SEARCH_FIRST, offset)?;
        let second = self.pass(gx, gy, &first.corners, cfg, SEARCH_SECOND, offset)?;
        let moved = (0..4)
            .map(|i| {
                ((second.corners[i][0] - quad[i][0]).powi(2)
                    + (second.corners[i][1] - quad[i][1]).powi(2))
                .sqrt()
            })
            .fold(0.0, f64::max);
        let side = super::polygon::mean_side(quad);
        if moved > (0.25 * side).max(4.0)
            || check_shape(&second.corners, cfg).is_err()
            || signed_area_displayed(&second.corners) <= 0.0
            || second.edge_rms_px > cfg.max_edge_rms_px
        {
            return None;
        }
        Some(second)
    }

    fn pass(
        &mut self,
        gx: &Image<f32>,
        gy: &Image<f32>,
        q: &[[f64; 2]; 4],
        cfg: &FiducialConfig,
        search: i32,
        offset: [f64; 2],
    ) -> Option<Refined> {
        let centroid = [
            (q[0][0] + q[1][0] + q[2][0] + q[3][0]) / 4.0,
            (q[0][1] + q[1][1] + q[2][1] + q[3][1]) / 4.0,
        ];
        let mut lines = [Line {
            n: [0.0; 2],
            c: 0.0,
        }; 4];
        let (mut score, mut ss, mut n_all) = (0.0, 0.0, 0usize);
        for (i, line) in lines.iter_mut().enumerate() {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            self.sample_side(gx, gy, a, b, centroid, cfg, search);
            if let Some(cam) = &cfg.camera {
                for p in &mut self.pts {
                    match cam.undistort_pixel(p[0] + offset[0], p[1] + offset[1]) {
                        Some((x, y)) => {
                            p[0] = cam.fx * x + cam.cx - offset[0];
                            p[1] = cam.fy * y + cam.cy - offset[1];
                        }
                        None => p[3] = f64::INFINITY,
                    }
                }
            }
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let min_pts = ((0.25 * len) as usize).max(5);
            let (l, s, s2, n) = self.robust_fit(min_pts)?;
            *line = l;
            score += s;
            ss += s2;
            n_all += n;
        }
        let mut corners = [[0.0; 2]; 4];
        for (i, c) in corners.iter_mut().enumerate() {
            *c = lines[(i + 3) % 4].intersect(&lines[i])?;
            if let Some(cam) = &cfg.camera {
                let x = (c[0] + offset[0] - cam.cx) / cam.fx;
                let y = (c[1] + offset[1] - cam.cy) / cam.fy;
                let d = cam.normalized_to_pixel(x, y);
                *c = [d[0] - offset[0], d[1] - offset[1]];
            }
        }
        Some(Refined {
            corners,
            score: score / n_all as f64,
            edge_rms_px: (ss / n_all as f64).sqrt(),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn sample_side(
        &mut self,
        gx: &Image<f32>,
        gy: &Image<f32>,
        a: [f64; 2],
        b: [f64; 2],
        centroid: [f64; 2],
        cfg: &FiducialConfig,
        search: i32,
    ) {
        self.pts.clear();
        let (w, h) = gx.size();
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if len < 2.0 {
            return;
        }
        // Inward unit normal.
        let mut n = [-d[1] / len, d[0] / len];
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        if n[0] * (centroid[0] - mid[0]) + n[1] * (centroid[1] - mid[1]) < 0.0 {
            n = [-n[0], -n[1]];
        }
        let margin = (cfg.corner_margin_frac * len).max(2.0);
        // March along u (slice along v) when the side is mostly horizontal.
        let along_u = d[0].abs() >= d[1].abs();
        let (ia, ib) = if along_u { (0, 1) } else { (1, 0) };
        let (lim_a, lim_b) = if along_u { (w, h) } else { (h, w) };
        let (s0, s1) = (a[ia].min(b[ia]), a[ia].max(b[ia]));
        let gxs = gx.as_slice();
        let gys = gy.as_slice();
        let resp = |m: i32, k: i32| -> f64 {
            let (x, y) = if along_u { (m, k) } else { (k, m) };
            let i = y as usize * w + x as usize;
            gxs[i] as f64 * n[0] + gys[i] as f64 * n[1]
        };
        // Centroid half-window: 3.5 σ of the edge-spread profile (Gaussian σ, the pixel
        // box and Sobel's central difference), stretched by the slice's obliquity.
        let spread = (cfg.smooth_sigma_px as f64).powi(2) + 1.0 / 12.0 + 1.0 / 3.0;
        let obliquity = n[ib].abs().max(0.5);
        let half = ((3.5 * spread.sqrt() / obliquity).ceil() as i32).clamp(2, MAX_HALF);
        let mut m = s0.ceil() as i32;
        while (m as f64) <= s1 {
            let t = (m as f64 - a[ia]) / d[ia];
            let along = t * len;
            let in_range = m >= 0 && (m as usize) < lim_a;
            if in_range && along >= margin && len - along >= margin {
                let k0 = (a[ib] + t * d[ib]).round() as i32;
                let lo = (k0 - search).max(1);
                let hi = (k0 + search).min(lim_b as i32 - 2);
                let mut best = (lo, f64::NEG_INFINITY);
                for k in lo..=hi {
                    let r = resp(m, k);
                    if r > best.1 {
                        best = (k, r);
                    }
                }
                // The centroid of the gradient slice is the edge position exactly for
                // any symmetric blur (sums of box-filtered and normalised-kernel samples
                // preserve area), unlike a peak fit on the samples, whose error depends
                // on the sub-pixel phase (measured: 0.045 px on axis-aligned edges with
                // a 3-point Gaussian fit, < 0.002 px with the centroid).
                let k = best.0;
                let lo_w = k - half;
                let hi_w = k + half;
                if k > lo
                    && k < hi
                    && best.1 > 0.0
                    && lo_w >= 4
                    && hi_w <= lim_b as i32 - 5
                    && self.pts.len() < self.pts.capacity()
                {
                    // Background under the edge: the image is
                    //   T = T_fid·cov + T_bg·(1 − cov),
                    // so the background's own gradient enters the slice weighted by the
                    // edge's cumulative profile: b_lo on one side, b_hi on the other, the
                    // step between them shaped like the edge itself. It is estimated
                    // from three samples beyond each end of the window and removed with
                    // that shape (two fixed-point rounds). A plain constant or linear
                    // baseline leaves a bias when the background outside the fiducial
                    // has a gradient and the inside has none (measured: 0.015 px with no
                    // baseline; 0.23 px at a corner crossed by a front with a linear one).
                    let b_lo = (resp(m, lo_w - 1) + resp(m, lo_w - 2) + resp(m, lo_w - 3)) / 3.0;
                    let b_hi = (resp(m, hi_w + 1) + resp(m, hi_w + 2) + resp(m, hi_w + 3)) / 3.0;
                    let nw = (hi_w - lo_w + 1) as usize;
                    let mut raw = [0.0f64; MAX_WINDOW];
                    let mut prof = [0.0f64; MAX_WINDOW];
                    for (i, r) in raw[..nw].iter_mut().enumerate() {
                        *r = resp(m, lo_w + i as i32);
                    }
                    // Start from a linear ramp between the ends.
                    for i in 0..nw {
                        let f = (i as f64 + 2.0) / (nw as f64 + 3.0);
                        prof[i] = raw[i] - (b_lo + (b_hi - b_lo) * f);
                    }
                    for _ in 0..2 {
                        let total: f64 = prof[..nw].iter().sum();
                        if total <= 0.0 {
                            break;
                        }
                        let mut run = 0.0;
                        for i in 0..nw {
                            let p = prof[i];
                            let cum = (run + 0.5 * p) / total;
                            run += p;
                            prof[i] = raw[i] - (b_lo + (b_hi - b_lo) * cum.clamp(0.0, 1.0));
                        }
                    }
                    let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
                    for (i, &r) in prof[..nw].iter().enumerate() {
                        let o = (lo_w + i as i32 - k) as f64;
                        s0 += r;
                        s1 += r * o;
                        s2 += r * o * o;
                    }
                    if s0 > 0.0 && (s1 / s0).abs() <= 1.0 {
                        let c = s1 / s0;
                        let spread = s2 / s0 - c * c;
                        let kk = k as f64 + c;
                        let p = if along_u {
                            [m as f64, kk, best.1, spread]
                        } else {
                            [kk, m as f64, best.1, spread]
                        };
                        self.pts.push(p);
                    }
                }
            }
            m += 1;
        }
    }

    /// Orthogonal least-squares line through the inliers; three rounds of rejecting
    /// samples beyond 3 robust sigmas (at least 0.1 px). Returns the line, the summed
    /// response and squared residual of the inliers, and their number.
    fn robust_fit(&mut self, min_pts: usize) -> Option<(Line, f64, f64, usize)> {
        let n = self.pts.len();
        if n < min_pts {
            return None;
        }
        // Slices whose profile is much wider than the side's typical one hold a second
        // edge (a front, a shadow, a neighbouring side): their centroid is pulled, so
        // they are dropped before fitting (measured: a front crossing a fiducial's
        // corner biased it 0.13 px without this, 0.02 px with).
        self.scratch.clear();
        self.scratch.extend(self.pts.iter().map(|p| p[3]));
        let med_spread = *self.scratch.select_nth_unstable_by(n / 2, f64::total_cmp).1;
        let max_spread = SPREAD_FACTOR * med_spread.max(0.25);
        self.inlier.clear();
        self.inlier
            .extend(self.pts.iter().map(|p| p[3] <= max_spread));
        if self.inlier.iter().filter(|f| **f).count() < min_pts {
            return None;
        }
        let mut line = Line {
            n: [0.0; 2],
            c: 0.0,
        };
        for round in 0..4 {
            line = fit_line(&self.pts, &self.inlier)?;
            if round == 3 {
                break;
            }
            self.scratch.clear();
            for p in &self.pts {
                self.scratch
                    .push((line.n[0] * p[0] + line.n[1] * p[1] - line.c).abs());
            }
            let mid = n / 2;
            let mad = *self.scratch.select_nth_unstable_by(mid, f64::total_cmp).1;
            let thr = (3.0 * 1.4826 * mad).max(0.1);
            let mut kept = 0;
            for (flag, p) in self.inlier.iter_mut().zip(&self.pts) {
                *flag = p[3] <= max_spread
                    && (line.n[0] * p[0] + line.n[1] * p[1] - line.c).abs() <= thr;
                kept += *flag as usize;
            }
            if kept < min_pts {
                return None;
            }
        }
        let (mut s, mut s2, mut k) = (0.0, 0.0, 0usize);
        for (p, _) in self.pts.iter().zip(&self.inlier).filter(|(_, f)| **f) {
            let r = line.n[0] * p[0] + line.n[1] * p[1] - line.c;
            s += p[2];
            s2 += r * r;
            k += 1;
        }
        Some((line, s, s2, k))
    }
}

fn fit_line(pts: &[[f64; 4]], inlier: &[bool]) -> Option<Line> {
    let (mut n, mut mx, mut my) = (0.0, 0.0, 0.0);
    for (p, _) in pts.iter().zip(inlier).filter(|(_, f)| **f) {
        n += 1.0;
        mx += p[0];
        my += p[1];
    }
    if n < 2.0 {
        return None;
    }
    mx /= n;
    my /= n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (p, _) in pts.iter().zip(inlier).filter(|(_, f)| **f) {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // Normal = eigenvector of the smaller eigenvalue of the scatter matrix.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy); // direction of the line
    let nrm = [-theta.sin(), theta.cos()];
    Some(Line {
        n: nrm,
        c: nrm[0] * mx + nrm[1] * my,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn line_fit_and_intersection() {
        let pts: std::vec::Vec<[f64; 4]> = (0..20)
            .map(|i| [i as f64, 0.5 * i as f64 + 1.0, 1.0, 1.0])
            .collect();
        let l = fit_line(&pts, &[true; 20]).unwrap();
        for p in &pts {
            assert!((l.n[0] * p[0] + l.n[1] * p[1] - l.c).abs() < 1e-9);
        }
        let v = Line {
            n: [1.0, 0.0],
            c: 4.0,
        };
        let x = l.intersect(&v).unwrap();
        assert!((x[0] - 4.0).abs() < 1e-9 && (x[1] - 3.0).abs() < 1e-9);
    }
}
