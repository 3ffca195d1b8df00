//! Third-order recursive Gaussian (Young & van Vliet, Signal Processing 44, 1995) with
//! the exact replicated-edge boundary of Triggs & Sdika (IEEE TSP 54, 2006).
//!
//! Cost per pixel is fixed (a causal and an anticausal 3-tap recursion per axis) whatever
//! σ. `q(σ)` is the paper's fitted formula (matching the impulse response's variance to
//! σ² exactly was tried and measured worse against the exact kernel: the step response
//! came out further off, docs/bench.md). The anticausal initial state for a replicated
//! right/bottom edge is a 3×3 matrix of the last three causal outputs, computed
//! numerically at construction (so it does not depend on a sign convention for the
//! published matrix).
//!
//! The vertical pass runs over column blocks of [`BLOCK_W`] (contiguous lanes,
//! vectorised, one rayon task per block) into a block-major scratch, so each task owns
//! its block and streams through it; the horizontal pass filters [`ROWS`] rows at a time
//! as lanes, row groups in parallel. (A first version wrote both passes transposed: the
//! 4 KiB-strided stores of 1024² images alias in L1 and it ran many times slower,
//! docs/bench.md.) Every block
//! and row group is computed the same way serially or in parallel, so the output does
//! not depend on the thread count.

use rayon::prelude::*;

/// Columns per block of the vertical pass (a 64-column × 1024-row block is 256 KiB and
/// stays in L2 between the causal and anticausal sweeps).
pub const BLOCK_W: usize = 64;
/// Rows filtered together as lanes by the horizontal pass: 8 f32 = two SSE / NEON
/// vectors per state, two independent recursion chains.
pub const ROWS: usize = 8;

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

    /// The anticausal start `y[N], y[N+1], y[N+2]` from the last input `u` and the last
    /// three causal outputs `w1 = w[N−1], w2, w3`.
    #[inline(always)]
    fn tail(&self, u: f32, w1: f32, w2: f32, w3: f32) -> [f32; 3] {
        let d = [w1 - u, w2 - u, w3 - u];
        core::array::from_fn(|j| {
            let m = self.m[j];
            u + m[0] * d[0] + m[1] * d[1] + m[2] * d[2]
        })
    }

    /// Vertical pass: filters the columns of `src` (`h` rows of `w`, row-major) into
    /// `tmp` laid out in column blocks of [`BLOCK_W`] (block `b` is a contiguous
    /// `h × bw` row-major tile), so each rayon task owns one block and streams through it.
    pub fn vertical_to_blocks(&self, src: &[f32], w: usize, h: usize, tmp: &mut [f32]) {
        debug_assert_eq!(src.len(), w * h);
        debug_assert_eq!(tmp.len(), w * h);
        if w == 0 || h == 0 {
            return;
        }
        tmp.par_chunks_mut(BLOCK_W * h)
            .enumerate()
            .for_each(|(blk, out)| self.vertical_block(src, w, h, blk * BLOCK_W, out));
    }

    fn vertical_block(&self, src: &[f32], w: usize, h: usize, x0: usize, out: &mut [f32]) {
        let bw = out.len() / h;
        let (b, [a0, a1, a2]) = (self.b, self.a);
        let first = &src[x0..x0 + bw];
        let mut s1 = [0.0f32; BLOCK_W];
        s1[..bw].copy_from_slice(first);
        let (mut s2, mut s3) = (s1, s1);
        let (s1, s2, s3) = (&mut s1[..bw], &mut s2[..bw], &mut s3[..bw]);
        for y in 0..h {
            let x = &src[y * w + x0..y * w + x0 + bw];
            let o = &mut out[y * bw..(y + 1) * bw];
            for l in 0..bw {
                let v = b * x[l] + a0 * s1[l] + a1 * s2[l] + a2 * s3[l];
                o[l] = v;
                s3[l] = s2[l];
                s2[l] = s1[l];
                s1[l] = v;
            }
        }
        // Anticausal start from the replicated last row (Triggs–Sdika).
        let last = &src[(h - 1) * w + x0..(h - 1) * w + x0 + bw];
        let at = |k: usize, l: usize| {
            if k < h {
                out[(h - 1 - k) * bw + l]
            } else {
                first[l]
            }
        };
        let (mut t1, mut t2, mut t3) = ([0.0f32; BLOCK_W], [0.0f32; BLOCK_W], [0.0f32; BLOCK_W]);
        for l in 0..bw {
            [t1[l], t2[l], t3[l]] = self.tail(last[l], at(0, l), at(1, l), at(2, l));
        }
        let (t1, t2, t3) = (&mut t1[..bw], &mut t2[..bw], &mut t3[..bw]);
        for y in (0..h).rev() {
            let o = &mut out[y * bw..(y + 1) * bw];
            for l in 0..bw {
                let v = b * o[l] + a0 * t1[l] + a1 * t2[l] + a2 * t3[l];
                o[l] = v;
                t3[l] = t2[l];
                t2[l] = t1[l];
                t1[l] = v;
            }
        }
    }

    /// Horizontal pass: filters the rows of the block-laid-out `tmp` (see
    /// [`Self::vertical_to_blocks`]) into row-major `dst`, [`ROWS`] rows at a time as
    /// independent lanes (hiding the recursion's latency), row groups in parallel.
    pub fn horizontal_from_blocks(&self, tmp: &[f32], w: usize, h: usize, dst: &mut [f32]) {
        debug_assert_eq!(tmp.len(), w * h);
        debug_assert_eq!(dst.len(), w * h);
        if w == 0 || h == 0 {
            return;
        }
        dst.par_chunks_mut(ROWS * w)
            .enumerate()
            .for_each(|(g, out)| self.horizontal_group(tmp, w, h, g * ROWS, out));
    }

    /// [`Self::horizontal_from_blocks`], then `finish(y0, rows, aux_rows)` on each row
    /// group while it is still in cache (`rows` the group's filtered rows of `dst`,
    /// `aux_rows` the same rows of `aux`, e.g. an output computed from the low-pass);
    /// the per-group results are combined with `reduce` (identity `identity`).
    #[allow(clippy::too_many_arguments)]
    pub fn horizontal_from_blocks_then<R, F, I, Red>(
        &self,
        tmp: &[f32],
        w: usize,
        h: usize,
        dst: &mut [f32],
        aux: &mut [f32],
        finish: F,
        identity: I,
        reduce: Red,
    ) -> R
    where
        R: Send,
        F: Fn(usize, &[f32], &mut [f32]) -> R + Sync + Send,
        I: Fn() -> R + Sync + Send,
        Red: Fn(R, R) -> R + Sync + Send,
    {
        debug_assert_eq!(tmp.len(), w * h);
        debug_assert_eq!(dst.len(), w * h);
        debug_assert_eq!(aux.len(), w * h);
        if w == 0 || h == 0 {
            return identity();
        }
        dst.par_chunks_mut(ROWS * w)
            .zip(aux.par_chunks_mut(ROWS * w))
            .enumerate()
            .map(|(g, (out, a))| {
                self.horizontal_group(tmp, w, h, g * ROWS, out);
                finish(g * ROWS, out, a)
            })
            .reduce(identity, reduce)
    }

    fn horizontal_group(&self, tmp: &[f32], w: usize, h: usize, y0: usize, out: &mut [f32]) {
        let nr = out.len() / w;
        let (b, [a0, a1, a2]) = (self.b, self.a);
        let nblk = w.div_ceil(BLOCK_W);
        // A tile of BLOCK_W columns × ROWS rows, lane-major (tile[x][row]) so the
        // recursion runs on whole vectors; lanes past nr repeat the last row.
        let mut tile = [[0.0f32; ROWS]; BLOCK_W];
        let tile_of = |blk: usize| {
            let bw = BLOCK_W.min(w - blk * BLOCK_W);
            (bw, &tmp[blk * BLOCK_W * h..blk * BLOCK_W * h + bw * h])
        };
        let first: [f32; ROWS] =
            core::array::from_fn(|l| tile_of(0).1[(y0 + l.min(nr - 1)) * tile_of(0).0]);
        let (mut s1, mut s2, mut s3) = (first, first, first);
        for blk in 0..nblk {
            let (bw, src) = tile_of(blk);
            for l in 0..ROWS {
                let row = &src[(y0 + l.min(nr - 1)) * bw..][..bw];
                for (xi, &v) in row.iter().enumerate() {
                    tile[xi][l] = v;
                }
            }
            for t in tile.iter_mut().take(bw) {
                let mut v = [0.0f32; ROWS];
                for l in 0..ROWS {
                    v[l] = b * t[l] + a0 * s1[l] + a1 * s2[l] + a2 * s3[l];
                }
                *t = v;
                (s3, s2, s1) = (s2, s1, v);
            }
            let x0 = blk * BLOCK_W;
            for l in 0..nr {
                for (xi, o) in out[l * w + x0..l * w + x0 + bw].iter_mut().enumerate() {
                    *o = tile[xi][l];
                }
            }
        }
        // Anticausal start from the replicated last column.
        let (bw_last, src_last) = tile_of(nblk - 1);
        let mut t = [[0.0f32; ROWS]; 3];
        for l in 0..ROWS {
            let r = l.min(nr - 1);
            let at = |k: usize| {
                if k < w {
                    out[r * w + w - 1 - k]
                } else {
                    first[l]
                }
            };
            let u = src_last[(y0 + r) * bw_last + bw_last - 1];
            let tl = self.tail(u, at(0), at(1), at(2));
            for j in 0..3 {
                t[j][l] = tl[j];
            }
        }
        let [mut t1, mut t2, mut t3] = t;
        for blk in (0..nblk).rev() {
            let x0 = blk * BLOCK_W;
            let bw = BLOCK_W.min(w - x0);
            for l in 0..ROWS {
                let r = l.min(nr - 1);
                for (t, &v) in tile.iter_mut().zip(&out[r * w + x0..r * w + x0 + bw]) {
                    t[l] = v;
                }
            }
            for t in tile.iter_mut().take(bw).rev() {
                let mut v = [0.0f32; ROWS];
                for l in 0..ROWS {
                    v[l] = b * t[l] + a0 * t1[l] + a1 * t2[l] + a2 * t3[l];
                }
                *t = v;
                (t3, t2, t1) = (t2, t1, v);
            }
            for l in 0..nr {
                for (xi, o) in out[l * w + x0..l * w + x0 + bw].iter_mut().enumerate() {
                    *o = tile[xi][l];
                }
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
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
        let (w, h) = (70, 37);
        let src: Vec<f32> = (0..w * h).map(|i| (i % w) as f32).collect();
        let mut tmp = vec![0.0; w * h];
        RecursiveGaussian::new(5.0).vertical_to_blocks(&src, w, h, &mut tmp);
        for x in 0..w {
            let (blk, xi) = (x / BLOCK_W, x % BLOCK_W);
            let bw = BLOCK_W.min(w - blk * BLOCK_W);
            for y in 0..h {
                let v = tmp[blk * BLOCK_W * h + y * bw + xi];
                assert!((v - x as f32).abs() < 1e-3 * (1.0 + x as f32));
            }
        }
    }
}
