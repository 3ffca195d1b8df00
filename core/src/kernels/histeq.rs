//! Histogram equalisation on floats, with full precision: the output is the empirical
//! CDF of the input (ties share their mid-rank), in [0, 1]. Non-finite pixels are
//! ignored and come out as NaN.
//!
//! Reference implementation by sorting into an owned scratch index.

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Float histogram equalisation for images of a fixed size; owns its scratch.
#[derive(Debug, Clone)]
pub struct HistEq {
    idx: Vec<u32>,
}

impl HistEq {
    /// For images of `width × height` pixels.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            idx: Vec::with_capacity(width * height),
        }
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.idx.capacity() * 4
    }

    /// Equalises `src` into `dst` (values in [0, 1]; NaN where `src` is not finite).
    pub fn process(&mut self, src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
        check_same_size("HistEq src/dst", src, dst)?;
        let s = src.as_slice();
        if self.idx.capacity() < s.len() {
            return Err(CoreError::SizeMismatch {
                what: "HistEq scratch",
                expected_w: self.idx.capacity(),
                expected_h: 1,
                got_w: s.len(),
                got_h: 1,
            });
        }
        self.idx.clear();
        self.idx
            .extend((0..s.len() as u32).filter(|&i| s[i as usize].is_finite()));
        self.idx
            .sort_unstable_by(|&a, &b| s[a as usize].total_cmp(&s[b as usize]));
        let d = dst.as_mut_slice();
        d.fill(f32::NAN);
        let n = self.idx.len();
        if n == 0 {
            return Ok(());
        }
        let scale = if n > 1 { 1.0 / (n - 1) as f64 } else { 0.0 };
        let mut i = 0;
        while i < n {
            let v = s[self.idx[i] as usize];
            let mut j = i;
            while j + 1 < n && s[self.idx[j + 1] as usize] == v {
                j += 1;
            }
            let rank = (0.5 * (i + j) as f64 * scale) as f32;
            for k in i..=j {
                d[self.idx[k] as usize] = rank;
            }
            i = j + 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotone_and_unit_range() {
        let src = Image::from_vec(4, 1, vec![10.0, -1.0, f32::NAN, 3.0]).unwrap();
        let mut dst = Image::new(4, 1, 0.0);
        HistEq::new(4, 1).process(&src, &mut dst).unwrap();
        assert_eq!(dst.get(1, 0), 0.0);
        assert_eq!(dst.get(3, 0), 0.5);
        assert_eq!(dst.get(0, 0), 1.0);
        assert!(dst.get(2, 0).is_nan());
    }
}
