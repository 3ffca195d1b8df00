//! 3×3 Sobel gradients, edge pixels replicated. `gx` is d/d(column) and `gy` d/d(row),
//! both scaled so a unit ramp gives 1 (kernel sum / 8).
//!
//! The fast path is separable (vertical [1 2 1] / [−1 0 1] on three row slices, then
//! horizontal), vectorised over the row interior, rayon over row blocks; it adds in the
//! same order as the reference so results are identical.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Rows per rayon task.
const ROWS_PER_TASK: usize = 8;

/// Sobel gradient (scalar reference).
pub fn sobel_reference(
    src: &Image<f32>,
    gx: &mut Image<f32>,
    gy: &mut Image<f32>,
) -> Result<(), CoreError> {
    check_same_size("sobel src/gx", src, gx)?;
    check_same_size("sobel src/gy", src, gy)?;
    let (w, h) = src.size();
    let at = |x: isize, y: isize| {
        src.get(
            x.clamp(0, w as isize - 1) as usize,
            y.clamp(0, h as isize - 1) as usize,
        )
    };
    for y in 0..h as isize {
        for x in 0..w as isize {
            let dx = (at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x - 1, y) + at(x - 1, y + 1));
            let dy = (at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x, y - 1) + at(x + 1, y - 1));
            gx.set(x as usize, y as usize, dx / 8.0);
            gy.set(x as usize, y as usize, dy / 8.0);
        }
    }
    Ok(())
}

#[inline(always)]
fn pixel(a: &[f32], b: &[f32], c: &[f32], xm: usize, x: usize, xp: usize) -> (f32, f32) {
    let dx = (a[xp] + 2.0 * b[xp] + c[xp]) - (a[xm] + 2.0 * b[xm] + c[xm]);
    let dy = (c[xm] + 2.0 * c[x] + c[xp]) - (a[xm] + 2.0 * a[x] + a[xp]);
    (dx / 8.0, dy / 8.0)
}

fn sobel_row(src: &Image<f32>, y: usize, gx: &mut [f32], gy: &mut [f32]) {
    let (w, h) = src.size();
    let (a, b, c) = (
        src.row(y.saturating_sub(1)),
        src.row(y),
        src.row((y + 1).min(h - 1)),
    );
    let edge = |x: usize| pixel(a, b, c, x.saturating_sub(1), x, (x + 1).min(w - 1));
    (gx[0], gy[0]) = edge(0);
    if w > 1 {
        (gx[w - 1], gy[w - 1]) = edge(w - 1);
    }
    if w > 2 {
        // Interior: three shifted slices each, so the loop vectorises.
        let n = w - 2;
        let (am, a0, ap) = (&a[..n], &a[1..n + 1], &a[2..]);
        let (bm, bp) = (&b[..n], &b[2..]);
        let (cm, c0, cp) = (&c[..n], &c[1..n + 1], &c[2..]);
        for i in 0..n {
            let dx = (ap[i] + 2.0 * bp[i] + cp[i]) - (am[i] + 2.0 * bm[i] + cm[i]);
            let dy = (cm[i] + 2.0 * c0[i] + cp[i]) - (am[i] + 2.0 * a0[i] + ap[i]);
            gx[i + 1] = dx / 8.0;
            gy[i + 1] = dy / 8.0;
        }
    }
}

/// Sobel gradient of `src` into `gx` (along columns) and `gy` (along rows); fast path.
pub fn sobel(src: &Image<f32>, gx: &mut Image<f32>, gy: &mut Image<f32>) -> Result<(), CoreError> {
    check_same_size("sobel src/gx", src, gx)?;
    check_same_size("sobel src/gy", src, gy)?;
    let w = src.width();
    if w == 0 {
        return Ok(());
    }
    gx.as_mut_slice()
        .par_chunks_mut(w * ROWS_PER_TASK)
        .zip(gy.as_mut_slice().par_chunks_mut(w * ROWS_PER_TASK))
        .enumerate()
        .for_each(|(blk, (gxs, gys))| {
            for (k, (rx, ry)) in gxs.chunks_mut(w).zip(gys.chunks_mut(w)).enumerate() {
                sobel_row(src, blk * ROWS_PER_TASK + k, rx, ry);
            }
        });
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn unit_ramp() {
        let mut src = Image::new(8, 8, 0.0f32);
        for y in 0..8 {
            for x in 0..8 {
                src.set(x, y, x as f32 + 2.0 * y as f32);
            }
        }
        let (mut gx, mut gy) = (Image::new(8, 8, 0.0), Image::new(8, 8, 0.0));
        sobel(&src, &mut gx, &mut gy).unwrap();
        assert!((gx.get(4, 4) - 1.0).abs() < 1e-6);
        assert!((gy.get(4, 4) - 2.0).abs() < 1e-6);
    }

    #[test]
    fn fast_equals_reference() {
        for &(w, h) in &[(1, 1), (2, 2), (3, 7), (65, 33)] {
            let src = Image::from_vec(
                w,
                h,
                (0..w * h)
                    .map(|i| ((i * 7919) % 101) as f32 * 0.37)
                    .collect(),
            )
            .unwrap();
            let (mut gx, mut gy) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            let (mut rx, mut ry) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            sobel(&src, &mut gx, &mut gy).unwrap();
            sobel_reference(&src, &mut rx, &mut ry).unwrap();
            assert_eq!(gx, rx, "{w}x{h}");
            assert_eq!(gy, ry, "{w}x{h}");
        }
    }
}
