//! Gaussian low-pass whose cost does not grow with σ.
//!
//! [`GaussianBlur::process`] runs the recursive filter of [`super::recursive`] (a
//! vertical pass over column blocks, a horizontal pass over row groups, both rayon),
//! edge pixels replicated. [`GaussianBlur::process_reference`] is the exact 3σ-truncated separable
//! convolution it is tested against.
//!
//! Accuracy against the exact kernel (test `fast_matches_exact_kernel`, a field with a
//! step of 40 % of the range, waves, white noise and an impulse), max abs error relative
//! to the input range, measured: σ 1: 3.1 %, σ 2: 1.5 %, σ 4: 1.0 %, σ 8: 0.7 %,
//! σ 24: 0.4 %, σ 64: 1.3 %. The error sits at the step (the recursive step response is
//! slightly steeper than erf); on smooth fields it is far smaller. For σ ≥ 24 part of
//! the gap is the reference's own 3σ truncation. A constant is reproduced to 1e-5.
//!
//! [`GaussianBlur::process_masked`] is the normalised convolution
//! `blur(v·m) / blur(m)` with `m = 0` at non-finite pixels, for images with NaN outside
//! the sensor or the model ([`GaussianBlur::process_masked_by`]: the mask from another
//! image, optionally keeping valid output at the holes). For σ ≤ [`FIR_MAX_SIGMA`] it is
//! the one-pass [`fir_masked`] (exact kernel; plain blur on rows far from holes), above
//! it two recursive blurs and a division.

use rayon::prelude::*;

use super::gaussian_fir::{FIR_MAX_SIGMA, fir_horizontal, fir_masked, fir_vertical, row_holes};
use super::gaussian_reference::{gaussian_kernel, gaussian_reference};
use super::recursive::RecursiveGaussian;
use crate::CoreError;
use crate::image::Image;

/// Below this normalised-convolution weight the masked blur gives NaN: the pixel has
/// (almost) no valid neighbours within ~3σ.
pub const MASK_MIN_WEIGHT: f32 = 1e-3;

/// Rows per rayon task in the element-wise passes (4096 pixels at 1024 wide; smaller
/// chunks measured no faster and cost more scheduling).
const ROWS_PER_TASK: usize = 4;

/// A Gaussian blur of fixed σ on images of a fixed size; owns its scratch.
#[derive(Debug, Clone)]
pub struct GaussianBlur {
    sigma: f32,
    width: usize,
    height: usize,
    rec: RecursiveGaussian,
    kernel: Vec<f32>,
    /// Intermediate in column blocks (see `RecursiveGaussian::vertical_to_blocks`); the
    /// reference uses it as a plain `width × height` image.
    tmp: Image<f32>,
    /// Mask weights for the masked variant (large σ).
    mask: Image<f32>,
    /// Per row, whether the mask holds a hole (masked variant, small σ).
    holes: Vec<bool>,
}

impl GaussianBlur {
    /// A blur of standard deviation `sigma` (pixels) for `width × height` images, with
    /// its own scratch: the intermediate image, and for σ > [`FIR_MAX_SIGMA`] the
    /// masked variant's weights (the small-σ masked path needs none).
    pub fn new(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        let mut g = Self::without_scratch(width, height, sigma)?;
        g.tmp = Image::new(width, height, 0.0);
        if sigma > FIR_MAX_SIGMA {
            g.mask = Image::new(width, height, 0.0);
        }
        Ok(g)
    }

    /// A blur for the masked variants only ([`Self::process_masked`],
    /// [`Self::process_masked_by`]): for σ ≤ [`FIR_MAX_SIGMA`] they run the one-pass
    /// [`fir_masked`] and need no scratch image, so none is allocated (two planes
    /// fewer; docs/memory.md); above it, as [`Self::new`]. The plain blurs of such a
    /// blur at small σ return [`CoreError::SizeMismatch`] (no scratch).
    pub fn masked_only(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        if sigma > FIR_MAX_SIGMA {
            Self::new(width, height, sigma)
        } else {
            Self::without_scratch(width, height, sigma)
        }
    }

    /// A blur without scratch images, for callers that lend a dead plane of their own
    /// ([`Self::process_using`]); the methods that need the blur's own scratch return
    /// [`CoreError::SizeMismatch`], except the small-σ masked path.
    pub fn without_scratch(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "sigma",
                value: sigma as f64,
                reason: "must be positive",
            });
        }
        Ok(Self {
            sigma,
            width,
            height,
            rec: RecursiveGaussian::new(sigma as f64),
            kernel: gaussian_kernel(sigma),
            tmp: Image::new(0, 0, 0.0),
            mask: Image::new(0, 0, 0.0),
            holes: vec![false; height],
        })
    }

    /// σ in pixels.
    pub fn sigma(&self) -> f32 {
        self.sigma
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.tmp.bytes() + self.mask.bytes() + self.kernel.capacity() * 4 + self.holes.capacity()
    }

    fn check(&self, what: &'static str, im: &Image<f32>) -> Result<(), CoreError> {
        check_size(what, (self.width, self.height), im)
    }

    /// Whether this blur's own scratch (`tmp`, and `mask` with `with_mask`) is there.
    fn check_scratch(&self, with_mask: bool) -> Result<(), CoreError> {
        self.check("GaussianBlur scratch", &self.tmp)?;
        if with_mask {
            self.check("GaussianBlur mask scratch", &self.mask)?;
        }
        Ok(())
    }

    /// The two passes from `src` into `dst` (they may not alias): direct FIR for small
    /// σ, the recursive filter otherwise.
    fn run(&mut self, src: &[f32], dst: &mut [f32]) {
        run_through(
            self.sigma,
            &self.rec,
            &self.kernel,
            (self.width, self.height),
            src,
            self.tmp.as_mut_slice(),
            dst,
        );
    }
}

/// `width × height` images only.
fn check_size(
    what: &'static str,
    (w, h): (usize, usize),
    im: &Image<f32>,
) -> Result<(), CoreError> {
    if im.size() != (w, h) {
        return Err(CoreError::SizeMismatch {
            what,
            expected_w: w,
            expected_h: h,
            got_w: im.width(),
            got_h: im.height(),
        });
    }
    Ok(())
}

/// The two passes from `src` into `dst` through `tmp` (none may alias).
fn run_through(
    sigma: f32,
    rec: &RecursiveGaussian,
    kernel: &[f32],
    (w, h): (usize, usize),
    src: &[f32],
    tmp: &mut [f32],
    dst: &mut [f32],
) {
    if sigma <= FIR_MAX_SIGMA {
        fir_horizontal(src, w, kernel, tmp);
        fir_vertical(tmp, w, h, kernel, dst);
    } else {
        rec.vertical_to_blocks(src, w, h, tmp);
        rec.horizontal_from_blocks(tmp, w, h, dst);
    }
}

/// Blurs `buf` in place through `tmp`: the first pass reads all of `buf` before the
/// second writes it.
fn run_in_place(
    sigma: f32,
    rec: &RecursiveGaussian,
    kernel: &[f32],
    w: usize,
    h: usize,
    tmp: &mut [f32],
    buf: &mut [f32],
) {
    if sigma <= FIR_MAX_SIGMA {
        fir_horizontal(buf, w, kernel, tmp);
        fir_vertical(tmp, w, h, kernel, buf);
    } else {
        rec.vertical_to_blocks(buf, w, h, tmp);
        rec.horizontal_from_blocks(tmp, w, h, buf);
    }
}

impl GaussianBlur {
    /// Blurs `src` into `dst` (direct FIR for σ ≤ 3, recursive above).
    pub fn process(&mut self, src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
        self.check("GaussianBlur src", src)?;
        self.check("GaussianBlur dst", dst)?;
        self.check_scratch(false)?;
        self.run(src.as_slice(), dst.as_mut_slice());
        Ok(())
    }

    /// [`Self::process`] through `tmp`, a `width × height` plane the caller lends (its
    /// content is overwritten; e.g. a plane of the caller's that is dead at this
    /// step), so a blur made [`Self::without_scratch`] holds no image of its own.
    pub fn process_using(
        &self,
        src: &Image<f32>,
        tmp: &mut Image<f32>,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        self.check("GaussianBlur src", src)?;
        self.check("GaussianBlur tmp", tmp)?;
        self.check("GaussianBlur dst", dst)?;
        run_through(
            self.sigma,
            &self.rec,
            &self.kernel,
            (self.width, self.height),
            src.as_slice(),
            tmp.as_mut_slice(),
            dst.as_mut_slice(),
        );
        Ok(())
    }

    /// Blurs `src` into `dst`, then runs `finish(y0, dst_rows, aux_rows)` on each group
    /// of rows as soon as it is final (still in cache), combining the results with
    /// `reduce`. Fuses a per-pixel pass that reads the blur (e.g. a division by it) into
    /// the blur's last pass instead of streaming the whole image again. Row groups are
    /// [`super::recursive::ROWS`] rows (the last may be shorter).
    pub fn process_then<R, F, I, Red>(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
        aux: &mut Image<f32>,
        finish: F,
        identity: I,
        reduce: Red,
    ) -> Result<R, CoreError>
    where
        R: Send,
        F: Fn(usize, &[f32], &mut [f32]) -> R + Sync + Send,
        I: Fn() -> R + Sync + Send,
        Red: Fn(R, R) -> R + Sync + Send,
    {
        self.check("GaussianBlur::process_then src", src)?;
        self.check("GaussianBlur::process_then dst", dst)?;
        self.check("GaussianBlur::process_then aux", aux)?;
        self.check_scratch(false)?;
        let (w, h) = (self.width, self.height);
        if self.sigma <= FIR_MAX_SIGMA {
            self.run(src.as_slice(), dst.as_mut_slice());
            let chunk = (w * super::recursive::ROWS).max(1);
            return Ok(dst
                .as_mut_slice()
                .par_chunks_mut(chunk)
                .zip(aux.as_mut_slice().par_chunks_mut(chunk))
                .enumerate()
                .map(|(g, (d, a))| finish(g * super::recursive::ROWS, d, a))
                .reduce(identity, reduce));
        }
        let tmp = self.tmp.as_mut_slice();
        self.rec.vertical_to_blocks(src.as_slice(), w, h, tmp);
        Ok(self.rec.horizontal_from_blocks_then(
            tmp,
            w,
            h,
            dst.as_mut_slice(),
            aux.as_mut_slice(),
            finish,
            identity,
            reduce,
        ))
    }

    /// Blurs `buf` in place (the first pass reads all of it before the second writes).
    pub fn process_in_place(&mut self, buf: &mut Image<f32>) -> Result<(), CoreError> {
        self.check("GaussianBlur buf", buf)?;
        self.check_scratch(false)?;
        let (w, h) = (self.width, self.height);
        run_in_place(
            self.sigma,
            &self.rec,
            &self.kernel,
            w,
            h,
            self.tmp.as_mut_slice(),
            buf.as_mut_slice(),
        );
        Ok(())
    }

    /// Blurs `src` into `dst` with the exact 3σ-truncated kernel (scalar reference).
    pub fn process_reference(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        self.check_scratch(false)?;
        gaussian_reference(src, dst, &mut self.tmp, &self.kernel)
    }

    /// Normalised blur ignoring non-finite pixels: `blur(v·m) / blur(m)`, `m` = 1 where
    /// `src` is finite. NaN where `src` is not finite or the weight is below
    /// [`MASK_MIN_WEIGHT`].
    pub fn process_masked(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        self.process_masked_by(src, src, None, true, dst)
    }

    /// Normalised blur of `src` over the pixels where `mask` is finite:
    /// `blur(v·m) / blur(m)`, `m` = finiteness of `mask`, `v` = `src` (read only where
    /// `m`, so holes may hold any value, e.g. already filled). NaN where the weight is
    /// below [`MASK_MIN_WEIGHT`] and, with `keep_holes`, where `mask` is not finite.
    /// `holes`, if given, must say per row whether `mask` holds a non-finite pixel
    /// ([`row_holes`]; small σ only: computed here when `None`).
    pub fn process_masked_by(
        &mut self,
        src: &Image<f32>,
        mask: &Image<f32>,
        holes: Option<&[bool]>,
        keep_holes: bool,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        self.check("GaussianBlur::process_masked src", src)?;
        self.check("GaussianBlur::process_masked mask", mask)?;
        self.check("GaussianBlur::process_masked dst", dst)?;
        let (w, h) = (self.width, self.height);
        if let Some(hs) = holes
            && hs.len() != h
        {
            return Err(CoreError::SizeMismatch {
                what: "GaussianBlur::process_masked holes/rows",
                expected_w: 1,
                expected_h: h,
                got_w: 1,
                got_h: hs.len(),
            });
        }
        if self.sigma <= FIR_MAX_SIGMA {
            let hs = match holes {
                Some(hs) => hs,
                None => {
                    row_holes(mask, &mut self.holes);
                    &self.holes
                }
            };
            fir_masked(src, mask, hs, &self.kernel, keep_holes, dst);
            return Ok(());
        }
        self.check_scratch(true)?;
        let chunk = (w * ROWS_PER_TASK).max(1);
        dst.as_mut_slice()
            .par_chunks_mut(chunk)
            .zip(self.mask.as_mut_slice().par_chunks_mut(chunk))
            .zip(src.as_slice().par_chunks(chunk))
            .zip(mask.as_slice().par_chunks(chunk))
            .for_each(|(((d, m), s), g)| {
                for (((d, m), &s), &g) in d.iter_mut().zip(m.iter_mut()).zip(s).zip(g) {
                    let ok = g.is_finite();
                    *d = if ok { s } else { 0.0 };
                    *m = if ok { 1.0 } else { 0.0 };
                }
            });
        let tmp = self.tmp.as_mut_slice();
        run_in_place(
            self.sigma,
            &self.rec,
            &self.kernel,
            w,
            h,
            tmp,
            dst.as_mut_slice(),
        );
        run_in_place(
            self.sigma,
            &self.rec,
            &self.kernel,
            w,
            h,
            tmp,
            self.mask.as_mut_slice(),
        );
        dst.as_mut_slice()
            .par_chunks_mut(chunk)
            .zip(self.mask.as_slice().par_chunks(chunk))
            .zip(mask.as_slice().par_chunks(chunk))
            .for_each(|((d, m), g)| {
                for ((d, &m), &g) in d.iter_mut().zip(m).zip(g) {
                    *d = if m < MASK_MIN_WEIGHT || (keep_holes && !g.is_finite()) {
                        f32::NAN
                    } else {
                        *d / m
                    };
                }
            });
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
pub(crate) mod tests {
    use super::*;
    use irfront_testkit::rng::{GOLDEN_GAMMA, Generator, XorShift64};

    /// A test image: smooth random-ish field, a step, an impulse; values in [0, 100].
    pub(crate) fn test_image(w: usize, h: usize, seed: u64) -> Image<f32> {
        test_image_with(w, h, seed, 20.0, true)
    }

    /// The test image with `noise` amplitude of white noise and optionally the impulse.
    pub fn test_image_with(w: usize, h: usize, seed: u64, noise: f32, impulse: bool) -> Image<f32> {
        let mut rng = XorShift64::new(seed.wrapping_mul(GOLDEN_GAMMA) | 1);
        let mut next = move || rng.uniform_f32();
        let mut im = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                let step = if x > w / 3 && y < 2 * h / 3 {
                    40.0
                } else {
                    0.0
                };
                let wave = 10.0 * ((x as f32 * 0.07).sin() + (y as f32 * 0.05).cos());
                im.set(x, y, 30.0 + step + wave + noise * next());
            }
        }
        if impulse {
            im.set(w / 2, h / 2, 100.0);
        }
        im
    }

    #[test]
    fn constant_is_preserved() {
        let src = Image::new(40, 30, 3.0f32);
        let mut dst = Image::new(40, 30, 0.0f32);
        GaussianBlur::new(40, 30, 4.0)
            .unwrap()
            .process(&src, &mut dst)
            .unwrap();
        assert!(dst.as_slice().iter().all(|v| (v - 3.0).abs() < 3e-5));
    }

    /// Largest absolute difference of two images.
    pub(crate) fn max_err(a: &Image<f32>, b: &Image<f32>) -> f32 {
        a.as_slice()
            .iter()
            .zip(b.as_slice())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    /// A blur without scratch gives through a lent plane what `new`'s gives; the
    /// masked-only blur holds no plane at small σ yet masks the same, and its plain
    /// blur is refused rather than run without scratch.
    #[test]
    fn lent_scratch_and_masked_only_match_new() {
        for &(sigma, w, h) in &[(1.2f32, 61usize, 37usize), (6.0, 80, 53)] {
            let mut src = test_image(w, h, 7);
            let mut full = GaussianBlur::new(w, h, sigma).unwrap();
            let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            full.process(&src, &mut a).unwrap();
            let bare = GaussianBlur::without_scratch(w, h, sigma).unwrap();
            let mut tmp = Image::new(w, h, 9.0);
            bare.process_using(&src, &mut tmp, &mut b).unwrap();
            assert_eq!(a.as_slice(), b.as_slice());
            src.set(3, 4, f32::NAN);
            full.process_masked(&src, &mut a).unwrap();
            let mut masked = GaussianBlur::masked_only(w, h, sigma).unwrap();
            masked.process_masked(&src, &mut b).unwrap();
            for (x, y) in a.as_slice().iter().zip(b.as_slice()) {
                assert!(x == y || (x.is_nan() && y.is_nan()), "{x} vs {y}");
            }
            if sigma <= FIR_MAX_SIGMA {
                assert!(masked.scratch_bytes() < w * h);
                assert!(masked.process(&src, &mut b).is_err());
            }
            assert!(bare.scratch_bytes() < w * h);
        }
    }

    /// Max abs error of the recursive path against the exact kernel, relative to the
    /// input range (100): see the module doc for the figures.
    #[test]
    fn fast_matches_exact_kernel() {
        for &(sigma, w, h, tol) in &[
            (1.0f32, 64, 48, 0.035f32),
            (2.0, 64, 48, 0.018),
            (3.0, 64, 48, 0.013),
            (4.0, 96, 80, 0.012),
            (8.0, 128, 100, 0.008),
            (16.0, 160, 150, 0.006),
            (24.0, 200, 180, 0.005),
            (40.0, 300, 280, 0.010),
            (64.0, 420, 400, 0.015),
        ] {
            let src = test_image(w, h, 7);
            let mut g = GaussianBlur::new(w, h, sigma).unwrap();
            let (mut fast, mut exact) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            g.process(&src, &mut fast).unwrap();
            g.process_reference(&src, &mut exact).unwrap();
            let e = max_err(&fast, &exact) / 100.0;
            let smooth = test_image_with(w, h, 7, 0.0, false);
            g.process(&smooth, &mut fast).unwrap();
            g.process_reference(&smooth, &mut exact).unwrap();
            let es = max_err(&fast, &exact) / 100.0;
            eprintln!("sigma {sigma}: max rel error {e:.5}, smooth+step {es:.5}");
            assert!(e < tol && es < tol, "sigma {sigma}: {e} {es}");
        }
    }

    /// The direct path (σ ≤ FIR_MAX_SIGMA) is the exact kernel: it matches the scalar
    /// reference to float rounding, edges included.
    #[test]
    fn fir_path_equals_reference() {
        for sigma in [0.8f32, 1.0, 2.0, 3.0] {
            let (w, h) = (70, 41);
            let src = test_image(w, h, 11);
            let mut g = GaussianBlur::new(w, h, sigma).unwrap();
            let (mut fast, mut exact) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            g.process(&src, &mut fast).unwrap();
            g.process_reference(&src, &mut exact).unwrap();
            let e = max_err(&fast, &exact);
            assert!(e < 2e-4, "sigma {sigma}: {e}");
        }
        // Narrower than the kernel: every pixel is an edge pixel.
        let src = test_image(5, 4, 2);
        let mut g = GaussianBlur::new(5, 4, 2.0).unwrap();
        let (mut fast, mut exact) = (Image::new(5, 4, 0.0), Image::new(5, 4, 0.0));
        g.process(&src, &mut fast).unwrap();
        g.process_reference(&src, &mut exact).unwrap();
        assert!(max_err(&fast, &exact) < 2e-4);
    }

    /// `process_then` sees exactly the rows `process` writes, on both paths.
    #[test]
    fn process_then_matches_process() {
        for sigma in [2.0f32, 9.0] {
            let (w, h) = (90, 37);
            let src = test_image(w, h, 4);
            let mut g = GaussianBlur::new(w, h, sigma).unwrap();
            let mut a = Image::new(w, h, 0.0);
            g.process(&src, &mut a).unwrap();
            let (mut b, mut aux) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            let n = g
                .process_then(
                    &src,
                    &mut b,
                    &mut aux,
                    |y0, rows, out| {
                        for (o, &v) in out.iter_mut().zip(rows) {
                            *o = 2.0 * v + y0 as f32;
                        }
                        rows.len()
                    },
                    || 0,
                    |x, y| x + y,
                )
                .unwrap();
            assert_eq!(n, w * h);
            assert_eq!(a, b);
            for y in 0..h {
                let y0 = (y / crate::kernels::recursive::ROWS) * crate::kernels::recursive::ROWS;
                for x in 0..w {
                    assert_eq!(aux.get(x, y), 2.0 * a.get(x, y) + y0 as f32);
                }
            }
        }
    }

    #[test]
    fn in_place_equals_out_of_place() {
        let src = test_image(50, 33, 3);
        let mut g = GaussianBlur::new(50, 33, 3.0).unwrap();
        let mut a = Image::new(50, 33, 0.0);
        g.process(&src, &mut a).unwrap();
        let mut b = src.clone();
        g.process_in_place(&mut b).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn parallel_equals_serial() {
        let src = test_image(300, 200, 5);
        let mut g = GaussianBlur::new(300, 200, 6.0).unwrap();
        let mut a = Image::new(300, 200, 0.0);
        g.process(&src, &mut a).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let mut b = Image::new(300, 200, 0.0);
        pool.install(|| g.process(&src, &mut b)).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn masked_ignores_nan() {
        let (w, h) = (80, 60);
        let mut src = test_image(w, h, 9);
        for y in 0..h {
            for x in 0..w / 4 {
                src.set(x, y, f32::NAN);
            }
        }
        let mut g = GaussianBlur::new(w, h, 3.0).unwrap();
        let mut dst = Image::new(w, h, 0.0);
        g.process_masked(&src, &mut dst).unwrap();
        // Reference: exact blur of v·m and m, divided. Near the NaN edge the weight is
        // ~0.5, so the recursive filter's step error (≤ 1 % of range at σ 3) doubles.
        let mut vm = src.clone();
        let mut m = Image::new(w, h, 0.0);
        for (v, mm) in vm.as_mut_slice().iter_mut().zip(m.as_mut_slice()) {
            *mm = if v.is_finite() { 1.0 } else { 0.0 };
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        let (mut bvm, mut bm) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        g.process_reference(&vm, &mut bvm).unwrap();
        g.process_reference(&m, &mut bm).unwrap();
        for y in 0..h {
            for x in 0..w {
                let d = dst.get(x, y);
                if x < w / 4 {
                    assert!(d.is_nan());
                } else {
                    let r = bvm.get(x, y) / bm.get(x, y);
                    assert!((d - r).abs() < 2.5, "({x},{y}) {d} vs {r}");
                }
            }
        }
        // A constant with a NaN hole stays the constant next to the hole.
        let mut c = Image::new(w, h, 5.0f32);
        c.set(40, 30, f32::NAN);
        g.process_masked(&c, &mut dst).unwrap();
        assert!((dst.get(41, 30) - 5.0).abs() < 1e-4);
        assert!(dst.get(40, 30).is_nan());
    }

    /// `test_image` with NaN holes: a band at the left, a block at the top right and
    /// single pixels (so some rows are hole-free and take the plain rows).
    fn holed_image(w: usize, h: usize) -> Image<f32> {
        let mut src = test_image(w, h, 9);
        for y in 0..h {
            for x in 0..w {
                if (x < 3 && y > h / 2) || (x > w - 10 && y < 4) || (x * 7 + y * 3) % 97 == 0 {
                    src.set(x, y, f32::NAN);
                }
            }
        }
        src
    }

    /// The masked blur as it was before the one-pass path (and still is for large σ):
    /// mask split, two plain blurs, division; NaN at `mask`'s holes with `keep_holes`.
    fn two_blurs(
        g: &mut GaussianBlur,
        src: &Image<f32>,
        mask: &Image<f32>,
        keep_holes: bool,
    ) -> Image<f32> {
        let (w, h) = src.size();
        let (mut vm, mut m) = (src.clone(), Image::new(w, h, 0.0));
        for ((v, m), &g) in vm
            .as_mut_slice()
            .iter_mut()
            .zip(m.as_mut_slice())
            .zip(mask.as_slice())
        {
            let ok = g.is_finite();
            *v = if ok { *v } else { 0.0 };
            *m = if ok { 1.0 } else { 0.0 };
        }
        let (mut bv, mut bm) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        g.process(&vm, &mut bv).unwrap();
        g.process(&m, &mut bm).unwrap();
        for ((d, &m), &g) in bv
            .as_mut_slice()
            .iter_mut()
            .zip(bm.as_slice())
            .zip(mask.as_slice())
        {
            *d = if m < MASK_MIN_WEIGHT || (keep_holes && !g.is_finite()) {
                f32::NAN
            } else {
                *d / m
            };
        }
        bv
    }

    /// Small σ: the one-pass `fir_masked` path of `process_masked` (vertical first,
    /// plain rows far from holes) agrees with the former two FIR blurs and a division
    /// (horizontal first) to f32 rounding, NaN pattern included; the given row flags
    /// give the same output as computed ones.
    #[test]
    fn masked_small_sigma_matches_two_blurs() {
        for sigma in [0.75f32, 1.2, 2.0, 2.5, 3.0] {
            let (w, h) = (300, 47);
            let src = holed_image(w, h);
            let mut g = GaussianBlur::new(w, h, sigma).unwrap();
            for keep in [true, false] {
                let mut dst = Image::new(w, h, 0.0);
                g.process_masked_by(&src, &src, None, keep, &mut dst)
                    .unwrap();
                let want = two_blurs(&mut g, &src, &src, keep);
                for (i, (a, b)) in dst.as_slice().iter().zip(want.as_slice()).enumerate() {
                    assert_eq!(a.is_nan(), b.is_nan(), "sigma {sigma} {i}");
                    if !a.is_nan() {
                        assert!((a - b).abs() < 1e-4, "sigma {sigma} {i}: {a} vs {b}");
                    }
                }
                if keep {
                    let mut m = Image::new(w, h, 0.0);
                    g.process_masked(&src, &mut m).unwrap();
                    assert!(bits_eq(&m, &dst), "process_masked vs _by, sigma {sigma}");
                }
            }
            // Holes filled, mask from the holed image, row flags given.
            let mut filled = src.clone();
            filled
                .as_mut_slice()
                .iter_mut()
                .filter(|v| !v.is_finite())
                .for_each(|v| *v = -7.0);
            let mut holes = vec![false; h];
            row_holes(&src, &mut holes);
            let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            g.process_masked(&src, &mut a).unwrap();
            g.process_masked_by(&filled, &src, Some(&holes), true, &mut b)
                .unwrap();
            assert!(bits_eq(&a, &b), "filled, sigma {sigma}");
        }
    }

    /// Large σ: `process_masked_by` is exactly the two blurs and the division.
    #[test]
    fn masked_large_sigma_is_two_blurs() {
        let (w, h) = (120, 70);
        let src = holed_image(w, h);
        let mut filled = src.clone();
        filled
            .as_mut_slice()
            .iter_mut()
            .filter(|v| !v.is_finite())
            .for_each(|v| *v = 3.0);
        let mut g = GaussianBlur::new(w, h, 6.0).unwrap();
        for keep in [true, false] {
            let mut dst = Image::new(w, h, 0.0);
            g.process_masked_by(&filled, &src, None, keep, &mut dst)
                .unwrap();
            assert!(bits_eq(&dst, &two_blurs(&mut g, &src, &src, keep)));
        }
        let mut dst = Image::new(w, h, 0.0);
        let short = vec![false; h - 1];
        assert!(
            g.process_masked_by(&src, &src, Some(&short), true, &mut dst)
                .is_err()
        );
    }

    /// Equal bit for bit (NaN equal to NaN).
    fn bits_eq(a: &Image<f32>, b: &Image<f32>) -> bool {
        a.as_slice()
            .iter()
            .zip(b.as_slice())
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
    }
}
