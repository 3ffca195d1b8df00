//! NaN-aware Gaussian blur: `blur(v·m) / blur(m)` with m the finite-pixel mask.
//!
//! A thin front-side wrapper of [`GaussianBlur::process_masked_by`], which is the one
//! implementation: for small σ (≤ [`DIRECT_MAX_SIGMA`], e.g. the front low-pass at
//! σ = 0.75–1.5 grid px) the one-pass exact-kernel normalised convolution of
//! [`crate::kernels::gaussian_fir::fir_masked`] (plain blur on rows whose vertical
//! window holds no hole, per-row flags [`row_holes`]; no scratch images), two recursive
//! blurs and a division above. [`MaskedBlur::process_filled`] takes an image whose
//! holes were already filled (the median's output) plus the image that says where the
//! holes are, so the detector needs no restore pass after the median. Tested against a
//! scalar 2-D reference (1e-5). One pass replaces four (mask split, H, V, divide);
//! its cost is in docs/bench.md ("Figures moved from source comments").

use crate::CoreError;
use crate::image::Image;
use crate::kernels::GaussianBlur;
use crate::kernels::gaussian::MASK_MIN_WEIGHT;
use crate::kernels::gaussian_fir::FIR_MAX_SIGMA;

pub use crate::kernels::gaussian_fir::row_holes;

/// Largest σ (px) for the direct one-pass path.
pub const DIRECT_MAX_SIGMA: f32 = FIR_MAX_SIGMA;

/// Below this blurred-mask weight the output is NaN (too little valid support).
pub const MIN_MASK_WEIGHT: f32 = MASK_MIN_WEIGHT;

/// A NaN-aware Gaussian blur of fixed σ and size; owns its scratch.
#[derive(Debug, Clone)]
pub struct MaskedBlur {
    blur: GaussianBlur,
}

impl MaskedBlur {
    /// For `width × height` images, σ in pixels. Holds no scratch image for σ ≤
    /// [`DIRECT_MAX_SIGMA`] (the one-pass path needs none; [`GaussianBlur::masked_only`]).
    pub fn new(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        Ok(Self {
            blur: GaussianBlur::masked_only(width, height, sigma)?,
        })
    }

    /// σ in pixels.
    pub fn sigma(&self) -> f32 {
        self.blur.sigma()
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.blur.scratch_bytes()
    }

    /// Blurs the finite pixels of `src` into `dst`; a pixel whose neighbourhood holds too
    /// little valid weight is NaN. With `keep_holes`, pixels NaN in `src` stay NaN.
    pub fn process(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
        keep_holes: bool,
    ) -> Result<(), CoreError> {
        self.blur.process_masked_by(src, src, None, keep_holes, dst)
    }

    /// [`Self::process`] with `keep_holes`, for an input whose holes were already filled
    /// with finite values: blurs `filled` where `mask` is finite, NaN where it is not.
    /// `holes[y]` must be `true` where row `y` of `mask` holds a non-finite pixel
    /// ([`row_holes`]); rows whose whole vertical window is hole-free take a plain
    /// blur without the mask. Saves the restore pass after a median and the mask
    /// split. Same results as `process`.
    pub fn process_filled(
        &mut self,
        filled: &Image<f32>,
        mask: &Image<f32>,
        holes: &[bool],
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        self.blur
            .process_masked_by(filled, mask, Some(holes), true, dst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct path against two reference blurs (edges replicated in both).
    #[test]
    fn direct_matches_two_blurs() {
        let (w, h) = (37, 23);
        let mut src = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                src.set(x, y, ((x * 7 + y * 13) % 11) as f32 * 0.1);
            }
        }
        src.set(5, 5, f32::NAN);
        src.set(0, 10, f32::NAN);
        let mut a = Image::new(w, h, 0.0);
        MaskedBlur::new(w, h, 0.75)
            .expect("test")
            .process(&src, &mut a, false)
            .expect("test");
        // Reference: blur(v·m)/blur(m) with the kernels' blur.
        let mut vm = src.clone();
        let mut m = src.clone();
        for (v, mm) in vm.as_mut_slice().iter_mut().zip(m.as_mut_slice()) {
            let ok = v.is_finite();
            *mm = if ok { 1.0 } else { 0.0 };
            if !ok {
                *v = 0.0;
            }
        }
        let mut g = GaussianBlur::new(w, h, 0.75).expect("test");
        let (mut bv, mut bm) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        g.process(&vm, &mut bv).expect("test");
        g.process(&m, &mut bm).expect("test");
        for i in 0..w * h {
            let r = bv.as_slice()[i] / bm.as_slice()[i];
            assert!(
                (a.as_slice()[i] - r).abs() < 2e-3,
                "{i}: {} vs {r}",
                a.as_slice()[i]
            );
        }
    }

    /// Scalar reference of the direct path: the 2-D normalised convolution with the
    /// same truncated kernel, coordinates clamped (edges replicated).
    fn reference(src: &Image<f32>, sigma: f32, keep_holes: bool) -> Image<f32> {
        let (w, h) = src.size();
        let r = (3.0 * sigma).ceil().max(1.0) as isize;
        let k: Vec<f64> = (-r..=r)
            .map(|d| (-0.5 * (d * d) as f64 / (sigma as f64 * sigma as f64)).exp())
            .collect();
        let ks: f64 = k.iter().sum();
        let mut out = Image::new(w, h, 0.0f32);
        for y in 0..h as isize {
            for x in 0..w as isize {
                let (mut sv, mut sm) = (0.0f64, 0.0f64);
                for j in -r..=r {
                    for i in -r..=r {
                        let xx = (x + i).clamp(0, w as isize - 1) as usize;
                        let yy = (y + j).clamp(0, h as isize - 1) as usize;
                        let v = src.get(xx, yy);
                        if v.is_finite() {
                            let kk = k[(i + r) as usize] * k[(j + r) as usize] / (ks * ks);
                            sv += kk * v as f64;
                            sm += kk;
                        }
                    }
                }
                let hole = !src.get(x as usize, y as usize).is_finite();
                out.set(
                    x as usize,
                    y as usize,
                    if sm < MIN_MASK_WEIGHT as f64 || (keep_holes && hole) {
                        f32::NAN
                    } else {
                        (sv / sm) as f32
                    },
                );
            }
        }
        out
    }

    /// The fused direct path (clean rows, rows near holes, block edges, image edges)
    /// against the scalar reference, through `process` and `process_filled`.
    #[test]
    fn direct_matches_scalar_reference() {
        for &(w, h, sigma) in &[
            (600usize, 40usize, 0.75f32),
            (300, 31, 1.6),
            (5, 9, 2.0),
            (270, 33, 3.0),
        ] {
            let mut src = Image::new(w, h, 0.0f32);
            for y in 0..h {
                for x in 0..w {
                    src.set(x, y, (((x * 7 + y * 13) % 11) as f32 * 0.1).sin());
                }
            }
            // Holes in a few rows only (rows far from them take the clean path).
            for &(x, y) in &[(3usize, 2usize), (0, 20), (257, 25), (599, 26), (1, 30)] {
                if x < w && y < h {
                    src.set(x, y, f32::NAN);
                }
            }
            for y in 0..h {
                if y % 13 == 5 {
                    src.set(w - 1, y, f32::NAN);
                }
            }
            let mut mb = MaskedBlur::new(w, h, sigma).expect("test");
            for keep in [true, false] {
                let mut a = Image::new(w, h, 0.0);
                mb.process(&src, &mut a, keep).expect("test");
                let want = reference(&src, sigma, keep);
                for (i, (x, y)) in a.as_slice().iter().zip(want.as_slice()).enumerate() {
                    assert_eq!(x.is_nan(), y.is_nan(), "{w}x{h} {i}");
                    if !x.is_nan() {
                        assert!((x - y).abs() < 1e-5, "{w}x{h} {i}: {x} vs {y}");
                    }
                }
            }
            // Holes filled with an arbitrary finite value: same output.
            let mut filled = src.clone();
            for v in filled.as_mut_slice() {
                if !v.is_finite() {
                    *v = 123.0;
                }
            }
            let mut holes = vec![false; h];
            row_holes(&src, &mut holes);
            let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            mb.process(&src, &mut a, true).expect("test");
            mb.process_filled(&filled, &src, &holes, &mut b)
                .expect("test");
            for (x, y) in a.as_slice().iter().zip(b.as_slice()) {
                assert!(x == y || (x.is_nan() && y.is_nan()), "{x} vs {y}");
            }
        }
    }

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
