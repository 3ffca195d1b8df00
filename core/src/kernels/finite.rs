//! The finite test of the per-pixel loops.

/// `x · 0 == 0` is the finite test in a form that vectorises (NaN and ±∞ give NaN);
/// `f32::is_finite` compiles to a bit test that blocks auto-vectorisation of the
/// loops around it.
#[inline(always)]
pub(crate) fn finite(x: f32) -> bool {
    x * 0.0 == 0.0
}

#[cfg(test)]
mod tests {
    use super::finite;

    #[test]
    fn agrees_with_is_finite() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -3.0e38,
            f32::MIN_POSITIVE,
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            assert_eq!(finite(x), x.is_finite(), "{x}");
        }
    }
}
