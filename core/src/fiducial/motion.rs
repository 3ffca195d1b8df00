//! Where a tracked fiducial will be in the next frame, and how far off that guess may be.
//!
//! Airframe vibration moves the image by a jitter that is close to independent from
//! one frame to the next (vibration periods are far shorter than the frame interval)
//! around a mean that moves slowly (attitude, wing flex). For independent jitter of σ
//! per axis the best guess of the next centroid is the mean of the recent ones (error
//! σ·√(1 + 1/n)), not the last one (σ·√2), and a velocity extrapolation is worse still;
//! for a smooth drift without jitter the extrapolated trend is exact and the mean lags.
//! [`Motion`] therefore runs three predictors side by side on the last [`HISTORY`]
//! centroids of one fiducial —
//!
//! - **hold**: the last centroid;
//! - **mean**: the mean of the recent centroids;
//! - **trend**: the least-squares line through them, one frame ahead —
//!
//! scores each by an exponentially weighted mean square of its own past errors, per
//! image axis, and predicts with the one that has been best. The search window's
//! motion allowance, the **reach**, comes from the same errors: [`REACH_SIGMAS`] times
//! that predictor's RMS error on the worse axis, and at least [`PEAK_FACTOR`] times its
//! largest recent error. A new track starts with the reach it is given (the detector's
//! prior) and learns the observed motion from the second frame on.
//!
//! Everything is fixed-size: no allocation.

/// Centroids kept per track.
pub const HISTORY: usize = 8;

/// Weight of the newest error in the running mean squares once the track has a history
/// (≈ the last 10 frames); before that the k-th error weighs 1/(k + 1), the prior
/// counting as one, so a new track learns the motion from its first frames.
const ERR_WEIGHT: f64 = 0.1;

/// The reach in RMS errors of the chosen predictor. With 3 fiducials × 2 axes per frame,
/// a Gaussian error beyond 4 σ happens in about 4 frames in 10 000.
pub const REACH_SIGMAS: f64 = 4.0;

/// The reach is also at least this many times the largest recent error.
pub const PEAK_FACTOR: f64 = 1.5;

/// Decay per frame of the largest recent error.
const PEAK_DECAY: f64 = 0.9;

/// Smallest reach, px (sub-pixel noise of the centroids, rounding of the window).
pub const MIN_REACH_PX: f64 = 3.0;

/// The predictors, in the order of [`Motion::predictions`].
const N_PREDICTORS: usize = 3;

/// One fiducial's recent centroids and the score of each predictor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Ring of centroids, px; `next` is where the next one goes.
    hist: [[f64; 2]; HISTORY],
    len: usize,
    next: usize,
    /// Running mean square error per predictor and axis, px².
    mse: [[f64; 2]; N_PREDICTORS],
    /// Largest recent absolute error per predictor (either axis, decaying), px.
    peak: [f64; N_PREDICTORS],
    /// Errors scored so far (saturating).
    scored: u32,
}

impl Motion {
    /// A track first seen at `centroid`, allowed `prior_reach_px` of motion until its
    /// own errors say otherwise.
    pub fn new(centroid: [f64; 2], prior_reach_px: f64) -> Self {
        let s = (prior_reach_px.max(MIN_REACH_PX) / REACH_SIGMAS).powi(2);
        let mut hist = [[0.0; 2]; HISTORY];
        hist[0] = centroid;
        Self {
            hist,
            len: 1,
            next: 1 % HISTORY,
            mse: [[s; 2]; N_PREDICTORS],
            peak: [0.0; N_PREDICTORS],
            scored: 0,
        }
    }

    /// The `k`-th oldest centroid held (0 = oldest of the `len` held).
    fn at(&self, k: usize) -> [f64; 2] {
        let start = (self.next + HISTORY - self.len) % HISTORY;
        self.hist[(start + k) % HISTORY]
    }

    /// The latest centroid, px.
    pub fn last(&self) -> [f64; 2] {
        self.at(self.len - 1)
    }

    /// Centroids held (1..=[`HISTORY`]).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a track holds at least the centroid it was made with.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Hold, mean and trend predictions of the next centroid, px.
    fn predictions(&self) -> [[f64; 2]; N_PREDICTORS] {
        let n = self.len;
        let last = self.last();
        let mut mean = [0.0; 2];
        for k in 0..n {
            let c = self.at(k);
            mean[0] += c[0];
            mean[1] += c[1];
        }
        mean = [mean[0] / n as f64, mean[1] / n as f64];
        let trend = if n < 2 {
            last
        } else {
            // Least squares over t = 0..n-1, evaluated at t = n.
            let tm = 0.5 * (n - 1) as f64;
            let (mut sxx, mut sxu, mut sxv) = (0.0, 0.0, 0.0);
            for k in 0..n {
                let c = self.at(k);
                let dt = k as f64 - tm;
                sxx += dt * dt;
                sxu += dt * (c[0] - mean[0]);
                sxv += dt * (c[1] - mean[1]);
            }
            let ahead = n as f64 - tm;
            [mean[0] + ahead * sxu / sxx, mean[1] + ahead * sxv / sxx]
        };
        [last, mean, trend]
    }

    /// The predictor with the smallest running error.
    fn best(&self) -> usize {
        (0..N_PREDICTORS)
            .min_by(|&a, &b| {
                let ea = self.mse[a][0] + self.mse[a][1];
                let eb = self.mse[b][0] + self.mse[b][1];
                ea.total_cmp(&eb)
            })
            .unwrap_or(0)
    }

    /// The predicted centroid of the next frame, px.
    pub fn predict(&self) -> [f64; 2] {
        self.predictions()[self.best()]
    }

    /// How far (px, on either axis) the next centroid may lie from [`Motion::predict`].
    pub fn reach_px(&self) -> f64 {
        let b = self.best();
        let rms = self.mse[b][0].max(self.mse[b][1]).sqrt();
        (REACH_SIGMAS * rms)
            .max(PEAK_FACTOR * self.peak[b])
            .max(MIN_REACH_PX)
    }

    /// Records the centroid measured in the new frame: scores every predictor on it,
    /// then adds it to the history.
    pub fn update(&mut self, centroid: [f64; 2]) {
        let preds = self.predictions();
        self.scored = self.scored.saturating_add(1);
        let w = (1.0 / (self.scored as f64 + 1.0)).max(ERR_WEIGHT);
        for (p, pred) in preds.iter().enumerate() {
            let mut worst: f64 = 0.0;
            for a in 0..2 {
                let e = centroid[a] - pred[a];
                self.mse[p][a] = (1.0 - w) * self.mse[p][a] + w * e * e;
                worst = worst.max(e.abs());
            }
            self.peak[p] = worst.max(PEAK_DECAY * self.peak[p]);
        }
        self.hist[self.next] = centroid;
        self.next = (self.next + 1) % HISTORY;
        self.len = (self.len + 1).min(HISTORY);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use irfront_testkit::rng::{Generator, XorShift64};

    /// A deterministic ±1 pseudo-random sequence scaled to `amp`.
    fn jitter(rng: &mut XorShift64, amp: f64) -> f64 {
        amp * rng.range(-1.0, 1.0)
    }

    #[test]
    fn independent_jitter_is_predicted_by_the_mean_and_covered_by_the_reach() {
        let mut rng = XorShift64::new(0x1234_5678_9abc_def0);
        let base = [300.0, 200.0];
        let mut m = Motion::new(base, 20.0);
        let (mut worst_excess, mut mean_err, mut hold_err) = (f64::MIN, 0.0, 0.0);
        for i in 0..400 {
            let c = [
                base[0] + jitter(&mut rng, 15.0),
                base[1] + jitter(&mut rng, 15.0),
            ];
            let p = m.predict();
            let e = (c[0] - p[0]).abs().max((c[1] - p[1]).abs());
            if i > 20 {
                worst_excess = worst_excess.max(e - m.reach_px());
                mean_err += e;
                hold_err += (c[0] - m.last()[0]).abs().max((c[1] - m.last()[1]).abs());
            }
            m.update(c);
        }
        assert!(
            worst_excess < 0.0,
            "a centroid fell outside the reach by {worst_excess}"
        );
        assert!(mean_err < 0.85 * hold_err, "{mean_err} vs hold {hold_err}");
        // Uniform ±15 px: σ 8.7 px, the mean predictor's RMS ≈ 9.2 px; the reach is
        // about 4 × that, well below what a window of the largest size allows.
        let r = m.reach_px();
        assert!((25.0..50.0).contains(&r), "reach {r}");
    }

    #[test]
    fn a_steady_drift_is_extrapolated_and_the_reach_shrinks() {
        let mut m = Motion::new([100.0, 100.0], 20.0);
        for k in 1..=40 {
            m.update([100.0 + 2.0 * k as f64, 100.0 - 1.0 * k as f64]);
        }
        let p = m.predict();
        assert!(
            (p[0] - 182.0).abs() < 1e-9 && (p[1] - 59.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!(m.reach_px() < 5.0, "reach {}", m.reach_px());
        assert_eq!(m.len(), HISTORY);
        assert!(!m.is_empty());
    }

    #[test]
    fn a_new_track_keeps_its_prior() {
        let m = Motion::new([10.0, 20.0], 21.0);
        assert_eq!(m.predict(), [10.0, 20.0]);
        assert!((m.reach_px() - 21.0).abs() < 1e-9);
    }
}
