//! Large-σ Gaussian low-pass computed on a decimated grid.
//!
//! A Gaussian of σ ≫ 1 px has no content near the pixel Nyquist frequency, so it can be
//! evaluated on a grid `f` times coarser at `1/f²` of the cost:
//!
//! 1. **box sums**: each `f × f` block of the input is summed over its finite pixels,
//!    with the count of those pixels (the caller can fuse this into its own per-row
//!    pass: [`DecimatedGaussian::box_sums_band`] over [`DecimatedGaussian::sums_mut`]);
//! 2. **small blur**: the sums and the counts are blurred on the `⌈w/f⌉ × ⌈h/f⌉` grid
//!    with [`GaussianBlur`] at `σ_s`, and divided — a normalised convolution, so NaN
//!    pixels (dead pixels, outside the model) simply do not count;
//! 3. **bilinear upsampling** back to every pixel; the horizontal half is done once per
//!    small row into a `w × ⌈h/f⌉` table, so the per-pixel half is a two-row lerp the
//!    caller fuses into its last pass ([`DecimatedGaussian::row`]).
//!
//! `σ_s` matches the variances: box `(f² − 1)/12`, linear interpolation `f²/6` (its
//! triangle kernel averaged over phase), so `f²σ_s² = σ² − (f² − 1)/12 − f²/6`.
//! [`factor_for_sigma`] picks `f = ⌊σ/6⌋` (1…8): at `f/σ ≤ 1/6` the bilinear
//! interpolation error stays below ~0.4 % of the low-pass's own variation, the recursive
//! filter's level.
//!
//! Accuracy against the exact 3σ-truncated kernel (test `matches_exact_kernel`, the
//! same step + waves + noise + impulse field as [`GaussianBlur`]'s test), max abs error
//! relative to the input range, measured: σ 12 (f 2): 0.82 %, σ 24 (f 4): 0.92 %,
//! σ 48 (f 8): 0.88 %. Almost all of it is the recursive filter's own error at the
//! step at its working σ_s ≈ 6 (the full-resolution recursive filter: 1.0 % at σ 4,
//! 0.7 % at σ 8, 0.4 % at σ 24); the variance split above moves it by < 0.05 %, and
//! replicating the edge *pixels* into the padding (not the edge boxes) keeps the
//! borders at the interior's level. On the smooth fields a heating low-pass sees, the
//! error is far smaller. Cost: one read of the input (fused with the caller's pass), a
//! blur of `1/f²` of the pixels, one two-row lerp per pixel (fused with the caller's
//! output pass); 1024² at σ 24 on one core: see `docs/bench.md`.

use rayon::prelude::*;

use super::gaussian::{GaussianBlur, MASK_MIN_WEIGHT};
use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Largest decimation factor.
pub const MAX_FACTOR: usize = 8;
/// Columns per stack tile of [`DecimatedGaussian::box_sums_band`]: a multiple of every
/// factor 1…8 (lcm 840), 6.7 KiB of stack for the sums and counts.
pub const SUM_TILE: usize = 840;
/// σ (input pixels) per unit of decimation factor: `f = ⌊σ / SIGMA_PER_FACTOR⌋`.
pub const SIGMA_PER_FACTOR: f32 = 6.0;

/// The decimation factor for σ: `⌊σ/6⌋` clamped to 1…[`MAX_FACTOR`] (1 = not worth it).
pub fn factor_for_sigma(sigma: f32) -> usize {
    if !sigma.is_finite() {
        return 1;
    }
    ((sigma / SIGMA_PER_FACTOR).floor() as usize).clamp(1, MAX_FACTOR)
}

use super::finite::finite;

/// One interpolation tap: the lower small-grid index and the weight of the next one.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tap {
    i0: u32,
    i1: u32,
    t: f32,
}

/// Taps for `n` full-resolution samples over `ns` boxes of `f` (a short last box is
/// completed with replicas of the edge pixel, so every centre is at `j·f + (f − 1)/2`),
/// interpolating between box centres and extrapolating linearly from the outer two
/// beyond the outer centres (the low-pass keeps its slope into the border pixels).
fn taps(n: usize, f: usize, ns: usize) -> Vec<Tap> {
    let centre = |j: usize| (j * f) as f32 + (f - 1) as f32 * 0.5;
    (0..n)
        .map(|x| {
            if ns < 2 {
                return Tap {
                    i0: 0,
                    i1: 0,
                    t: 0.0,
                };
            }
            let xf = x as f32;
            let mut j = (x / f).min(ns - 2);
            if xf < centre(j) && j > 0 {
                j -= 1;
            }
            let (c0, c1) = (centre(j), centre(j + 1));
            Tap {
                i0: j as u32,
                i1: (j + 1) as u32,
                t: (xf - c0) / (c1 - c0),
            }
        })
        .collect()
}

/// A decimated large-σ Gaussian low-pass for `width × height` images; owns its scratch.
#[derive(Debug, Clone)]
pub struct DecimatedGaussian {
    width: usize,
    height: usize,
    factor: usize,
    sigma: f32,
    sigma_small: f32,
    /// Per box: Σ of finite values (minus the caller's offset).
    sum: Image<f32>,
    /// Per box: count of finite values.
    cnt: Image<f32>,
    /// Padding of the small grid on every side (boxes, ≥ 3σ_s + 1).
    pad: usize,
    /// Sums, padded with the edge pixels' replicas (the exact kernel's boundary).
    psum: Image<f32>,
    /// Counts, padded likewise.
    pcnt: Image<f32>,
    /// Low-pass on the padded small grid.
    low: Image<f32>,
    blur: GaussianBlur,
    /// `low` upsampled horizontally: one full-width row per small row.
    hup: Image<f32>,
    cols: Vec<Tap>,
    rows: Vec<Tap>,
}

impl DecimatedGaussian {
    /// A low-pass of σ `sigma` (input pixels) with the factor of [`factor_for_sigma`].
    pub fn new(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        Self::with_factor(width, height, sigma, factor_for_sigma(sigma))
    }

    /// A low-pass of σ `sigma` decimated by `factor` (1…[`MAX_FACTOR`], with
    /// `σ² > (f² − 1)/12 + f²/6`, i.e. σ ≳ 0.65 f).
    pub fn with_factor(
        width: usize,
        height: usize,
        sigma: f32,
        factor: usize,
    ) -> Result<Self, CoreError> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "sigma",
                value: sigma as f64,
                reason: "must be positive",
            });
        }
        let f = factor as f32;
        let var_small = sigma * sigma - (f * f - 1.0) / 12.0 - f * f / 6.0;
        if !(1..=MAX_FACTOR).contains(&factor) || var_small <= 0.0 {
            return Err(CoreError::InvalidParameter {
                name: "decimation factor",
                value: factor as f64,
                reason: "must be 1..=8 and small enough for sigma (σ > 0.65 f)",
            });
        }
        if width == 0 || height == 0 {
            return Err(CoreError::InvalidParameter {
                name: "DecimatedGaussian size",
                value: 0.0,
                reason: "width and height must be positive",
            });
        }
        let sigma_small = var_small.sqrt() / f;
        let (sw, sh) = (width.div_ceil(factor), height.div_ceil(factor));
        let pad = (3.0 * sigma_small).ceil() as usize + 1;
        let (pw, ph) = (sw + 2 * pad, sh + 2 * pad);
        Ok(Self {
            width,
            height,
            factor,
            sigma,
            sigma_small,
            sum: Image::new(sw, sh, 0.0),
            cnt: Image::new(sw, sh, 0.0),
            pad,
            psum: Image::new(pw, ph, 0.0),
            pcnt: Image::new(pw, ph, 0.0),
            low: Image::new(pw, ph, 0.0),
            blur: GaussianBlur::new(pw, ph, sigma_small)?,
            hup: Image::new(width, sh, 0.0),
            cols: taps(width, factor, sw),
            rows: taps(height, factor, sh),
        })
    }

    /// The decimation factor `f`.
    pub fn factor(&self) -> usize {
        self.factor
    }

    /// σ in input pixels.
    pub fn sigma(&self) -> f32 {
        self.sigma
    }

    /// σ of the blur on the small grid (small-grid pixels).
    pub fn sigma_small(&self) -> f32 {
        self.sigma_small
    }

    /// `(width, height)` of the small grid.
    pub fn small_size(&self) -> (usize, usize) {
        self.sum.size()
    }

    /// The low-pass on the small grid after [`Self::smooth`], with
    /// [`Self::small_padding`] boxes of padding on every side (for diagnostics).
    pub fn small_lowpass(&self) -> &Image<f32> {
        &self.low
    }

    /// Boxes of padding around the small grid in [`Self::small_lowpass`].
    pub fn small_padding(&self) -> usize {
        self.pad
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.sum.bytes()
            + self.cnt.bytes()
            + self.psum.bytes()
            + self.pcnt.bytes()
            + self.low.bytes()
            + self.blur.scratch_bytes()
            + self.hup.bytes()
            + (self.cols.capacity() + self.rows.capacity()) * core::mem::size_of::<Tap>()
    }

    /// The box sums and counts, `small_size()` row-major: chunk them by small-grid rows
    /// (`par_chunks_mut(small width)`) beside the input's bands of `factor` rows and
    /// fill each with [`Self::box_sums_band`].
    pub fn sums_mut(&mut self) -> (&mut [f32], &mut [f32]) {
        (self.sum.as_mut_slice(), self.cnt.as_mut_slice())
    }

    /// Sums `band` (up to `factor` rows of `width`) into one small-grid row: `sum[j]` =
    /// Σ (v − offset) over the finite v of box j, `cnt[j]` their number.
    ///
    /// Rows are first accumulated column-wise into a stack tile of [`SUM_TILE`]
    /// columns (contiguous, vectorised), then each box's `f` columns are added: about
    /// 3 operations per pixel instead of ~14 for a per-box scalar loop (callgrind).
    pub fn box_sums_band(
        band: &[f32],
        width: usize,
        factor: usize,
        offset: f32,
        sum: &mut [f32],
        cnt: &mut [f32],
    ) {
        let rows = band.len() / width.max(1);
        let mut x0 = 0;
        while x0 < width {
            let tw = SUM_TILE.min(width - x0);
            let mut acc = [0.0f32; SUM_TILE];
            let mut num = [0.0f32; SUM_TILE];
            for r in 0..rows {
                let row = &band[r * width + x0..r * width + x0 + tw];
                for ((a, c), &v) in acc[..tw].iter_mut().zip(num[..tw].iter_mut()).zip(row) {
                    let ok = finite(v);
                    *a += if ok { v - offset } else { 0.0 };
                    *c += if ok { 1.0 } else { 0.0 };
                }
            }
            let j0 = x0 / factor;
            let boxes = acc[..tw].chunks(factor).zip(num[..tw].chunks(factor));
            for ((s, c), (a, n)) in sum[j0..].iter_mut().zip(cnt[j0..].iter_mut()).zip(boxes) {
                *s = a.iter().sum();
                *c = n.iter().sum();
            }
            x0 += tw;
        }
    }

    /// Replaces one input pixel's contribution to its box: `old` out, `new` in (each
    /// counted only if finite; values already minus the offset).
    pub fn correct(&mut self, x: usize, y: usize, old: f32, new: f32) {
        let (sw, f) = (self.sum.width(), self.factor);
        let k = (y / f) * sw + x / f;
        let (s, c) = (self.sum.as_mut_slice(), self.cnt.as_mut_slice());
        if old.is_finite() {
            s[k] -= old;
            c[k] -= 1.0;
        }
        if new.is_finite() {
            s[k] += new;
            c[k] += 1.0;
        }
    }

    /// Blurs the box sums and counts on the small grid, divides them (NaN where the
    /// blurred weight is below [`MASK_MIN_WEIGHT`] of a full box) and upsamples the
    /// result horizontally. Call after the sums are complete, before [`Self::row`].
    ///
    /// `src` is the input (row-major, `width × height`) and `offset` the one given to
    /// [`Self::box_sums_band`]: its edge rows and columns fill the small grid's padding
    /// as the exact kernel's replicated edge would (replicating the edge *boxes*
    /// instead costs up to the input's range × ½ near the edges on noisy images).
    pub fn smooth(&mut self, src: &[f32], offset: f32) -> Result<(), CoreError> {
        let (w, h, f, p) = (self.width, self.height, self.factor, self.pad);
        if src.len() != w * h {
            return Err(CoreError::SizeMismatch {
                what: "DecimatedGaussian::smooth src",
                expected_w: w,
                expected_h: h,
                got_w: src.len(),
                got_h: 1,
            });
        }
        let (sw, sh) = self.sum.size();
        let pw = sw + 2 * p;
        let ff = f as f32;
        let one = |v: f32| -> (f32, f32) {
            if finite(v) {
                (v - offset, 1.0)
            } else {
                (0.0, 0.0)
            }
        };
        let (ps, pc) = (self.psum.as_mut_slice(), self.pcnt.as_mut_slice());
        // Interior and the left/right padding, one small row at a time.
        for j in 0..sh {
            let r = (p + j) * pw;
            ps[r + p..r + p + sw].copy_from_slice(self.sum.row(j));
            pc[r + p..r + p + sw].copy_from_slice(self.cnt.row(j));
            let (mut l, mut rt) = ((0.0, 0.0), (0.0, 0.0));
            // Rows past the last are replicas of it.
            for y in (j * f..j * f + f).map(|y| y.min(h - 1)) {
                let (a, b) = (one(src[y * w]), one(src[y * w + w - 1]));
                l = (l.0 + a.0, l.1 + a.1);
                rt = (rt.0 + b.0, rt.1 + b.1);
            }
            ps[r..r + p].fill(l.0 * ff);
            pc[r..r + p].fill(l.1 * ff);
            ps[r + p + sw..r + pw].fill(rt.0 * ff);
            pc[r + p + sw..r + pw].fill(rt.1 * ff);
        }
        // A short last column of boxes is completed with replicas of the last column,
        // a short last row of boxes with replicas of the last row (the exact kernel's
        // replicated edge), so every box is full and the grid uniform.
        let (xmiss, ymiss) = (sw * f - w, sh * f - h);
        if xmiss > 0 {
            for j in 0..sh {
                let k = (p + j) * pw + p + sw - 1;
                let (mut a, mut n) = (0.0, 0.0);
                for y in j * f..(j * f + f).min(h) {
                    let (s, c) = one(src[y * w + w - 1]);
                    a += s;
                    n += c;
                }
                ps[k] += a * xmiss as f32;
                pc[k] += n * xmiss as f32;
            }
        }
        // Box i of one input row (Σ, count), a short last box completed likewise.
        let row_box = |row: &[f32], i: usize| -> (f32, f32) {
            let mut acc = (0.0, 0.0);
            for &v in &row[i * f..(i * f + f).min(w)] {
                let (s, c) = one(v);
                acc = (acc.0 + s, acc.1 + c);
            }
            if i + 1 == sw {
                let (s, c) = one(row[w - 1]);
                acc = (acc.0 + s * xmiss as f32, acc.1 + c * xmiss as f32);
            }
            acc
        };
        if ymiss > 0 {
            let row = &src[(h - 1) * w..h * w];
            let k0 = (p + sh - 1) * pw + p;
            for i in 0..sw {
                let (a, n) = row_box(row, i);
                ps[k0 + i] += a * ymiss as f32;
                pc[k0 + i] += n * ymiss as f32;
            }
        }
        // Top and bottom padding (corners: the corner pixels).
        for (y, rows) in [(0, 0..p), (h - 1, p + sh..sh + 2 * p)] {
            let row = &src[y * w..(y + 1) * w];
            let (c0, c1) = (one(row[0]), one(row[w - 1]));
            let first = rows.start * pw;
            for i in 0..sw {
                let (a, n) = row_box(row, i);
                ps[first + p + i] = a * ff;
                pc[first + p + i] = n * ff;
            }
            ps[first..first + p].fill(c0.0 * ff * ff);
            pc[first..first + p].fill(c0.1 * ff * ff);
            ps[first + p + sw..first + pw].fill(c1.0 * ff * ff);
            pc[first + p + sw..first + pw].fill(c1.1 * ff * ff);
            for k in rows.skip(1) {
                ps.copy_within(first..first + pw, k * pw);
                pc.copy_within(first..first + pw, k * pw);
            }
        }
        self.blur.process(&self.psum, &mut self.low)?;
        self.blur.process_in_place(&mut self.pcnt)?;
        let min_w = MASK_MIN_WEIGHT * (f * f) as f32;
        for (l, &c) in self.low.as_mut_slice().iter_mut().zip(self.pcnt.as_slice()) {
            *l = if c >= min_w { *l / c } else { f32::NAN };
        }
        let (low, cols) = (&self.low, &self.cols);
        self.hup
            .as_mut_slice()
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(j, out)| {
                let src = &low.row(p + j)[p..p + sw];
                for (o, tap) in out.iter_mut().zip(cols) {
                    let (a, b) = (src[tap.i0 as usize], src[tap.i1 as usize]);
                    *o = a + tap.t * (b - a);
                }
            });
        Ok(())
    }

    /// Row `y` of the low-pass as `a + t·(b − a)` elementwise (the two horizontally
    /// upsampled small rows around it and the weight): a lerp the caller fuses into its
    /// output pass. Valid after [`Self::smooth`].
    #[inline]
    pub fn row(&self, y: usize) -> (&[f32], &[f32], f32) {
        let tap = self.rows[y];
        (
            self.hup.row(tap.i0 as usize),
            self.hup.row(tap.i1 as usize),
            tap.t,
        )
    }

    /// The whole low-pass of `src` into `dst` (NaN pixels of `src` do not count; `dst`
    /// is NaN only where no finite pixel is within reach).
    pub fn process(&mut self, src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
        check_same_size("DecimatedGaussian src/dst", src, dst)?;
        if src.size() != (self.width, self.height) {
            return Err(CoreError::SizeMismatch {
                what: "DecimatedGaussian src",
                expected_w: self.width,
                expected_h: self.height,
                got_w: src.width(),
                got_h: src.height(),
            });
        }
        let (w, f) = (self.width, self.factor);
        let sw = self.sum.width();
        let (sum, cnt) = self.sums_mut();
        src.as_slice()
            .par_chunks(w * f)
            .zip(sum.par_chunks_mut(sw))
            .zip(cnt.par_chunks_mut(sw))
            .for_each(|((band, s), c)| Self::box_sums_band(band, w, f, 0.0, s, c));
        self.smooth(src.as_slice(), 0.0)?;
        let this = &*self;
        dst.as_mut_slice()
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(y, out)| {
                let (a, b, t) = this.row(y);
                for ((o, &a), &b) in out.iter_mut().zip(a).zip(b) {
                    *o = a + t * (b - a);
                }
            });
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::gaussian::tests::{max_err, test_image, test_image_with};
    use super::super::gaussian_reference::{gaussian_kernel, gaussian_reference};
    use super::*;

    fn exact(src: &Image<f32>, sigma: f32) -> Image<f32> {
        let (w, h) = src.size();
        let (mut d, mut t) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        gaussian_reference(src, &mut d, &mut t, &gaussian_kernel(sigma)).unwrap();
        d
    }

    #[test]
    fn factor_choice() {
        assert_eq!(factor_for_sigma(2.0), 1);
        assert_eq!(factor_for_sigma(8.0), 1);
        assert_eq!(factor_for_sigma(12.0), 2);
        assert_eq!(factor_for_sigma(24.0), 4);
        assert_eq!(factor_for_sigma(1000.0), MAX_FACTOR);
        assert_eq!(factor_for_sigma(f32::NAN), 1);
        assert!(DecimatedGaussian::with_factor(10, 10, 1.0, 4).is_err());
        assert!(DecimatedGaussian::with_factor(10, 10, 8.0, 9).is_err());
        assert!(DecimatedGaussian::with_factor(10, 10, -1.0, 1).is_err());
    }

    #[test]
    fn taps_interpolate_between_box_centres() {
        // 10 px in boxes of 4: centres 1.5, 5.5, 9.5 (the last box is 2 px + 2 replicas).
        let t = taps(10, 4, 3);
        assert_eq!((t[0].i0, t[0].i1), (0, 1));
        assert!((t[0].t + 0.375).abs() < 1e-6);
        assert!((t[1].t + 0.125).abs() < 1e-6);
        assert_eq!((t[2].i0, t[2].i1), (0, 1));
        assert!((t[2].t - 0.125).abs() < 1e-6);
        assert_eq!((t[6].i0, t[6].i1), (1, 2));
        assert!((t[6].t - 0.125).abs() < 1e-6);
        assert_eq!((t[9].i0, t[9].i1), (1, 2));
        assert!((t[9].t - 0.875).abs() < 1e-6);
        assert_eq!(
            taps(3, 4, 1)[2],
            Tap {
                i0: 0,
                i1: 0,
                t: 0.0
            }
        );
        // Monotone positions everywhere.
        let pos: Vec<f32> = t.iter().map(|k| k.i0 as f32 + k.t).collect();
        assert!(pos.windows(2).all(|p| p[1] >= p[0]));
    }

    /// Max abs error against the exact kernel relative to the range (100): the figures
    /// of the module doc.
    #[test]
    fn matches_exact_kernel() {
        for &(sigma, w, h, tol) in &[
            (12.0f32, 130, 110, 0.0095f32),
            (24.0, 203, 181, 0.0105),
            (48.0, 390, 350, 0.0100),
        ] {
            let mut g = DecimatedGaussian::new(w, h, sigma).unwrap();
            let mut fast = Image::new(w, h, 0.0);
            let mut worst = 0.0f32;
            for src in [test_image(w, h, 7), test_image_with(w, h, 7, 0.0, false)] {
                g.process(&src, &mut fast).unwrap();
                worst = worst.max(max_err(&fast, &exact(&src, sigma)) / 100.0);
            }
            eprintln!("sigma {sigma} f {}: max rel error {worst:.5}", g.factor());
            assert!(worst < tol, "sigma {sigma}: {worst}");
        }
    }

    #[test]
    fn constant_and_nan_holes() {
        let (w, h) = (97, 75);
        let mut src = Image::new(w, h, 3.0f32);
        for y in 20..30 {
            for x in 10..40 {
                src.set(x, y, f32::NAN);
            }
        }
        let mut g = DecimatedGaussian::new(w, h, 12.0).unwrap();
        let mut dst = Image::new(w, h, 0.0);
        g.process(&src, &mut dst).unwrap();
        assert!(dst.as_slice().iter().all(|v| (v - 3.0).abs() < 1e-4));
        // All NaN: NaN out.
        let src = Image::new(w, h, f32::NAN);
        g.process(&src, &mut dst).unwrap();
        assert!(dst.as_slice().iter().all(|v| v.is_nan()));
    }

    /// `correct` swaps one pixel's contribution exactly as recomputing the sums would.
    #[test]
    fn correct_equals_recompute() {
        let (w, h, f) = (37, 29, 4);
        let mut src = test_image(w, h, 3);
        src.set(5, 6, f32::NAN);
        let mut g = DecimatedGaussian::with_factor(w, h, 12.0, f).unwrap();
        let sw = g.small_size().0;
        let fill = |g: &mut DecimatedGaussian, src: &Image<f32>| {
            let (s, c) = g.sums_mut();
            for ((band, s), c) in src
                .as_slice()
                .chunks(w * f)
                .zip(s.chunks_mut(sw))
                .zip(c.chunks_mut(sw))
            {
                DecimatedGaussian::box_sums_band(band, w, f, 1.0, s, c);
            }
        };
        fill(&mut g, &src);
        g.correct(5, 6, f32::NAN, 41.0);
        g.correct(30, 20, src.get(30, 20) - 1.0, f32::NAN);
        let (a_s, a_c) = (g.sum.clone(), g.cnt.clone());
        src.set(5, 6, 42.0);
        src.set(30, 20, f32::NAN);
        fill(&mut g, &src);
        assert!(max_err(&a_s, &g.sum) < 1e-3);
        assert_eq!(a_c, g.cnt);
    }

    #[test]
    fn parallel_equals_serial() {
        let (w, h) = (300, 257);
        let src = test_image(w, h, 5);
        let mut g = DecimatedGaussian::new(w, h, 24.0).unwrap();
        let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        g.process(&src, &mut a).unwrap();
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| g.process(&src, &mut b).unwrap());
        assert_eq!(a, b);
    }
}
