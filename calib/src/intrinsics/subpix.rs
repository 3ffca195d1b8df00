//! Sub-pixel corner refinement by gradient orthogonality (as OpenCV's
//! `cornerSubPix`): at the true corner `q`, every image gradient `g(p)` in a window
//! is orthogonal to `p − q`, so `q` solves `Σ w g gᵀ q = Σ w g gᵀ p`, iterated with
//! the window re-centred on the estimate.

use irfront_core::Image;

/// Pixels this close to the estimate are left out: at the junction itself the
/// blurred edges curve and their gradients are not orthogonal to `p − q`
/// (OpenCV's `zeroZone`). Pixels.
const DEAD_ZONE: f64 = 1.0;

/// Central-difference gradients of `img`, zero on the border.
pub(crate) fn gradients(img: &Image<f32>) -> (Image<f32>, Image<f32>) {
    let (w, h) = img.size();
    let mut gx = Image::new(w, h, 0.0f32);
    let mut gy = Image::new(w, h, 0.0f32);
    if w < 3 || h < 3 {
        return (gx, gy);
    }
    for y in 1..h - 1 {
        let (up, mid, dn) = (img.row(y - 1), img.row(y), img.row(y + 1));
        let ox = gx.row_mut(y);
        for x in 1..w - 1 {
            ox[x] = 0.5 * (mid[x + 1] - mid[x - 1]);
        }
        let oy = gy.row_mut(y);
        for x in 1..w - 1 {
            oy[x] = 0.5 * (dn[x] - up[x]);
        }
    }
    (gx, gy)
}

/// Refines `p` with a `(2·half + 1)²` Gaussian-weighted window; `None` if the
/// system is singular or the estimate walks further than `half` from `p`.
pub(crate) fn refine(
    gx: &Image<f32>,
    gy: &Image<f32>,
    p: [f64; 2],
    half: usize,
) -> Option<[f64; 2]> {
    let (w, h) = gx.size();
    let hw = half as isize;
    let sigma = 1.0 * half as f64;
    let inv2s2 = 0.5 / (sigma * sigma);
    let mut q = p;
    for _ in 0..40 {
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        // Integer pixels around the estimate (no resampling: interpolating the
        // gradients biases the result toward the pixel grid), weighted by their
        // distance from the estimate.
        let (ix, iy) = (q[0].round() as isize, q[1].round() as isize);
        for dy in -hw..=hw {
            for dx in -hw..=hw {
                let (x, y) = (ix + dx, iy + dy);
                if x < 1 || y < 1 || x > w as isize - 2 || y > h as isize - 2 {
                    continue;
                }
                let (xf, yf) = (x as f64, y as f64);
                let d2 = (xf - q[0]).powi(2) + (yf - q[1]).powi(2);
                if d2 < DEAD_ZONE * DEAD_ZONE {
                    continue;
                }
                let wt = (-d2 * inv2s2).exp();
                let g0 = gx.get(x as usize, y as usize) as f64;
                let g1 = gy.get(x as usize, y as usize) as f64;
                let (m11, m12, m22) = (wt * g0 * g0, wt * g0 * g1, wt * g1 * g1);
                a11 += m11;
                a12 += m12;
                a22 += m22;
                b1 += m11 * xf + m12 * yf;
                b2 += m12 * xf + m22 * yf;
            }
        }
        let det = a11 * a22 - a12 * a12;
        if det.abs() <= 1e-12 * (a11 + a22).powi(2) || det == 0.0 {
            return None;
        }
        let nq = [(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det];
        let step = (nq[0] - q[0]).hypot(nq[1] - q[1]);
        q = nq;
        if (q[0] - p[0]).hypot(q[1] - p[1]) > half as f64 {
            return None;
        }
        if step < 1e-4 {
            break;
        }
    }
    Some(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refines_axis_aligned_corner_to_its_true_position() {
        // Area-sampled X-junction at (15.3, 14.7) (pixel centres at integers).
        let (cx, cy) = (15.3, 14.7);
        let mut img = Image::new(32, 32, 0.0f32);
        for y in 0..32 {
            for x in 0..32 {
                let fx = ((x as f64 + 0.5 - cx).clamp(0.0, 1.0)) as f32; // share right of cx
                let fy = ((y as f64 + 0.5 - cy).clamp(0.0, 1.0)) as f32;
                let bright = fx * fy + (1.0 - fx) * (1.0 - fy);
                img.set(x, y, bright);
            }
        }
        let b = super::super::filter::gaussian_blur(&img, 1.0);
        let (gx, gy) = gradients(&b);
        let q = refine(&gx, &gy, [15.0, 15.0], 5).unwrap();
        assert!(
            (q[0] - cx).abs() < 0.01 && (q[1] - cy).abs() < 0.01,
            "{q:?}"
        );
    }
}
