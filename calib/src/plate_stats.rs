//! Per-pixel temporal statistics of a plate stack, and robust array statistics.

use irfront_core::Image;
use rayon::prelude::*;

/// Pixels per rayon task (the accumulators of a task live on its stack: 2 × 8 KiB).
const CHUNK: usize = 1024;

/// Per-pixel temporal mean and variance (unbiased) of a stack of frames.
#[derive(Debug, Clone)]
pub struct TemporalStats {
    /// Mean counts.
    pub mean: Vec<f64>,
    /// Variance, counts².
    pub var: Vec<f64>,
}

/// Temporal mean and variance of every pixel over `frames` (all the same size, ≥ 2).
pub fn temporal_stats(frames: &[Image<u16>]) -> TemporalStats {
    let n = frames.first().map_or(0, |f| f.as_slice().len());
    let k = frames.len() as f64;
    let mut mean = vec![0.0; n];
    let mut var = vec![0.0; n];
    mean.par_chunks_mut(CHUNK)
        .zip(var.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (m, v))| {
            let i0 = c * CHUNK;
            let len = m.len();
            // Shifted sums (shift = first frame) keep the variance free of cancellation.
            let shift = &frames[0].as_slice()[i0..i0 + len];
            let mut s1 = [0.0f64; CHUNK];
            let mut s2 = [0.0f64; CHUNK];
            for f in frames {
                let px = &f.as_slice()[i0..i0 + len];
                for j in 0..len {
                    let d = px[j] as f64 - shift[j] as f64;
                    s1[j] += d;
                    s2[j] += d * d;
                }
            }
            for j in 0..len {
                let mu = s1[j] / k;
                m[j] = shift[j] as f64 + mu;
                v[j] = if k > 1.0 {
                    ((s2[j] - k * mu * mu) / (k - 1.0)).max(0.0)
                } else {
                    0.0
                };
            }
        });
    TemporalStats { mean, var }
}

/// Median of `v` (copied; NaN-free input). 0 for an empty slice.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    let mid = s.len() / 2;
    let (_, m, _) = s.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

/// `(median, 1.4826 · median absolute deviation)`: a robust centre and σ.
pub fn median_and_robust_sigma(v: &[f64]) -> (f64, f64) {
    let m = median(v);
    let dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    (m, 1.4826 * median(&dev))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_a_small_stack() {
        let frames: Vec<Image<u16>> = [10u16, 12, 14]
            .iter()
            .map(|&v| Image::from_vec(2, 1, vec![v, 7]).unwrap())
            .collect();
        let s = temporal_stats(&frames);
        assert_eq!(s.mean, vec![12.0, 7.0]);
        assert_eq!(s.var, vec![4.0, 0.0]);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        let (m, sd) = median_and_robust_sigma(&[1.0, 2.0, 3.0, 4.0, 100.0]);
        assert_eq!(m, 3.0);
        assert!((sd - 1.4826).abs() < 1e-12);
    }
}
