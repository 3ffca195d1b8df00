//! NaN-aware Gaussian blur: `blur(v·m) / blur(m)` with m the finite-pixel mask.
//!
//! Written as two plain blurs until `GaussianBlur::process_masked` lands in the kernels;
//! only [`MaskedBlur::process`] changes when it does.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};
use crate::kernels::GaussianBlur;

/// Cells per rayon task for the element-wise passes (64 k cells ≈ 30 µs).
const CELLS_PER_TASK: usize = 1 << 16;

/// Below this blurred-mask weight the output is NaN (too little valid support).
pub const MIN_MASK_WEIGHT: f32 = 1e-3;

/// A NaN-aware Gaussian blur of fixed σ and size; owns its scratch.
#[derive(Debug, Clone)]
pub struct MaskedBlur {
    blur: GaussianBlur,
    vm: Image<f32>,
    m: Image<f32>,
    bm: Image<f32>,
}

impl MaskedBlur {
    /// For `width × height` images, σ in pixels.
    pub fn new(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        Ok(Self {
            blur: GaussianBlur::new(width, height, sigma)?,
            vm: Image::new(width, height, 0.0),
            m: Image::new(width, height, 0.0),
            bm: Image::new(width, height, 0.0),
        })
    }

    /// σ in pixels.
    pub fn sigma(&self) -> f32 {
        self.blur.sigma()
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.blur.scratch_bytes() + self.vm.bytes() + self.m.bytes() + self.bm.bytes()
    }

    /// Blurs the finite pixels of `src` into `dst`; a pixel whose neighbourhood holds too
    /// little valid weight is NaN. With `keep_holes`, pixels NaN in `src` stay NaN.
    pub fn process(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
        keep_holes: bool,
    ) -> Result<(), CoreError> {
        check_same_size("MaskedBlur src/dst", src, dst)?;
        check_same_size("MaskedBlur src/scratch", src, &self.vm)?;
        self.vm
            .as_mut_slice()
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.m.as_mut_slice().par_chunks_mut(CELLS_PER_TASK))
            .zip(src.as_slice().par_chunks(CELLS_PER_TASK))
            .for_each(|((vm, m), s)| {
                for ((vm, m), &s) in vm.iter_mut().zip(m.iter_mut()).zip(s) {
                    let ok = s.is_finite();
                    *vm = if ok { s } else { 0.0 };
                    *m = if ok { 1.0 } else { 0.0 };
                }
            });
        self.blur.process(&self.vm, dst)?;
        self.blur.process(&self.m, &mut self.bm)?;
        dst.as_mut_slice()
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.bm.as_slice().par_chunks(CELLS_PER_TASK))
            .zip(src.as_slice().par_chunks(CELLS_PER_TASK))
            .for_each(|((d, bm), s)| {
                for ((d, &bm), &s) in d.iter_mut().zip(bm).zip(s) {
                    *d = if bm < MIN_MASK_WEIGHT || (keep_holes && !s.is_finite()) {
                        f32::NAN
                    } else {
                        *d / bm
                    };
                }
            });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_holes_do_not_leak() {
        let mut src = Image::new(30, 20, 2.0f32);
        for y in 0..20 {
            for x in 0..10 {
                src.set(x, y, f32::NAN);
            }
        }
        let mut dst = Image::new(30, 20, 0.0);
        let mut mb = MaskedBlur::new(30, 20, 2.0).expect("test");
        mb.process(&src, &mut dst, true).expect("test");
        assert!(dst.get(5, 5).is_nan());
        assert!((dst.get(10, 5) - 2.0).abs() < 1e-5);
        mb.process(&src, &mut dst, false).expect("test");
        assert!((dst.get(9, 5) - 2.0).abs() < 1e-5);
    }
}
