//! Second-stage sub-pixel refinement by point symmetry: around a chessboard corner
//! the (blurred) image is symmetric under a half-turn about the corner — two straight
//! lines crossing stay two straight lines under perspective, and a symmetric blur
//! keeps the symmetry — so the corner `q` minimises
//! `Σ_d (I(q + d) − I(q − d) − 2 g·d − (h·d)(I(q + d) + I(q − d) − 2 m))²` over a
//! disc of offsets `d`. Two shading terms keep the sensor and the plate from
//! biasing it: `g`, an additive linear gradient (uneven heating, the offset ramp),
//! and `h`, a multiplicative one (vignetting and the gain ramp scale the contrast,
//! so the difference across the corner grows with the pattern itself: with
//! `I = O + G·S`, `G = G₀(1 + γ·d)`, the difference is `2 o·d + (γ·d)(I₊ + I₋ − 2O)`);
//! `m` is the window's mean, which only conditions the system. Gauss–Newton on
//! `(q, g, h)`. Measured on rendered boards: uneven-heating ramp + hot spot 0.30 px
//! without `g` → 0.027 px with it. On the issue-12 set (25 % vignetting) without
//! `h` every corner was pulled ≈ 0.015 px toward the image centre (the brighter
//! side), which the fit turned into a focal length 0.07 px long; see
//! `docs/calibration.md`.
//!
//! Unlike gradient orthogonality, the residuals are linear in the image noise, which
//! roughly halves the noise-induced error at low SNR (see the tests in
//! `calib/tests/intrinsics_*.rs`). Bilinear sampling errors cancel to first order
//! because `q + d` and `q − d` have mirrored sub-pixel phases.

use irfront_core::Image;

use nalgebra::{Matrix6, Vector6};

use super::filter::bilinear;

/// Smallest window half-size at which the multiplicative shading term `h` is
/// fitted, pixels. The bias it removes grows with the window (the contrast changes
/// by `γ·half` across it), while in a small window (the thin squares of a board
/// tilted 60°) it is poorly determined and only adds noise: on the issue-12 set,
/// fitted from 4 px on, the corners of its 60° view got 35 % noisier.
const GAIN_MIN_HALF: usize = 8;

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
    let inside =
        |x: f64, y: f64| x >= 1.0 && y >= 1.0 && x <= (w - 2) as f64 && y <= (h - 2) as f64;
    // The offsets of the half disc (the other half is their mirror).
    let offsets: Vec<(f64, f64)> = (0..=hw)
        .flat_map(|dy| (-hw..=hw).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| !((dy == 0 && dx <= 0) || dx * dx + dy * dy > r2max))
        .map(|(dx, dy)| (dx as f64, dy as f64))
        .collect();
    // The window's mean level, so that `h` multiplies the contrast only.
    let (mut m, mut nm) = (0.0f64, 0usize);
    for &(dx, dy) in &offsets {
        for (x, y) in [(p[0] + dx, p[1] + dy), (p[0] - dx, p[1] - dy)] {
            if inside(x, y) {
                m += bilinear(s, x, y) as f64;
                nm += 1;
            }
        }
    }
    let m = m / nm.max(1) as f64;
    // Unknowns: q, an additive shading gradient `g` (uneven heating adds `2 g·d` to
    // every difference) and a multiplicative one `h` (vignetting scales it).
    let mut g = [0.0f64; 2];
    let mut hg = [0.0f64; 2];
    let fit_gain = half >= GAIN_MIN_HALF;
    for _ in 0..20 {
        let mut a = Matrix6::<f64>::zeros();
        let mut b = Vector6::<f64>::zeros();
        for &(fdx, fdy) in &offsets {
            let (xp, yp) = (q[0] + fdx, q[1] + fdy);
            let (xm, ym) = (q[0] - fdx, q[1] - fdy);
            if !inside(xp, yp) || !inside(xm, ym) {
                continue;
            }
            let (ip, im) = (bilinear(s, xp, yp) as f64, bilinear(s, xm, ym) as f64);
            let hd = hg[0] * fdx + hg[1] * fdy;
            let sum = ip + im - 2.0 * m;
            let e = ip - im - 2.0 * (g[0] * fdx + g[1] * fdy) - hd * sum;
            let (gxp, gxm) = (bilinear(gx, xp, yp) as f64, bilinear(gx, xm, ym) as f64);
            let (gyp, gym) = (bilinear(gy, xp, yp) as f64, bilinear(gy, xm, ym) as f64);
            let j = Vector6::new(
                gxp - gxm - hd * (gxp + gxm),
                gyp - gym - hd * (gyp + gym),
                -2.0 * fdx,
                -2.0 * fdy,
                if fit_gain { -fdx * sum } else { 0.0 },
                if fit_gain { -fdy * sum } else { 0.0 },
            );
            a += j * j.transpose();
            b += j * e;
        }
        if !fit_gain {
            a[(4, 4)] = 1.0;
            a[(5, 5)] = 1.0;
        }
        let d = -a.cholesky()?.solve(&b);
        if !d.iter().all(|v| v.is_finite()) {
            return None;
        }
        q = [q[0] + d[0], q[1] + d[1]];
        g = [g[0] + d[2], g[1] + d[3]];
        hg = [hg[0] + d[4], hg[1] + d[5]];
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
