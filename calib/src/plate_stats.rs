//! Per-pixel temporal statistics of a plate stack, and robust array statistics.

use irfront_core::Image;
use rayon::prelude::*;

use crate::error::CalibError;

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

/// [`temporal_stats`] from frames given one at a time: per pixel the running sums of
/// the frames' differences from the first frame (the shift) and of their squares, so
/// a plate's frames need not all be held at once (the bundle reader reads and adds one
/// frame after another; docs/memory.md). Same operations in the same order as
/// [`temporal_stats`]: the results are bit for bit equal.
#[derive(Debug, Clone)]
pub struct TemporalAccumulator {
    width: usize,
    height: usize,
    frames: usize,
    /// The first frame (the shift of the sums).
    shift: Vec<u16>,
    /// Σ (frame − shift), becoming the mean in [`Self::finish`].
    s1: Vec<f64>,
    /// Σ (frame − shift)², becoming the variance in [`Self::finish`].
    s2: Vec<f64>,
}

impl TemporalAccumulator {
    /// Empty sums for `width × height` frames (2 f64 and one u16 per pixel).
    pub fn new(width: usize, height: usize) -> Self {
        let n = width * height;
        Self {
            width,
            height,
            frames: 0,
            shift: vec![0; n],
            s1: vec![0.0; n],
            s2: vec![0.0; n],
        }
    }

    /// Frames added so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Adds one frame (the first one is also the shift); `what` names it in the error
    /// when its size is not the accumulator's.
    pub fn add(&mut self, frame: &Image<u16>, what: &str) -> Result<(), CalibError> {
        if frame.size() != (self.width, self.height) {
            return Err(CalibError::SizeMismatch {
                what: what.to_string(),
                expected_w: self.width,
                expected_h: self.height,
                got_w: frame.width(),
                got_h: frame.height(),
            });
        }
        if self.frames == 0 {
            self.shift.copy_from_slice(frame.as_slice());
        }
        self.frames += 1;
        self.s1
            .par_chunks_mut(CHUNK)
            .zip(self.s2.par_chunks_mut(CHUNK))
            .zip(frame.as_slice().par_chunks(CHUNK))
            .zip(self.shift.par_chunks(CHUNK))
            .for_each(|(((s1, s2), px), shift)| {
                for j in 0..s1.len() {
                    let d = px[j] as f64 - shift[j] as f64;
                    s1[j] += d;
                    s2[j] += d * d;
                }
            });
        Ok(())
    }

    /// The per-pixel mean and variance of the frames added (in place of the sums).
    pub fn finish(self) -> TemporalStats {
        let k = self.frames as f64;
        let (mut mean, mut var) = (self.s1, self.s2);
        mean.par_chunks_mut(CHUNK)
            .zip(var.par_chunks_mut(CHUNK))
            .zip(self.shift.par_chunks(CHUNK))
            .for_each(|((m, v), shift)| {
                for j in 0..m.len() {
                    let mu = m[j] / k;
                    let s2 = v[j];
                    m[j] = shift[j] as f64 + mu;
                    v[j] = if k > 1.0 {
                        ((s2 - k * mu * mu) / (k - 1.0)).max(0.0)
                    } else {
                        0.0
                    };
                }
            });
        TemporalStats { mean, var }
    }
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
    use irfront_testkit::rng::{Generator, XorShift64};

    /// The running sums give bit for bit the batch statistics on a noisy stack larger
    /// than one chunk, and a frame of another size is refused.
    #[test]
    fn accumulator_equals_batch_stats() {
        let (w, h) = (37, 61);
        let mut rng = XorShift64::new(0x9e37_79b9_7f4a_7c15);
        let frames: Vec<Image<u16>> = (0..7)
            .map(|_| {
                let data = (0..w * h)
                    .map(|i| (3000 + (i % 97) as u64 * 11 + (rng.next_u64() >> 54)) as u16)
                    .collect();
                Image::from_vec(w, h, data).unwrap()
            })
            .collect();
        let batch = temporal_stats(&frames);
        let mut acc = TemporalAccumulator::new(w, h);
        for f in &frames {
            acc.add(f, "frame").unwrap();
        }
        let run = acc.finish();
        assert!(
            batch
                .mean
                .iter()
                .zip(&run.mean)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert!(
            batch
                .var
                .iter()
                .zip(&run.var)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let mut acc = TemporalAccumulator::new(w, h);
        assert!(acc.add(&Image::new(w, h + 1, 0u16), "odd").is_err());
    }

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
        let mut acc = TemporalAccumulator::new(2, 1);
        for f in &frames {
            acc.add(f, "test frame").unwrap();
        }
        assert_eq!(acc.frames(), 3);
        let r = acc.finish();
        assert_eq!((r.mean, r.var), (s.mean.clone(), s.var.clone()));
        let (m, sd) = median_and_robust_sigma(&[1.0, 2.0, 3.0, 4.0, 100.0]);
        assert_eq!(m, 3.0);
        assert!((sd - 1.4826).abs() < 1e-12);
    }
}
