//! Cost per frame by difference of two run lengths: `(t_long − t_short) / (n_long −
//! n_short)`. Whatever a run pays once (process start, bundle open, calibration,
//! pipeline build, the fiducial lock, the last burst's products, closing the log)
//! cancels; what is left is the steady-state cost of one more frame.

use serde::Serialize;

/// One timed run: `frames` frames in `wall_ms` milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunLength {
    /// Frames processed.
    pub frames: usize,
    /// Wall time of the whole run, ms.
    pub wall_ms: f64,
}

/// Milliseconds per frame from a short and a long run; `None` when the long run is
/// not longer (no difference to take) or either time is not finite.
pub fn per_frame_ms(short: RunLength, long: RunLength) -> Option<f64> {
    if long.frames <= short.frames || !short.wall_ms.is_finite() || !long.wall_ms.is_finite() {
        return None;
    }
    Some((long.wall_ms - short.wall_ms) / (long.frames - short.frames) as f64)
}

/// The fixed cost the difference removed: the short run's time minus its frames at
/// the per-frame rate.
pub fn fixed_ms(short: RunLength, long: RunLength) -> Option<f64> {
    per_frame_ms(short, long).map(|f| short.wall_ms - f * short.frames as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(frames: usize, wall_ms: f64) -> RunLength {
        RunLength { frames, wall_ms }
    }

    #[test]
    fn difference_removes_the_fixed_cost() {
        // 500 ms once + 90 ms per frame.
        let (s, l) = (r(24, 500.0 + 24.0 * 90.0), r(96, 500.0 + 96.0 * 90.0));
        assert!((per_frame_ms(s, l).unwrap() - 90.0).abs() < 1e-9);
        assert!((fixed_ms(s, l).unwrap() - 500.0).abs() < 1e-9);
        // Order matters: the long run must be the longer.
        assert_eq!(per_frame_ms(l, s), None);
        assert_eq!(per_frame_ms(s, s), None);
        assert_eq!(per_frame_ms(r(4, f64::NAN), r(16, 10.0)), None);
    }

    #[test]
    fn negative_difference_is_reported_not_hidden() {
        // Noise can make the long run cheaper per frame than the fixed cost suggests;
        // the arithmetic reports what was measured.
        assert_eq!(per_frame_ms(r(1, 100.0), r(3, 90.0)), Some(-5.0));
    }
}
