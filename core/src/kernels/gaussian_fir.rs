//! Direct separable Gaussian for small σ: the exact 3σ-truncated kernel, edge pixels
//! replicated, rows in parallel. Below [`FIR_MAX_SIGMA`] this is both exact and faster
//! than the recursive filter (whose cost does not shrink with σ and whose error grows
//! as σ falls: 3 % of the range at σ = 1).

use rayon::prelude::*;

/// Largest σ (px) served by the direct path.
pub const FIR_MAX_SIGMA: f32 = 3.0;

/// Rows per rayon task (≈ 8 k pixels at 1024 wide).
const ROWS_PER_TASK: usize = 8;

/// Horizontal pass: each row of `src` (`w` wide) convolved with `kernel` into `tmp`.
pub fn fir_horizontal(src: &[f32], w: usize, kernel: &[f32], tmp: &mut [f32]) {
    let r = kernel.len() / 2;
    tmp.par_chunks_mut(w * ROWS_PER_TASK)
        .zip(src.par_chunks(w * ROWS_PER_TASK))
        .for_each(|(t, s)| {
            for (trow, srow) in t.chunks_mut(w).zip(s.chunks(w)) {
                horizontal_row(srow, kernel, r, trow);
            }
        });
}

/// Vertical pass: columns of `tmp` (`w × h`) convolved with `kernel` into `dst`, row by
/// row (each output row is a weighted sum of whole input rows, which vectorises). The
/// kernel is symmetric, so mirrored rows are added first: `k0·t0 + Σ kj·(t−j + t+j)`,
/// half the multiplies and passes over the output row.
pub fn fir_vertical(tmp: &[f32], w: usize, h: usize, kernel: &[f32], dst: &mut [f32]) {
    let r = kernel.len() / 2;
    let row = |y: isize| {
        let yy = y.clamp(0, h as isize - 1) as usize;
        &tmp[yy * w..(yy + 1) * w]
    };
    dst.par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(ci, d)| {
            for (k, drow) in d.chunks_mut(w).enumerate() {
                let y = (ci * ROWS_PER_TASK + k) as isize;
                let k0 = kernel[r];
                for (o, &t) in drow.iter_mut().zip(row(y)) {
                    *o = k0 * t;
                }
                for j in 1..=r {
                    let kj = kernel[r + j];
                    let (a, b) = (row(y - j as isize), row(y + j as isize));
                    for ((o, &ta), &tb) in drow.iter_mut().zip(a).zip(b) {
                        *o += kj * (ta + tb);
                    }
                }
            }
        });
}

/// One row: the interior as mirrored-tap sweeps over whole slices (vectorised across
/// x), the `r` pixels at each end with replicated edges. (The previous per-pixel dot
/// product was a sequential float reduction per output and did not vectorise: 2.7 ms
/// at σ 2 on 1024² vs 1.9 ms for cv2.GaussianBlur.)
fn horizontal_row(src: &[f32], kernel: &[f32], r: usize, out: &mut [f32]) {
    let w = src.len();
    let at = |x: isize| src[x.clamp(0, w as isize - 1) as usize];
    let edge = |x: usize| {
        let mut acc = 0.0;
        for (k, &kv) in kernel.iter().enumerate() {
            acc += kv * at(x as isize + k as isize - r as isize);
        }
        acc
    };
    if w <= 2 * r {
        for (x, o) in out.iter_mut().enumerate() {
            *o = edge(x);
        }
        return;
    }
    let n = w - 2 * r;
    let inner = &mut out[r..r + n];
    let k0 = kernel[r];
    for (o, &s) in inner.iter_mut().zip(&src[r..r + n]) {
        *o = k0 * s;
    }
    for j in 1..=r {
        let kj = kernel[r + j];
        let (a, b) = (&src[r - j..r - j + n], &src[r + j..r + j + n]);
        for ((o, &sa), &sb) in inner.iter_mut().zip(a).zip(b) {
            *o += kj * (sa + sb);
        }
    }
    for x in (0..r).chain(w - r..w) {
        out[x] = edge(x);
    }
}
