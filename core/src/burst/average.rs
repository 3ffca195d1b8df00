//! NaN-aware running average of grid images.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::Image;

/// Cells per rayon task (64 k cells ≈ 30 µs: coarse enough to be overhead-free).
const CELLS_PER_TASK: usize = 1 << 16;

/// Running sum and count per cell; non-finite pixels do not count.
#[derive(Debug, Clone)]
pub struct BurstAverager {
    width: usize,
    height: usize,
    sum: Vec<f32>,
    count: Vec<u16>,
    frames: usize,
}

impl BurstAverager {
    /// For `width × height` images.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            sum: vec![0.0; width * height],
            count: vec![0; width * height],
            frames: 0,
        }
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.sum.capacity() * 4 + self.count.capacity() * 2
    }

    /// Frames added since the last reset.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Starts a new burst.
    pub fn reset(&mut self) {
        self.sum.fill(0.0);
        self.count.fill(0);
        self.frames = 0;
    }

    /// Adds one frame (up to 65 535 per burst).
    pub fn add(&mut self, img: &Image<f32>) -> Result<(), CoreError> {
        if img.size() != (self.width, self.height) {
            return Err(CoreError::SizeMismatch {
                what: "BurstAverager::add",
                expected_w: self.width,
                expected_h: self.height,
                got_w: img.width(),
                got_h: img.height(),
            });
        }
        self.sum
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.count.par_chunks_mut(CELLS_PER_TASK))
            .zip(img.as_slice().par_chunks(CELLS_PER_TASK))
            .for_each(|((s, c), v)| {
                for ((s, c), &v) in s.iter_mut().zip(c.iter_mut()).zip(v) {
                    if v.is_finite() {
                        *s += v;
                        *c = c.saturating_add(1);
                    }
                }
            });
        self.frames += 1;
        Ok(())
    }

    /// The average into `dst` (NaN where no frame had data).
    pub fn average(&self, dst: &mut Image<f32>) -> Result<(), CoreError> {
        if dst.size() != (self.width, self.height) {
            return Err(CoreError::SizeMismatch {
                what: "BurstAverager::average",
                expected_w: self.width,
                expected_h: self.height,
                got_w: dst.width(),
                got_h: dst.height(),
            });
        }
        dst.as_mut_slice()
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.sum.par_chunks(CELLS_PER_TASK))
            .zip(self.count.par_chunks(CELLS_PER_TASK))
            .for_each(|((d, s), c)| {
                for ((d, &s), &c) in d.iter_mut().zip(s).zip(c) {
                    *d = if c > 0 { s / c as f32 } else { f32::NAN };
                }
            });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_aware_mean() {
        let mut a = BurstAverager::new(2, 1);
        a.add(&Image::from_vec(2, 1, vec![1.0, f32::NAN]).expect("test"))
            .expect("test");
        a.add(&Image::from_vec(2, 1, vec![3.0, f32::NAN]).expect("test"))
            .expect("test");
        let mut d = Image::new(2, 1, 0.0);
        a.average(&mut d).expect("test");
        assert_eq!(d.get(0, 0), 2.0);
        assert!(d.get(1, 0).is_nan());
        assert_eq!(a.frames(), 2);
        a.reset();
        a.average(&mut d).expect("test");
        assert!(d.get(0, 0).is_nan());
    }
}
