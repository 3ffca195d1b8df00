//! The bad-pixel map from the coldest and warmest plates (and all plates' temporal noise).
//!
//! Reasons, in the order they are tested:
//! - **dead**: no response (`warm − cold < NO_RESPONSE_FRACTION ·` the array's median
//!   response) and a low level (cold-plate mean below `LOW_LEVEL_FRACTION ·` the array's
//!   median cold level);
//! - **stuck**: no response and constant in time (pooled temporal variance below
//!   `CONSTANT_FRACTION ·` the array's median);
//! - any other non-responding pixel is **dead** too;
//! - **flickering**: the pooled, per-plate-normalised temporal variance is more than
//!   `ROBUST_K` robust σ (1.4826·MAD) above the array's median;
//! - **out of family**: the two-point gain is more than `ROBUST_K` robust σ from the
//!   array's median gain.
//!
//! With 8 frames per plate and 3 plates the pooled variance has 21 degrees of freedom,
//! so 6 robust σ is a false-alarm rate well below 1e-6 for Gaussian temporal noise.

use irfront_core::radiometry::BadPixel;
use rayon::prelude::*;

use crate::plate_stats::{TemporalStats, median, median_and_robust_sigma};

/// Response below this fraction of the array's median counts as none.
pub const NO_RESPONSE_FRACTION: f64 = 0.25;
/// A cold level below this fraction of the array's median cold level is "low".
pub const LOW_LEVEL_FRACTION: f64 = 0.5;
/// Temporal variance below this fraction of the array's median is "constant".
pub const CONSTANT_FRACTION: f64 = 0.05;
/// Outlier threshold in robust σ for flicker and gain.
pub const ROBUST_K: f64 = 6.0;

/// Classifies every pixel. `plates` are all plates' statistics, sorted by temperature.
pub fn classify(plates: &[TemporalStats]) -> Vec<BadPixel> {
    let (cold, warm) = (&plates[0], &plates[plates.len() - 1]);
    let n = cold.mean.len();
    let resp: Vec<f64> = (0..n).map(|i| warm.mean[i] - cold.mean[i]).collect();
    let med_resp = median(&resp);
    let med_cold = median(&cold.mean);
    // Pooled variance, each plate normalised by its array median (noise in counts
    // depends on the plate temperature).
    let plate_med: Vec<f64> = plates.iter().map(|p| median(&p.var).max(1e-12)).collect();
    let pooled: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            plates
                .iter()
                .zip(&plate_med)
                .map(|(p, m)| p.var[i] / m)
                .sum::<f64>()
                / plates.len() as f64
        })
        .collect();
    let (med_pool, sd_pool) = median_and_robust_sigma(&pooled);
    let responsive: Vec<f64> = (0..n)
        .filter(|&i| resp[i] >= NO_RESPONSE_FRACTION * med_resp)
        .map(|i| med_resp / resp[i])
        .collect();
    let (med_gain, sd_gain) = median_and_robust_sigma(&responsive);
    (0..n)
        .into_par_iter()
        .map(|i| {
            // NaN-safe: a NaN response counts as none.
            let no_response = resp[i]
                .partial_cmp(&(NO_RESPONSE_FRACTION * med_resp))
                .is_none_or(|o| o.is_lt());
            if no_response {
                if cold.mean[i] < LOW_LEVEL_FRACTION * med_cold {
                    BadPixel::Dead
                } else if pooled[i] < CONSTANT_FRACTION * med_pool {
                    BadPixel::Stuck
                } else {
                    BadPixel::Dead
                }
            } else if pooled[i] > med_pool + ROBUST_K * sd_pool.max(1e-9 * med_pool) {
                BadPixel::Flickering
            } else if (med_resp / resp[i] - med_gain).abs() > ROBUST_K * sd_gain.max(1e-6) {
                BadPixel::OutOfFamily
            } else {
                BadPixel::Good
            }
        })
        .collect()
}
