//! An iterated box blur: three running-sum box passes approximate a Gaussian of large σ
//! at a cost independent of σ. The fiducial high-pass subtracts a blur whose σ is
//! twice the fiducial size (≈ 80–100 px); the exact Gaussian kernel in
//! `kernels::GaussianBlur` costs O(σ) per pixel there (600 taps), this costs O(1).
//! (Kept here rather than in `kernels/` because only the fiducial high-pass needs it.)

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Number of box passes; three give a kernel within a few per cent of a Gaussian.
const PASSES: usize = 3;

/// A σ-independent approximate Gaussian blur for images of a fixed size.
#[derive(Debug, Clone)]
pub struct BoxBlur3 {
    radius: usize,
    tmp: Image<f32>,
    colsum: Vec<f64>,
}

impl BoxBlur3 {
    /// A blur approximating a Gaussian of standard deviation `sigma` px, with its own
    /// intermediate image.
    pub fn new(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        let mut b = Self::without_scratch(width, height, sigma)?;
        b.tmp = Image::new(width, height, 0.0);
        Ok(b)
    }

    /// [`Self::new`] without the intermediate image: for a caller that lends a dead
    /// plane of its own to [`Self::process_using`] ([`Self::process`] then returns
    /// [`CoreError::SizeMismatch`]).
    pub fn without_scratch(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "sigma",
                value: sigma as f64,
                reason: "must be positive",
            });
        }
        // Var of one box of width 2r+1 is ((2r+1)^2 - 1)/12 = r(r+1)/3.
        let target = (sigma as f64).powi(2) / PASSES as f64;
        let r = ((-1.0 + (1.0 + 12.0 * target).sqrt()) / 2.0)
            .round()
            .max(1.0) as usize;
        Ok(Self {
            radius: r,
            tmp: Image::new(0, 0, 0.0),
            colsum: vec![0.0; width * height.div_ceil(BAND_ROWS).max(1)],
        })
    }

    /// Radius of each box pass, px.
    pub fn radius(&self) -> usize {
        self.radius
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.tmp.bytes() + self.colsum.capacity() * 8
    }

    /// Blurs `src` into `dst` (edge pixels replicated).
    pub fn process(&mut self, src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
        check_same_size("BoxBlur3 src/dst", src, dst)?;
        check_same_size("BoxBlur3 src/scratch", src, &self.tmp)?;
        passes(src, &mut self.tmp, dst, &mut self.colsum, self.radius);
        Ok(())
    }

    /// [`Self::process`] through `tmp`, a plane of the image's size that the caller
    /// lends (overwritten).
    pub fn process_using(
        &mut self,
        src: &Image<f32>,
        tmp: &mut Image<f32>,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        check_same_size("BoxBlur3 src/dst", src, dst)?;
        check_same_size("BoxBlur3 src/tmp", src, tmp)?;
        if self.colsum.len() < src.width() * src.height().div_ceil(BAND_ROWS).max(1) {
            return Err(CoreError::SizeMismatch {
                what: "BoxBlur3 column sums",
                expected_w: self.colsum.len(),
                expected_h: 1,
                got_w: src.width() * src.height().div_ceil(BAND_ROWS).max(1),
                got_h: 1,
            });
        }
        passes(src, tmp, dst, &mut self.colsum, self.radius);
        Ok(())
    }
}

/// The [`PASSES`] box passes from `src` into `dst` through `tmp`.
fn passes(
    src: &Image<f32>,
    tmp: &mut Image<f32>,
    dst: &mut Image<f32>,
    colsum: &mut [f64],
    r: usize,
) {
    for pass in 0..PASSES {
        if pass == 0 {
            horizontal(src, tmp, r);
        } else {
            horizontal(dst, tmp, r);
        }
        vertical(tmp, dst, colsum, r);
    }
}

/// Rows per rayon task of the horizontal pass.
const ROWS_PER_TASK: usize = 8;
/// Rows per band of the vertical pass. Each band starts its own running column sums
/// (2r+1 rows summed), so bands run in parallel; the banding is fixed, not per thread,
/// so the output does not depend on the thread count.
const BAND_ROWS: usize = 256;

/// Running-sum box along each row; rows in parallel.
fn horizontal(src: &Image<f32>, dst: &mut Image<f32>, r: usize) {
    let (w, _) = src.size();
    let inv = 1.0 / (2 * r + 1) as f64;
    let last = w as isize - 1;
    let at = |x: isize| x.clamp(0, last) as usize;
    dst.as_mut_slice()
        .par_chunks_mut(w * ROWS_PER_TASK)
        .zip(src.as_slice().par_chunks(w * ROWS_PER_TASK))
        .for_each(|(dc, sc)| {
            for (d, s) in dc.chunks_mut(w).zip(sc.chunks(w)) {
                let mut acc: f64 = (-(r as isize)..=r as isize).map(|k| s[at(k)] as f64).sum();
                for (x, o) in d.iter_mut().enumerate() {
                    *o = (acc * inv) as f32;
                    let x = x as isize;
                    acc += s[at(x + r as isize + 1)] as f64 - s[at(x - r as isize)] as f64;
                }
            }
        });
}

/// Running-sum box down the columns, bands of [`BAND_ROWS`] rows in parallel, each
/// with its own row of `colsum` (`width × bands`).
fn vertical(src: &Image<f32>, dst: &mut Image<f32>, colsum: &mut [f64], r: usize) {
    let (w, h) = src.size();
    let inv = 1.0 / (2 * r + 1) as f64;
    let last = h as isize - 1;
    let at = |y: isize| y.clamp(0, last) as usize;
    dst.as_mut_slice()
        .par_chunks_mut(w * BAND_ROWS)
        .zip(colsum.par_chunks_mut(w))
        .enumerate()
        .for_each(|(b, (band, cs))| {
            let y0 = (b * BAND_ROWS) as isize;
            cs.fill(0.0);
            for k in -(r as isize)..=r as isize {
                for (c, &v) in cs.iter_mut().zip(src.row(at(y0 + k))) {
                    *c += v as f64;
                }
            }
            for (i, drow) in band.chunks_mut(w).enumerate() {
                for (o, &c) in drow.iter_mut().zip(cs.iter()) {
                    *o = (c * inv) as f32;
                }
                let y = y0 + i as isize;
                let add = src.row(at(y + r as isize + 1));
                let sub = src.row(at(y - r as isize));
                for ((c, &a), &s) in cs.iter_mut().zip(add).zip(sub) {
                    *c += a as f64 - s as f64;
                }
            }
        });
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn parallel_equals_serial_across_bands() {
        let (w, h) = (90, 600); // three vertical bands
        let mut src = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                src.set(x, y, ((x * 7 + y * 13) % 17) as f32 + 0.01 * y as f32);
            }
        }
        let mut b = BoxBlur3::new(w, h, 20.0).unwrap();
        let mut a = Image::new(w, h, 0.0f32);
        b.process(&src, &mut a).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let mut c = Image::new(w, h, 0.0f32);
        pool.install(|| b.process(&src, &mut c)).unwrap();
        assert_eq!(a, c);
        // A constant survives the band seams.
        let k = Image::new(w, h, 4.5f32);
        b.process(&k, &mut a).unwrap();
        assert!(a.as_slice().iter().all(|v| (v - 4.5).abs() < 1e-5));
    }

    #[test]
    fn preserves_constant_and_ramp() {
        let (w, h) = (50, 40);
        let mut src = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                src.set(x, y, 2.0 + 0.1 * x as f32 - 0.05 * y as f32);
            }
        }
        let mut dst = Image::new(w, h, 0.0f32);
        let mut b = BoxBlur3::new(w, h, 3.0).unwrap();
        b.process(&src, &mut dst).unwrap();
        // Away from the replicated border a linear ramp is preserved exactly.
        for y in 10..30 {
            for x in 10..40 {
                assert!((dst.get(x, y) - src.get(x, y)).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn variance_matches_sigma() {
        let (w, h) = (201, 1);
        let mut src = Image::new(w, h, 0.0f32);
        src.set(100, 0, 1.0);
        let mut dst = Image::new(w, h, 0.0f32);
        BoxBlur3::new(w, h, 12.0)
            .unwrap()
            .process(&src, &mut dst)
            .unwrap();
        let (mut s0, mut s2) = (0.0f64, 0.0f64);
        for x in 0..w {
            let v = dst.get(x, 0) as f64;
            s0 += v;
            s2 += v * (x as f64 - 100.0).powi(2);
        }
        assert!((s0 - 1.0).abs() < 1e-4);
        let sigma = (s2 / s0).sqrt();
        assert!((sigma - 12.0).abs() < 0.5, "sigma {sigma}");
    }
}
