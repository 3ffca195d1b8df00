//! Gaussian low-pass.
//!
//! Reference implementation: exact separable convolution truncated at 3σ, edge pixels
//! replicated. (To be replaced by a fast path whose cost does not grow with σ; this
//! stays as the scalar reference the fast path is tested against.)

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// A Gaussian blur of fixed σ on images of a fixed size; owns its scratch.
#[derive(Debug, Clone)]
pub struct GaussianBlur {
    sigma: f32,
    kernel: Vec<f32>,
    tmp: Image<f32>,
}

impl GaussianBlur {
    /// A blur of standard deviation `sigma` (pixels) for `width × height` images.
    pub fn new(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "sigma",
                value: sigma as f64,
                reason: "must be positive",
            });
        }
        let r = (3.0 * sigma).ceil() as usize;
        let mut kernel: Vec<f32> = (0..=2 * r)
            .map(|i| {
                let d = i as f32 - r as f32;
                (-0.5 * d * d / (sigma * sigma)).exp()
            })
            .collect();
        let s: f32 = kernel.iter().sum();
        kernel.iter_mut().for_each(|k| *k /= s);
        Ok(Self {
            sigma,
            kernel,
            tmp: Image::new(width, height, 0.0),
        })
    }

    /// σ in pixels.
    pub fn sigma(&self) -> f32 {
        self.sigma
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.tmp.bytes() + self.kernel.capacity() * 4
    }

    /// Blurs `src` into `dst`.
    pub fn process(&mut self, src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
        check_same_size("GaussianBlur src/dst", src, dst)?;
        check_same_size("GaussianBlur src/scratch", src, &self.tmp)?;
        let (w, h) = src.size();
        let r = (self.kernel.len() / 2) as isize;
        for y in 0..h {
            let row = src.row(y);
            let out = self.tmp.row_mut(y);
            for (x, o) in out.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (k, &kv) in self.kernel.iter().enumerate() {
                    let xx = (x as isize + k as isize - r).clamp(0, w as isize - 1) as usize;
                    acc += kv * row[xx];
                }
                *o = acc;
            }
        }
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for (k, &kv) in self.kernel.iter().enumerate() {
                    let yy = (y as isize + k as isize - r).clamp(0, h as isize - 1) as usize;
                    acc += kv * self.tmp.get(x, yy);
                }
                dst.set(x, y, acc);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_is_preserved() {
        let src = Image::new(40, 30, 3.0f32);
        let mut dst = Image::new(40, 30, 0.0f32);
        GaussianBlur::new(40, 30, 4.0)
            .unwrap()
            .process(&src, &mut dst)
            .unwrap();
        assert!(dst.as_slice().iter().all(|v| (v - 3.0).abs() < 1e-5));
    }
}
