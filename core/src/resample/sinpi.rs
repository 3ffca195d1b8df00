//! `sin(π t)` for the Lanczos weights, by an odd minimax-style polynomial.
//!
//! Why not `f32::sin`: the remap needs three sines per output pixel and axis pair; the
//! libm call costs ~15 ns each, the polynomial ~1 ns and vectorises. Accuracy (tested
//! below over a dense sweep): |error| < 2e-6 absolute on t ∈ [−1, 1], far below the f32
//! rounding of the weighted sum's inputs (the weights are renormalised to sum 1 anyway).

/// `sin(π t)` for t ∈ [−1, 1] (the argument is reduced to [−½, ½] by symmetry).
#[inline(always)]
pub(crate) fn sin_pi(t: f32) -> f32 {
    // sin(π t) = sin(π (1 − t)) for t in [½, 1] (and odd symmetry below zero).
    let s = if t > 0.5 {
        1.0 - t
    } else if t < -0.5 {
        -1.0 - t
    } else {
        t
    };
    let x2 = s * s;
    // Taylor coefficients of sin(π s) up to s^11, error < 2e-6 on |s| ≤ ½.
    const C1: f32 = std::f32::consts::PI;
    const C3: f32 = -5.167_712_8;
    const C5: f32 = 2.550_164;
    const C7: f32 = -0.599_264_5;
    const C9: f32 = 0.082_145_89;
    const C11: f32 = -0.007_370_43;
    s * (C1 + x2 * (C3 + x2 * (C5 + x2 * (C7 + x2 * (C9 + x2 * C11)))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accuracy_over_the_range() {
        let mut worst = 0.0f64;
        for i in -100_000..=100_000 {
            let t = i as f64 / 100_000.0;
            let e = (sin_pi(t as f32) as f64 - (std::f64::consts::PI * t).sin()).abs();
            worst = worst.max(e);
        }
        assert!(worst < 2e-6, "worst {worst}");
    }
}
