//! Second-stage sub-pixel refinement by point symmetry: around a chessboard corner
//! the (blurred) image is symmetric under a half-turn about the corner — two straight
//! lines crossing stay two straight lines under perspective, and a symmetric blur
//! keeps the symmetry — so the corner `q` minimises
//! `Σ_d (I(q + d) − I(q − d) − 2 g·d)²` over a disc of offsets `d`, where `g` is a
//! local linear shading gradient (uneven heating of the board). Gauss–Newton on
//! `(q, g)`. Measured on rendered boards: uneven-heating ramp + hot spot 0.30 px
//! without `g` → 0.027 px with it; the two extra unknowns cost ≈ 15 % in noise.
//!
//! Unlike gradient orthogonality, the residuals are linear in the image noise, which
//! roughly halves the noise-induced error at low SNR (see the tests in
//! `calib/tests/intrinsics_*.rs`). Bilinear sampling errors cancel to first order
//! because `q + d` and `q − d` have mirrored sub-pixel phases.

use irfront_core::Image;

use nalgebra::{Matrix4, Vector4};

use super::filter::bilinear;

/// Refines `p` on the smoothed image `s` with gradients `gx`, `gy` over a disc of
/// radius `half`; `None` if singular or if it walks more than 1.5 px.
pub(crate) fn refine_symmetric(
    s: &Image<f32>,
    gx: &Image<f32>,
    gy: &Image<f32>,
    p: [f64; 2],
    half: usize,
) -> Option<[f64; 2]> {
    let (w, h) = s.size();
    let hw = half as isize;
    let r2max = (half * half) as isize;
    let mut q = p;
    // Unknowns: q and a local linear shading gradient `g` (uneven heating adds
    // `2 g·d` to every difference, which would otherwise bias q).
    let mut g = [0.0f64; 2];
    for _ in 0..20 {
        let mut a = Matrix4::<f64>::zeros();
        let mut b = Vector4::<f64>::zeros();
        for dy in 0..=hw {
            for dx in -hw..=hw {
                if (dy == 0 && dx <= 0) || dx * dx + dy * dy > r2max {
                    continue;
                }
                let (fdx, fdy) = (dx as f64, dy as f64);
                let (xp, yp) = (q[0] + fdx, q[1] + fdy);
                let (xm, ym) = (q[0] - fdx, q[1] - fdy);
                let inside = |x: f64, y: f64| {
                    x >= 1.0 && y >= 1.0 && x <= (w - 2) as f64 && y <= (h - 2) as f64
                };
                if !inside(xp, yp) || !inside(xm, ym) {
                    continue;
                }
                let e = (bilinear(s, xp, yp) - bilinear(s, xm, ym)) as f64
                    - 2.0 * (g[0] * fdx + g[1] * fdy);
                let j = Vector4::new(
                    (bilinear(gx, xp, yp) - bilinear(gx, xm, ym)) as f64,
                    (bilinear(gy, xp, yp) - bilinear(gy, xm, ym)) as f64,
                    -2.0 * fdx,
                    -2.0 * fdy,
                );
                a += j * j.transpose();
                b += j * e;
            }
        }
        let d = -a.cholesky()?.solve(&b);
        if !d.iter().all(|v| v.is_finite()) {
            return None;
        }
        q = [q[0] + d[0], q[1] + d[1]];
        g = [g[0] + d[2], g[1] + d[3]];
        if (q[0] - p[0]).hypot(q[1] - p[1]) > 1.5 {
            return None;
        }
        if d[0].hypot(d[1]) < 1e-4 {
            break;
        }
    }
    Some(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_on_a_rotated_blurred_junction() {
        let (cx, cy) = (15.37, 14.71);
        let (c, sn) = (0.4f64.cos(), 0.4f64.sin());
        let mut img = Image::new(32, 32, 0.0f32);
        for y in 0..32 {
            for x in 0..32 {
                let mut acc = 0.0;
                for k in 0..64 {
                    let (fx, fy) = ((k % 8) as f64 / 8.0 - 0.4375, (k / 8) as f64 / 8.0 - 0.4375);
                    let (dx, dy) = (x as f64 + fx - cx, y as f64 + fy - cy);
                    let (u, v) = (c * dx + sn * dy, -sn * dx + c * dy);
                    acc += if (u > 0.0) == (v > 0.0) { 1.0 } else { 0.0 };
                }
                img.set(x, y, acc / 64.0);
            }
        }
        let s = super::super::filter::gaussian_blur(&img, 1.0);
        let (gx, gy) = super::super::subpix::gradients(&s);
        let q = refine_symmetric(&s, &gx, &gy, [15.0, 15.0], 6).unwrap();
        assert!(
            (q[0] - cx).abs() < 0.01 && (q[1] - cy).abs() < 0.01,
            "{q:?}"
        );
    }
}
