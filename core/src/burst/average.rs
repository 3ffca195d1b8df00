//! NaN-aware running average of grid images.
//!
//! **Layout.** Per cell a running sum of the finite values (non-finite ones add 0) and
//! a count of the frames in which the cell was *not* finite (u16, written only where a
//! row holds a non-finite value). The average is `sum / (frames − missing)`, NaN where
//! no frame had data. Against a sum + valid-count layout this halves the per-frame
//! count traffic to nothing on fully valid rows (most of the grid), and the first frame
//! of a burst *assigns* instead of adding, so [`BurstAverager::reset`] does not touch
//! the buffers at all.
//!
//! **Fusion.** [`BurstAverager::frame_rows`] hands out per-row-block accumulators
//! ([`RowAcc`]) so a producer can add each grid row while it is still in L1: the
//! Lanczos remap does (`Lanczos::remap_accumulate`), which takes the accumulation off
//! the memory bus' critical path (the grid image is not read back, the sum row is
//! touched next to the compute-bound remap). [`BurstAverager::add`] is the same per-row
//! code over a finished image.
//!
//! Measured (1649×813, release, shared 2-core box; minimum of 20 calls): see
//! `docs/pipeline.md` § Burst products.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::Image;

/// Rows per rayon task of [`BurstAverager::add`] and [`BurstAverager::average`].
const ROWS_PER_TASK: usize = 16;

/// Running sum and missing-frame count per cell.
#[derive(Debug, Clone)]
pub struct BurstAverager {
    width: usize,
    height: usize,
    sum: Vec<f32>,
    missing: Vec<u16>,
    frames: usize,
}

/// The accumulator of a block of consecutive rows for one frame (see
/// [`BurstAverager::frame_rows`]).
#[derive(Debug)]
pub struct RowAcc<'a> {
    width: usize,
    sum: &'a mut [f32],
    missing: &'a mut [u16],
    first: bool,
}

impl RowAcc<'_> {
    /// Adds `values` as row `r` of this block (0-based within the block).
    #[inline]
    pub fn add_row(&mut self, r: usize, values: &[f32]) {
        let w = self.width;
        let s = &mut self.sum[r * w..(r + 1) * w];
        let m = &mut self.missing[r * w..(r + 1) * w];
        add_row(s, m, &values[..w], self.first);
    }

    /// Rows in this block.
    pub fn rows(&self) -> usize {
        self.sum.len() / self.width.max(1)
    }
}

/// Cells per group of the row loop: four SSE2 / NEON registers.
const GROUP: usize = 16;

/// One row, in groups of [`GROUP`] cells: the sums branch-free (vectorised), and the
/// missing counts only in groups that hold a non-finite value (none on most rows).
#[inline]
fn add_row(s: &mut [f32], m: &mut [u16], v: &[f32], first: bool) {
    let n = s.len().min(m.len()).min(v.len());
    let (s, m, v) = (&mut s[..n], &mut m[..n], &v[..n]);
    let body = n - n % GROUP;
    let group = |s: &mut [f32], m: &mut [u16], v: &[f32]| {
        let mut bad = 0u32;
        for (s, &v) in s.iter_mut().zip(v) {
            let f = v.is_finite();
            bad |= u32::from(!f);
            let x = if f { v } else { 0.0 };
            *s = if first { x } else { *s + x };
        }
        if first {
            for (m, &v) in m.iter_mut().zip(v) {
                *m = u16::from(!v.is_finite());
            }
        } else if bad != 0 {
            for (m, &v) in m.iter_mut().zip(v) {
                *m += u16::from(!v.is_finite());
            }
        }
    };
    for ((s, m), v) in s[..body]
        .chunks_exact_mut(GROUP)
        .zip(m[..body].chunks_exact_mut(GROUP))
        .zip(v[..body].chunks_exact(GROUP))
    {
        group(s, m, v);
    }
    group(&mut s[body..], &mut m[body..], &v[body..]);
}

impl BurstAverager {
    /// The most frames one burst can hold; later frames are ignored (not added).
    pub const MAX_FRAMES: usize = u16::MAX as usize;

    /// For `width × height` images.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            sum: vec![0.0; width * height],
            missing: vec![0; width * height],
            frames: 0,
        }
    }

    /// Image size (width, height).
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.sum.capacity() * 4 + self.missing.capacity() * 2
    }

    /// Frames added since the last reset.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Starts a new burst (O(1): the next frame overwrites the sums).
    pub fn reset(&mut self) {
        self.frames = 0;
    }

    /// Per-block accumulators for one new frame, `rows_per_block` rows each (the last
    /// may be shorter), in row order; the frame counts as added. Every block must be
    /// given all its rows ([`RowAcc::add_row`]) before the next frame or
    /// [`Self::average`]. `None` (nothing to do) once [`Self::MAX_FRAMES`] are in.
    pub fn frame_rows(
        &mut self,
        rows_per_block: usize,
    ) -> Option<impl IndexedParallelIterator<Item = RowAcc<'_>>> {
        if self.frames >= Self::MAX_FRAMES {
            return None;
        }
        let first = self.frames == 0;
        self.frames += 1;
        let (w, n) = (self.width, self.width * rows_per_block.max(1));
        Some(
            self.sum
                .par_chunks_mut(n.max(1))
                .zip(self.missing.par_chunks_mut(n.max(1)))
                .map(move |(sum, missing)| RowAcc {
                    width: w,
                    sum,
                    missing,
                    first,
                }),
        )
    }

    /// Adds one frame (NaN = no data).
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
        let w = self.width;
        if let Some(blocks) = self.frame_rows(ROWS_PER_TASK) {
            blocks
                .zip(img.as_slice().par_chunks(w * ROWS_PER_TASK))
                .for_each(|(mut acc, v)| {
                    for (r, row) in v.chunks(w).enumerate() {
                        acc.add_row(r, row);
                    }
                });
        }
        Ok(())
    }

    /// The average of cell `k` (row-major), NaN without data.
    #[inline]
    fn mean_of(&self, k: usize) -> f32 {
        mean(self.sum[k], self.missing[k], self.frames)
    }

    /// The average at column `j`, row `i` (NaN where no frame had data).
    pub fn mean_at(&self, j: usize, i: usize) -> f32 {
        if self.frames == 0 {
            return f32::NAN;
        }
        self.mean_of(i * self.width + j)
    }

    /// Row `i` of the average into `out` (`width` cells).
    #[inline]
    pub fn average_row(&self, i: usize, out: &mut [f32]) {
        let w = self.width;
        if self.frames == 0 {
            out[..w].fill(f32::NAN);
            return;
        }
        let (s, m) = (&self.sum[i * w..][..w], &self.missing[i * w..][..w]);
        let f = self.frames;
        for ((o, &s), &m) in out[..w].iter_mut().zip(s).zip(m) {
            *o = mean(s, m, f);
        }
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
        let w = self.width;
        dst.as_mut_slice()
            .par_chunks_mut(w * ROWS_PER_TASK)
            .enumerate()
            .for_each(|(b, d)| {
                for (r, row) in d.chunks_mut(w).enumerate() {
                    self.average_row(b * ROWS_PER_TASK + r, row);
                }
            });
        Ok(())
    }
}

/// `sum / (frames − missing)`, NaN when that is 0.
#[inline(always)]
fn mean(s: f32, missing: u16, frames: usize) -> f32 {
    let n = frames as f32 - missing as f32;
    if n > 0.0 { s / n } else { f32::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_testkit::rng::{Generator, Lcg};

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
        // After a reset the first frame overwrites stale sums and counts.
        a.add(&Image::from_vec(2, 1, vec![f32::INFINITY, 5.0]).expect("test"))
            .expect("test");
        a.average(&mut d).expect("test");
        assert!(d.get(0, 0).is_nan());
        assert_eq!(d.get(1, 0), 5.0);
    }

    /// Against a scalar f64 reference on random images with NaN patches (whole rows
    /// valid, rows with holes, cells never valid), over two bursts, through both `add`
    /// and the block accumulators.
    #[test]
    fn matches_scalar_reference() {
        let (w, h) = (37, 23);
        let mut rng = Lcg::new(12345);
        let mut next = move || rng.uniform_f32();
        let mut a = BurstAverager::new(w, h);
        for burst in 0..2 {
            a.reset();
            let frames: Vec<Image<f32>> = (0..7)
                .map(|f| {
                    let mut im = Image::new(w, h, 0.0f32);
                    for i in 0..h {
                        for j in 0..w {
                            let r = next();
                            let v = if j == 3
                                || (i % 5 == 1 && r < 0.3)
                                || (f + burst) % 3 == 0 && i == 7
                            {
                                f32::NAN
                            } else {
                                r * 10.0 - 5.0
                            };
                            im.set(j, i, v);
                        }
                    }
                    im
                })
                .collect();
            for (f, im) in frames.iter().enumerate() {
                if f % 2 == 0 {
                    a.add(im).expect("test");
                } else if let Some(blocks) = a.frame_rows(5) {
                    blocks.enumerate().for_each(|(b, mut acc)| {
                        for r in 0..acc.rows() {
                            acc.add_row(r, im.row(b * 5 + r));
                        }
                    });
                }
            }
            let mut d = Image::new(w, h, 0.0f32);
            a.average(&mut d).expect("test");
            for i in 0..h {
                for j in 0..w {
                    let (mut s, mut n) = (0.0f64, 0);
                    for im in &frames {
                        let v = im.get(j, i);
                        if v.is_finite() {
                            s += v as f64;
                            n += 1;
                        }
                    }
                    let got = d.get(j, i);
                    assert_eq!(got.to_bits(), a.mean_at(j, i).to_bits());
                    if n == 0 {
                        assert!(got.is_nan(), "({j}, {i})");
                    } else {
                        assert!((got as f64 - s / n as f64).abs() < 1e-5, "({j}, {i})");
                    }
                }
            }
        }
    }
}
