//! Median / p90 of a set of wall-time samples.

use serde::Serialize;
use std::time::Duration;

/// Summary of the wall-time samples of one measured item, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    /// Median, ms.
    pub median_ms: f64,
    /// 90th percentile (nearest rank), ms.
    pub p90_ms: f64,
    /// Fastest sample, ms.
    pub min_ms: f64,
    /// Number of samples.
    pub n: usize,
}

impl Timing {
    /// Summarises `samples` (empty → all NaN, `n = 0`).
    pub fn from_durations(samples: &[Duration]) -> Self {
        let ms: Vec<f64> = samples.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        Self::from_ms(&ms)
    }

    /// Summarises samples given in milliseconds.
    pub fn from_ms(samples: &[f64]) -> Self {
        let mut v: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self {
                median_ms: f64::NAN,
                p90_ms: f64::NAN,
                min_ms: f64::NAN,
                n: 0,
            };
        }
        v.sort_by(f64::total_cmp);
        Self {
            median_ms: median_sorted(&v),
            p90_ms: v[nearest_rank(v.len(), 0.9)],
            min_ms: v[0],
            n: v.len(),
        }
    }
}

/// Median of sorted values (mean of the middle two for an even count); NaN if empty.
pub fn median_sorted(v: &[f64]) -> f64 {
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Median of unsorted finite values (NaNs dropped); NaN if none.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    median_sorted(&v)
}

/// Zero-based index of the nearest-rank `q` quantile of `n` sorted samples.
fn nearest_rank(n: usize, q: f64) -> usize {
    ((q * n as f64).ceil() as usize).clamp(1, n) - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_p90() {
        let t = Timing::from_ms(&[5.0, 1.0, 3.0, 2.0, 4.0, 6.0, 7.0, 8.0, 9.0, 10.0]);
        assert_eq!(t.median_ms, 5.5);
        assert_eq!(t.p90_ms, 9.0);
        assert_eq!(t.min_ms, 1.0);
        assert_eq!(t.n, 10);
        let one = Timing::from_durations(&[Duration::from_millis(2)]);
        assert_eq!((one.median_ms, one.p90_ms), (2.0, 2.0));
        assert_eq!(Timing::from_ms(&[]).n, 0);
        assert!(median(&[f64::NAN, 1.0, 3.0]) == 2.0);
    }
}
