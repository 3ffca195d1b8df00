//! Histogram equalisation.
//!
//! On floats the output is the empirical CDF of the input (ties share their mid-rank),
//! in [0, 1]; non-finite pixels are ignored and come out as NaN.
//! - [`HistEq::process_reference`]: exact, by sorting an index (the definition).
//! - [`HistEq::process`]: a fine histogram of [`BINS`] bins over [min, max], its
//!   cumulative counts, and linear interpolation of the rank inside a pixel's bin. The
//!   error against the exact rank is at most the occupancy of the pixel's bin over
//!   `n − 1` (≈ 1e-5 for 1 M pixels spread over the range; < 5e-3 in the test with 40 %
//!   of the pixels in a peak 1/2000 of the range wide). It is large only where many
//!   pixels fall in one 1/2^16 of the range *and* the density changes inside that bin.
//!   Monotone in the input. Histogram built in [`PARTS`] halves in parallel. On the
//!   rig's grid images (%-variation, ≤ 2 % of the pixels in any 1/1024 of the range) the
//!   error is small: 3.5e-5 worst pixel against the exact rank on a flight grid image.
//!   Three passes, each a non-inlined lane kernel that LLVM vectorises (range; bins
//!   in u32 lanes then the scalar scatter; bins and fractions in lanes, the two
//!   neighbouring cumulative counts gathered, the interpolation in lanes): bin index
//!   by magic-number rounding, clamps and finite tests as selects, tables of constant
//!   length with masked indices (no bounds checks). The kernels are kept out of the
//!   rayon closures (inlined there the same code stayed scalar). Instruction counts
//!   and times are in docs/bench.md ("Figures moved from source comments").
//!   [`HistEq::process_fill`] writes a given value at the holes (the front detector's
//!   median input, saving a pass).
//!   (A two-level adaptive variant — coarse 1024-bin histogram, then ~16 k fine bins
//!   in proportion to occupancy — bounded the error for any histogram shape, < 1e-4 on
//!   the peaked test, but was slower (docs/bench.md): one more pass and a dependent
//!   load per pixel; not kept.)
//!
//! [`HistEq::equalize_u16`] is the classic integer equalisation (OpenCV's
//! `equalizeHist` formula, 16 bits) for the human-readable image.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Bins of the fine float histogram (2^16 = 256 KiB of counts, L2-resident: 2^18 bins
/// measured slower on 1024² from cache misses, for a smaller rank error on peaked
/// histograms; figures in docs/bench.md).
pub const BINS: usize = 1 << 16;
/// 1.5 · 2^23: adding it to an f32 in [−2^22, 2^22] rounds to an integer held in the
/// low mantissa bits.
const MAGIC: f32 = 12_582_912.0;
/// The bin of a position `x ∈ [0, BINS − ½]` on the bin axis: `round(x − ½)` by the
/// 1.5·2^23 magic number (branch-free, vectorises). Shared with the human image's
/// equalisation (`burst::human`) so both put a value in the same bin.
#[inline(always)]
pub(crate) fn bin_of(x: f32) -> u32 {
    ((x - 0.5) + MAGIC).to_bits().wrapping_sub(MAGIC.to_bits())
}
/// Partial histograms built in parallel.
pub const PARTS: usize = 2;
/// Pixels per rayon task in the element-wise passes.
const CHUNK: usize = 1 << 14;
/// Lanes of the per-pixel loops (bin index and interpolation run as whole lanes).
const LANES: usize = 8;

use super::finite::finite;

/// The cumulative histogram of the finite values of `s` into `hist[0]` (exclusive
/// prefix sums over [`BINS`] bins, the total in the extra last slot), with `bin(v)`
/// the bin (< [`BINS`]) of a finite `v`: `hist.len()` partial histograms over parts of
/// `s` in parallel, then merged. Bins of 8 pixels are computed in lanes (vectorised),
/// then scattered. Shared by [`HistEq::process`] and the human image's equalisation.
pub(crate) fn cumulative_histogram(
    hist: &mut [Vec<u32>],
    s: &[f32],
    bin: impl Fn(f32) -> usize + Sync,
) {
    let half = s.len().div_ceil(hist.len().max(1)).max(1);
    hist.par_iter_mut()
        .zip(s.par_chunks(half))
        .for_each(|(h, part)| {
            if let Ok(h) = <&mut [u32; BINS + 1]>::try_from(h.as_mut_slice()) {
                scatter(h, part, &bin);
            }
        });
    if let [h0, rest @ ..] = hist {
        for hk in rest.iter() {
            for (a, &b) in h0.iter_mut().zip(hk.iter()) {
                *a += b;
            }
        }
        // h0 → exclusive prefix sums, with the total in the extra last slot.
        let mut acc = 0u32;
        for c in h0.iter_mut() {
            let v = *c;
            *c = acc;
            acc += v;
        }
    }
}

/// The histogram of the finite values of `part` into `h` (zeroed first), `bin(v)` a
/// finite `v`'s bin (< [`BINS`]). An array of constant length and a masked index make
/// every increment provably in bounds: no bounds check and no reload of a length (the
/// `Vec` behind `&mut` was re-read at every increment). Bins are computed in u32 lanes
/// (vectorised; usize lanes were not), non-finite pixels sent to the spare slot
/// `BINS`, cleared at the end. Not inlined into the rayon closure, where it compiled
/// to scalar code.
#[inline(never)]
fn scatter(h: &mut [u32; BINS + 1], part: &[f32], bin: &impl Fn(f32) -> usize) {
    h.fill(0);
    let mut it = part.chunks_exact(LANES);
    for v in &mut it {
        let mut k = [0u32; LANES];
        for l in 0..LANES {
            let b = (bin(v[l]) as u32) & (BINS as u32 - 1);
            k[l] = if finite(v[l]) { b } else { BINS as u32 };
        }
        for &k in &k {
            h[(k as usize).min(BINS)] += 1;
        }
    }
    for &v in it.remainder() {
        let k = if finite(v) { bin(v) & (BINS - 1) } else { BINS };
        h[k] += 1;
    }
    h[BINS] = 0;
}

/// The equalised values of `s` into `d`: `place(v)` is `v`'s bin and fraction inside
/// it (the same `place` that built the histogram), `cum` the cumulative counts as
/// floats, `inv` = 1 / (n − 1); `hole` where `v` is not finite. The rank is the
/// pixel's bin start plus its fraction of the bin's count, minus ½ (mid-rank), kept
/// inside the bin. In lanes of 8: bins and fractions vectorised, the gathers scalar
/// (from an array of constant length with a masked index: no bounds checks; the two
/// neighbours in one 8-byte load), the interpolation vectorised again. A non-finite
/// pixel is placed like any other (NaN → bin 0) and replaced by `hole` at the end: a
/// select on the input instead kept the loop scalar. Not inlined into the rayon
/// closure, where it compiled to scalar code.
#[inline(never)]
fn rank_chunk(
    d: &mut [f32],
    s: &[f32],
    cum: &[f32; BINS + 1],
    place: &impl Fn(f32) -> (u32, f32),
    inv: f32,
    hole: f32,
) {
    let rank = |v: f32, f: f32, c0: f32, c1: f32| {
        let r = c0 + f * (c1 - c0) - 0.5;
        let r = if r > c0 { r } else { c0 };
        let r = if r < c1 - 1.0 { r } else { c1 - 1.0 };
        if finite(v) { r * inv } else { hole }
    };
    let mut dc = d.chunks_exact_mut(LANES);
    let mut sc = s.chunks_exact(LANES);
    for (d, v) in (&mut dc).zip(&mut sc) {
        let (mut k, mut f) = ([0u32; LANES], [0.0f32; LANES]);
        for l in 0..LANES {
            (k[l], f[l]) = place(v[l]);
        }
        let (mut c0, mut c1) = ([0.0f32; LANES], [0.0f32; LANES]);
        for l in 0..LANES {
            let k = (k[l] & (BINS as u32 - 1)) as usize;
            c0[l] = cum[k];
            c1[l] = cum[k + 1];
        }
        for l in 0..LANES {
            d[l] = rank(v[l], f[l], c0[l], c1[l]);
        }
    }
    for (d, &v) in dc.into_remainder().iter_mut().zip(sc.remainder()) {
        let (k, f) = place(v);
        let k = (k & (BINS as u32 - 1)) as usize;
        *d = rank(v, f, cum[k], cum[k + 1]);
    }
}

/// `(min, max, count)` of the finite values, in 8 lanes so it vectorises (the finite
/// test as `x · 0 == 0`, the updates as selects; not inlined into the rayon closure,
/// where it compiled to scalar code).
#[inline(never)]
fn finite_range(c: &[f32]) -> (f32, f32, usize) {
    let (mut lo, mut hi, mut n) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8], [0u32; 8]);
    let mut it = c.chunks_exact(8);
    for v in &mut it {
        for l in 0..8 {
            let f = finite(v[l]);
            let x = if f { v[l] } else { lo[l] };
            lo[l] = if x < lo[l] { x } else { lo[l] };
            let x = if f { v[l] } else { hi[l] };
            hi[l] = if x > hi[l] { x } else { hi[l] };
            n[l] += u32::from(f);
        }
    }
    let mut out = (f32::INFINITY, f32::NEG_INFINITY, 0usize);
    for l in 0..8 {
        out = (out.0.min(lo[l]), out.1.max(hi[l]), out.2 + n[l] as usize);
    }
    for &v in it.remainder() {
        if v.is_finite() {
            out = (out.0.min(v), out.1.max(v), out.2 + 1);
        }
    }
    out
}

/// Float histogram equalisation for images of a fixed size; owns its scratch.
#[derive(Debug, Clone)]
pub struct HistEq {
    idx: Vec<u32>,
    hist: Vec<Vec<u32>>,
    cum: Vec<f32>,
}

impl HistEq {
    /// For images of `width × height` pixels (the fast paths need no per-pixel
    /// scratch, so the size only documents the use).
    pub fn new(width: usize, height: usize) -> Self {
        let _ = (width, height);
        Self {
            // The sort index of the reference path only: allocated by its first call
            // (the fast paths never read it; one grid-sized u32 plane less at run time).
            idx: Vec::new(),
            hist: vec![vec![0u32; BINS + 1]; PARTS],
            cum: vec![0.0; BINS + 1],
        }
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.idx.capacity() * 4
            + self.hist.iter().map(|h| h.capacity() * 4).sum::<usize>()
            + self.cum.capacity() * 4
    }

    /// Equalises `src` into `dst` (values in [0, 1]; NaN where `src` is not finite); fast.
    pub fn process(&mut self, src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
        self.process_fill(src, dst, f32::NAN)
    }

    /// [`Self::process`], writing `hole` instead of NaN where `src` is not finite (e.g.
    /// mid-grey 0.5 for a median that is not NaN-aware), which saves a pass.
    pub fn process_fill(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
        hole: f32,
    ) -> Result<(), CoreError> {
        check_same_size("HistEq src/dst", src, dst)?;
        let s = src.as_slice();
        let (lo, hi, n) = s.par_chunks(CHUNK).map(finite_range).reduce(
            || (f32::INFINITY, f32::NEG_INFINITY, 0),
            |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 + b.2),
        );
        let d = dst.as_mut_slice();
        if n == 0 || lo == hi {
            let mid = if n > 1 { 0.5 } else { 0.0 };
            d.par_chunks_mut(CHUNK)
                .zip(s.par_chunks(CHUNK))
                .for_each(|(d, s)| {
                    for (d, &v) in d.iter_mut().zip(s) {
                        *d = if v.is_finite() { mid } else { hole };
                    }
                });
            return Ok(());
        }
        // f32 throughout (measured faster than f64 here); the same `bin` is used to
        // build the histogram and to read it, so rounding cannot put a pixel in a bin it
        // was not counted in. Ranks ≤ 2^24 are exact in f32.
        let scale = (BINS as f64 / (hi as f64 - lo as f64)) as f32;
        let top = BINS as f32 - 0.5;
        // Clamp as two selects (one minss/maxss each; `f32::clamp`, `max`, `min` carry
        // NaN handling), and the bin index by the 1.5·2^23 magic-number rounding
        // (`round(x − ½)`, branch-free) instead of a saturating float → int cast
        // (fewer instructions per pixel: callgrind, docs/bench.md). Monotone; the same
        // `place` counts a pixel and reads it back, so it is always read from the bin it
        // was counted in. A NaN input gives bin 0; callers mask non-finite pixels. The bin and the
        // fraction inside it come out of the same magic-number sum (the bin's left
        // edge as a float, no int → float conversion), in u32/f32 lanes so the lane
        // loops vectorise (usize lanes did not: no 64-bit SIMD arithmetic in SSE2).
        let place = move |v: f32| -> (u32, f32) {
            let x = (v - lo) * scale;
            let x = if x > 0.0 { x } else { 0.0 };
            let x = if x < top { x } else { top };
            let m = (x - 0.5) + MAGIC;
            (m.to_bits().wrapping_sub(MAGIC.to_bits()), x - (m - MAGIC))
        };
        // Partial histograms over halves of the image, in parallel, then summed.
        cumulative_histogram(&mut self.hist, s, |v| place(v).0 as usize);
        // The cumulative counts as floats once (65 537 conversions instead of two per
        // pixel; exact: counts ≤ 2^24).
        for (c, &h) in self.cum.iter_mut().zip(self.hist[0].iter()) {
            *c = h as f32;
        }
        let Ok(cum) = <&[f32; BINS + 1]>::try_from(self.cum.as_slice()) else {
            return Err(CoreError::SizeMismatch {
                what: "HistEq cumulative histogram",
                expected_w: BINS + 1,
                expected_h: 1,
                got_w: self.cum.len(),
                got_h: 1,
            });
        };
        let inv = 1.0 / (n - 1) as f32;
        d.par_chunks_mut(CHUNK)
            .zip(s.par_chunks(CHUNK))
            .for_each(|(d, s)| rank_chunk(d, s, cum, &place, inv, hole));
        Ok(())
    }

    /// Equalises `src` into `dst` exactly (sorting; the reference).
    pub fn process_reference(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        check_same_size("HistEq src/dst", src, dst)?;
        let s = src.as_slice();
        // Allocates on the first call (the reference is not on the frame path).
        self.idx.clear();
        self.idx.reserve(s.len());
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

    /// 16-bit equalisation: `round((cdf(v) − cdf_min) / (n − cdf_min) · 65535)`; an
    /// image of one level is copied unchanged.
    pub fn equalize_u16(
        &mut self,
        src: &Image<u16>,
        dst: &mut Image<u16>,
    ) -> Result<(), CoreError> {
        check_same_size("HistEq::equalize_u16 src/dst", src, dst)?;
        let s = src.as_slice();
        let h = &mut self.hist[0][..1 << 16];
        h.fill(0);
        for &v in s {
            h[v as usize] += 1;
        }
        let n = s.len() as u64;
        let first = h.iter().position(|&c| c > 0);
        let Some(first) = first else { return Ok(()) };
        if h[first] as u64 == n {
            dst.as_mut_slice().copy_from_slice(s);
            return Ok(());
        }
        // h → the output level for each input level.
        let cmin = h[first] as u64;
        let scale = 65535.0 / (n - cmin) as f64;
        let mut acc = 0u64;
        for c in h.iter_mut() {
            acc += *c as u64;
            *c = ((acc.saturating_sub(cmin)) as f64 * scale).round() as u32;
        }
        let h = &*h;
        dst.as_mut_slice()
            .par_chunks_mut(CHUNK)
            .zip(s.par_chunks(CHUNK))
            .for_each(|(d, s)| {
                for (d, &v) in d.iter_mut().zip(s) {
                    *d = h[v as usize].min(65535) as u16;
                }
            });
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use irfront_testkit::rng::{Generator, XorShift64};

    #[test]
    fn monotone_and_unit_range() {
        let src = Image::from_vec(4, 1, vec![10.0, -1.0, f32::NAN, 3.0]).unwrap();
        let mut dst = Image::new(4, 1, 0.0);
        let mut he = HistEq::new(4, 1);
        for fast in [false, true] {
            if fast {
                he.process(&src, &mut dst).unwrap();
            } else {
                he.process_reference(&src, &mut dst).unwrap();
            }
            assert_eq!(dst.get(1, 0), 0.0);
            assert_eq!(dst.get(3, 0), 0.5);
            assert_eq!(dst.get(0, 0), 1.0);
            assert!(dst.get(2, 0).is_nan());
        }
    }

    #[test]
    fn fast_close_to_exact() {
        let (w, h) = (300, 200);
        let mut rng = XorShift64::new(99);
        let data: Vec<f32> = (0..w * h)
            .map(|i| {
                let u = rng.uniform_f32();
                match i % 97 {
                    0 => f32::NAN,
                    1 => 1000.0,                    // outliers stretch the range
                    2..=40 => 5.0 + 0.5 * u,        // a peak (≈130 bins wide)
                    _ => u * 30.0 + (i % 7) as f32, // ties
                }
            })
            .collect();
        let src = Image::from_vec(w, h, data).unwrap();
        let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        let mut he = HistEq::new(w, h);
        he.process(&src, &mut a).unwrap();
        he.process_reference(&src, &mut b).unwrap();
        let mut worst = 0.0f32;
        for (x, y) in a.as_slice().iter().zip(b.as_slice()) {
            assert_eq!(x.is_nan(), y.is_nan());
            if !x.is_nan() {
                worst = worst.max((x - y).abs());
            }
        }
        eprintln!("peaked: worst {worst}");
        assert!(worst < 5e-3, "worst {worst}");
    }

    /// A smooth (noise-like) image with holes, as the front grid images are (values
    /// spread over the range: ≤ 2 % of the pixels in any 1/1024 of it): the worst
    /// pixel is within 1e-4; the fill variant writes the hole value and the same ranks.
    #[test]
    fn fast_close_to_exact_smooth_and_fill() {
        let (w, h) = (257, 190);
        let mut rng = XorShift64::new(7);
        let data: Vec<f32> = (0..w * h)
            .map(|i| {
                let mut u = 0.0f32;
                for _ in 0..4 {
                    u += rng.uniform_f32();
                }
                if i % 53 == 0 {
                    f32::NAN
                } else {
                    0.02 * (u - 2.0) + 1e-4 * (i % w) as f32
                }
            })
            .collect();
        let src = Image::from_vec(w, h, data).unwrap();
        let (mut a, mut b, mut c) = (
            Image::new(w, h, 0.0),
            Image::new(w, h, 0.0),
            Image::new(w, h, 0.0),
        );
        let mut he = HistEq::new(w, h);
        he.process(&src, &mut a).unwrap();
        he.process_fill(&src, &mut c, 0.5).unwrap();
        he.process_reference(&src, &mut b).unwrap();
        let mut worst = 0.0f32;
        for ((x, y), z) in a.as_slice().iter().zip(b.as_slice()).zip(c.as_slice()) {
            assert_eq!(x.is_nan(), y.is_nan());
            if x.is_nan() {
                assert_eq!(*z, 0.5);
            } else {
                assert_eq!(x, z);
                worst = worst.max((x - y).abs());
            }
        }
        eprintln!("smooth: worst {worst}");
        assert!(worst < 1e-4, "worst {worst}");
    }

    #[test]
    fn u16_equalisation() {
        let src = Image::from_vec(4, 1, vec![100u16, 100, 200, 50000]).unwrap();
        let mut dst = Image::new(4, 1, 0u16);
        let mut he = HistEq::new(4, 1);
        he.equalize_u16(&src, &mut dst).unwrap();
        assert_eq!(dst.as_slice(), &[0, 0, 32768, 65535]);
        let c = Image::new(3, 3, 7u16);
        he.equalize_u16(&c, &mut Image::new(3, 3, 0)).unwrap();
    }
}
