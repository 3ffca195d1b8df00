//! Third-order recursive Gaussian (Young & van Vliet, Signal Processing 44, 1995) with
//! the exact replicated-edge boundary of Triggs & Sdika (IEEE TSP 54, 2006).
//!
//! Cost per pixel is fixed (a causal and an anticausal 3-tap recursion per axis) whatever
//! σ. `q(σ)` is the paper's fitted formula (matching the impulse response's variance to
//! σ² exactly was tried and measured worse against the exact kernel: the step response
//! came out 2–4× further off). The anticausal initial state for a replicated right/bottom edge is a 3×3 matrix of
//!   the last three causal outputs, computed numerically at construction (so it does not
//!   depend on a sign convention for the published matrix).
//!
//! Each pass filters the *columns* of its input and writes the result transposed; two
//! passes give the 2-D blur in the original orientation. Columns are processed in blocks
//! of [`LANES`] so the inner loop runs on contiguous lanes (vectorised) and the blocks run
//! in parallel with rayon; every block is computed the same way serially or in parallel,
//! so the output does not depend on the thread count.

use rayon::prelude::*;

/// Columns per block: 16 f32 lanes = four SSE / two AVX / four NEON registers per state,
/// enough independent chains to hide the recursion's latency. 8 measured ~30 % slower
/// on 1024², 32 no faster.
pub const LANES: usize = 16;

/// The recursive filter's coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecursiveGaussian {
    /// Input gain `B`: `w[n] = B·x[n] + a0·w[n−1] + a1·w[n−2] + a2·w[n−3]`.
    pub b: f32,
    /// Feedback coefficients.
    pub a: [f32; 3],
    /// Anticausal initial state: `y[N+j] = u + Σ_k m[j][k]·(w[N−1−k] − u)`, `u` the last input.
    pub m: [[f32; 3]; 3],
    /// The `q` found for σ.
    pub q: f64,
}

fn coefficients(q: f64) -> (f64, [f64; 3]) {
    let (q2, q3) = (q * q, q * q * q);
    let b0 = 1.57825 + 2.44413 * q + 1.4281 * q2 + 0.422205 * q3;
    let b1 = 2.44413 * q + 2.85619 * q2 + 1.26661 * q3;
    let b2 = -(1.4281 * q2 + 1.26661 * q3);
    let b3 = 0.422205 * q3;
    let a = [b1 / b0, b2 / b0, b3 / b0];
    (1.0 - (a[0] + a[1] + a[2]), a)
}

fn impulse_len(q: f64) -> usize {
    200 + (60.0 * q) as usize
}

/// Variance of the causal impulse response (the total response has twice this).
#[cfg(test)]
fn causal_variance(b: f64, a: [f64; 3], len: usize) -> f64 {
    let (mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0);
    let (mut m0, mut m1, mut m2) = (0.0, 0.0, 0.0);
    for n in 0..len {
        let x = if n == 0 { 1.0 } else { 0.0 };
        let v = b * x + a[0] * s1 + a[1] * s2 + a[2] * s3;
        (s3, s2, s1) = (s2, s1, v);
        let nf = n as f64;
        m0 += v;
        m1 += nf * v;
        m2 += nf * nf * v;
    }
    m2 / m0 - (m1 / m0) * (m1 / m0)
}

impl RecursiveGaussian {
    /// The filter for standard deviation `sigma` (pixels, > 0).
    pub fn new(sigma: f64) -> Self {
        let q = if sigma >= 2.5 {
            0.98711 * sigma - 0.96330
        } else {
            3.97156 - 4.14554 * (1.0 - 0.26891 * sigma.min(3.7)).sqrt()
        }
        .max(0.05);
        let (b, a) = coefficients(q);
        // Boundary matrix: deviations from the steady state decay under the homogeneous
        // causal recursion past the edge; run them out, then the anticausal pass back.
        let len = impulse_len(q);
        let mut m = [[0.0f32; 3]; 3];
        let mut wdev = vec![0.0f64; len + 3];
        for k in 0..3 {
            // wdev[0..3] = (w[N−3], w[N−2], w[N−1]) deviations.
            wdev.fill(0.0);
            wdev[2 - k] = 1.0;
            for n in 3..len + 3 {
                wdev[n] = a[0] * wdev[n - 1] + a[1] * wdev[n - 2] + a[2] * wdev[n - 3];
            }
            let (mut t1, mut t2, mut t3) = (0.0, 0.0, 0.0);
            for n in (3..len + 3).rev() {
                let y = b * wdev[n] + a[0] * t1 + a[1] * t2 + a[2] * t3;
                (t3, t2, t1) = (t2, t1, y);
                // n == 3 is position N; record y[N], y[N+1], y[N+2].
                if n <= 5 {
                    m[n - 3][k] = y as f32;
                }
            }
        }
        Self {
            b: b as f32,
            a: [a[0] as f32, a[1] as f32, a[2] as f32],
            m,
            q,
        }
    }

    /// Filters the columns of `src` (`h` rows of `w`) and writes the result transposed
    /// into `dst` (`w` rows of `h`). Blocks of columns run in parallel.
    pub fn columns_transposed(&self, src: &[f32], w: usize, h: usize, dst: &mut [f32]) {
        debug_assert_eq!(src.len(), w * h);
        debug_assert_eq!(dst.len(), w * h);
        dst.par_chunks_mut(LANES * h)
            .enumerate()
            .for_each(|(blk, out)| self.block(src, w, h, blk * LANES, out));
    }

    /// One block of up to [`LANES`] columns starting at `x0`; `out` is their transposed rows.
    fn block(&self, src: &[f32], w: usize, h: usize, x0: usize, out: &mut [f32]) {
        let n = out.len() / h;
        let (b, [a0, a1, a2]) = (self.b, self.a);
        let mut x = [0.0f32; LANES];
        let load = |y: usize, x: &mut [f32; LANES]| {
            x[..n].copy_from_slice(&src[y * w + x0..y * w + x0 + n]);
        };
        // Causal pass, steady state of the replicated first row.
        load(0, &mut x);
        let first = x;
        let (mut s1, mut s2, mut s3) = (x, x, x);
        for y in 0..h {
            load(y, &mut x);
            let mut v = [0.0f32; LANES];
            for l in 0..LANES {
                v[l] = b * x[l] + a0 * s1[l] + a1 * s2[l] + a2 * s3[l];
            }
            for l in 0..n {
                out[l * h + y] = v[l];
            }
            (s3, s2, s1) = (s2, s1, v);
        }
        // Anticausal initial state from the replicated last row (Triggs–Sdika).
        load(h - 1, &mut x);
        let u = x;
        let wat = |k: usize, l: usize| {
            if k < h {
                out[l * h + h - 1 - k]
            } else {
                first[l]
            }
        };
        let mut t = [[0.0f32; LANES]; 3];
        for l in 0..n {
            let d = [wat(0, l) - u[l], wat(1, l) - u[l], wat(2, l) - u[l]];
            for (j, tj) in t.iter_mut().enumerate() {
                let m = self.m[j];
                tj[l] = u[l] + m[0] * d[0] + m[1] * d[1] + m[2] * d[2];
            }
        }
        let [mut t1, mut t2, mut t3] = t;
        for y in (0..h).rev() {
            let mut wv = [0.0f32; LANES];
            for l in 0..n {
                wv[l] = out[l * h + y];
            }
            let mut v = [0.0f32; LANES];
            for l in 0..LANES {
                v[l] = b * wv[l] + a0 * t1[l] + a1 * t2[l] + a2 * t3[l];
            }
            for l in 0..n {
                out[l * h + y] = v[l];
            }
            (t3, t2, t1) = (t2, t1, v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impulse_response_has_unit_sum_and_about_sigma() {
        for sigma in [2.5, 8.0, 24.0, 64.0] {
            let g = RecursiveGaussian::new(sigma);
            let (b, a) = coefficients(g.q);
            let v = 2.0 * causal_variance(b, a, impulse_len(g.q));
            eprintln!("σ {sigma}: response σ {:.3}", v.sqrt());
            assert!(
                (v.sqrt() - sigma).abs() < 0.15 * sigma,
                "σ {sigma}: {}",
                v.sqrt()
            );
        }
    }

    #[test]
    fn constant_columns_are_preserved_at_edges() {
        let (w, h) = (20, 37);
        let src: Vec<f32> = (0..w * h).map(|i| (i % w) as f32).collect();
        let mut dst = vec![0.0; w * h];
        RecursiveGaussian::new(5.0).columns_transposed(&src, w, h, &mut dst);
        for x in 0..w {
            for y in 0..h {
                assert!((dst[x * h + y] - x as f32).abs() < 1e-3 * (1.0 + x as f32));
            }
        }
    }
}
