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
/// row (each output row is a weighted sum of whole input rows, which vectorises).
pub fn fir_vertical(tmp: &[f32], w: usize, h: usize, kernel: &[f32], dst: &mut [f32]) {
    let r = kernel.len() / 2;
    dst.par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(ci, d)| {
            for (k, drow) in d.chunks_mut(w).enumerate() {
                let y = ci * ROWS_PER_TASK + k;
                drow.fill(0.0);
                for (ki, &kv) in kernel.iter().enumerate() {
                    let yy =
                        (y as isize + ki as isize - r as isize).clamp(0, h as isize - 1) as usize;
                    let trow = &tmp[yy * w..(yy + 1) * w];
                    for (o, &t) in drow.iter_mut().zip(trow) {
                        *o += kv * t;
                    }
                }
            }
        });
}

fn horizontal_row(src: &[f32], kernel: &[f32], r: usize, out: &mut [f32]) {
    let w = src.len();
    let at = |x: isize| src[x.clamp(0, w as isize - 1) as usize];
    for (x, o) in out.iter_mut().enumerate() {
        if x >= r && x + r < w {
            let win = &src[x - r..=x + r];
            *o = win.iter().zip(kernel).map(|(a, b)| a * b).sum();
        } else {
            let mut acc = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                acc += kv * at(x as isize + k as isize - r as isize);
            }
            *o = acc;
        }
    }
}
