//! Histogram equalisation.
//!
//! On floats the output is the empirical CDF of the input (ties share their mid-rank),
//! in [0, 1]; non-finite pixels are ignored and come out as NaN (or a given fill value,
//! [`HistEq::process_fill`]). Full float precision, not an 8-bit or 16-bit quantisation
//! of the input:
//! - [`HistEq::process_reference`]: exact, by sorting an index (the definition).
//! - [`HistEq::process`]: a two-level *adaptive* binned rank. Pass 1: finite range.
//!   Pass 2: a coarse histogram of [`COARSE_BINS`] bins over [min, max]. Each coarse
//!   bin is then split into sub-bins in proportion to its occupancy (at least one; about
//!   [`FINE_BINS`] in all), so every fine bin holds about `n / FINE_BINS` pixels whatever
//!   the shape of the histogram (peaks, outliers stretching the range). Pass 3: the
//!   fine histogram. Pass 4: the rank of a pixel is its fine bin's cumulative count plus
//!   linear interpolation inside the bin. The same f32 arithmetic places a pixel in pass
//!   3 and pass 4, so a pixel is always read from the bin it was counted in.
//!
//!   **Precision.** The error against the exact rank is at most the occupancy of the
//!   pixel's fine bin over `n − 1`, and only where the density changes inside that
//!   bin: with about `n / FINE_BINS` pixels per fine bin that is ≲ 1/16384 ≈ 6e-5 for
//!   any histogram whose coarse bins (1/1024 of the range) are not themselves a single
//!   spike; measured < 2e-4 worst-pixel in the test with 40 % of the pixels in a peak
//!   1/2000 of the range wide and outliers (the former single-level 65 536-bin version
//!   was < 5e-3 there). Monotone in the input. Ties (equal values) get equal ranks.
//!
//!   **Speed.** Both histograms are small (4 KiB coarse ×4 interleaved copies, 68 KiB
//!   fine ×2 copies: L1/L2-resident; interleaving breaks the store-to-load chains of
//!   runs of equal bins on spatially smooth images), built in [`PARTS`] slices in
//!   parallel and summed. Measured on the rig's 1649×813 grid image (`irfront-bench`,
//!   rows `front: equalise`): see `docs/pipeline.md`, Front.
//!
//! [`HistEq::equalize_u16`] is the classic integer equalisation (OpenCV's
//! `equalizeHist` formula, 16 bits) for the human-readable image.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Bins of the coarse histogram (level 1).
pub const COARSE_BINS: usize = 1024;
/// Target total of fine bins (level 2); the allocation adds at most one per coarse bin.
pub const FINE_BINS: usize = 16384;
/// Size of a fine histogram (the target plus the one-per-coarse-bin slack, plus the
/// end slot of the prefix sum).
const FINE_LEN: usize = FINE_BINS + COARSE_BINS + 1;
/// Interleaved copies of the coarse histogram per part.
const COARSE_COPIES: usize = 4;
/// Interleaved copies of the fine histogram per part.
const FINE_COPIES: usize = 2;
/// Slices of the image whose partial histograms are built in parallel.
pub const PARTS: usize = 4;
/// Pixels per rayon task in the element-wise passes.
const CHUNK: usize = 1 << 14;

/// `(min, max, count)` of the finite values, in 8 lanes so it vectorises.
fn finite_range(c: &[f32]) -> (f32, f32, usize) {
    let (mut lo, mut hi, mut n) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8], [0u32; 8]);
    let mut it = c.chunks_exact(8);
    for v in &mut it {
        for l in 0..8 {
            let f = v[l].is_finite();
            lo[l] = if f && v[l] < lo[l] { v[l] } else { lo[l] };
            hi[l] = if f && v[l] > hi[l] { v[l] } else { hi[l] };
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

/// Where a value falls: coarse bin position, and per coarse bin the first fine bin and
/// the number of fine bins.
#[derive(Clone, Copy)]
struct Binning<'a> {
    lo: f32,
    scale: f32,
    top: f32,
    off: &'a [u32],
    sub: &'a [f32],
}

impl Binning<'_> {
    /// `(fine bin, position inside it in [0, 1))` of a finite value.
    #[inline(always)]
    fn place(&self, v: f32) -> (usize, f32) {
        let b = ((v - self.lo) * self.scale).clamp(0.0, self.top);
        let k = b as i32 as usize;
        let s = self.sub[k];
        let f = (b - k as f32) * s;
        let j = (f as i32 as f32).min(s - 1.0);
        (self.off[k] as usize + j as usize, f - j)
    }

    /// Coarse bin of a finite value.
    #[inline(always)]
    fn coarse(&self, v: f32) -> usize {
        ((v - self.lo) * self.scale).clamp(0.0, self.top) as i32 as usize
    }
}

/// Float histogram equalisation for images of a fixed size; owns its scratch.
#[derive(Debug, Clone)]
pub struct HistEq {
    idx: Vec<u32>,
    /// Coarse partial histograms: `PARTS × COARSE_COPIES × COARSE_BINS`.
    coarse: Vec<u32>,
    /// Fine partial histograms: `PARTS × FINE_COPIES × FINE_LEN`; part 0 copy 0 ends as
    /// the exclusive prefix sums.
    fine: Vec<u32>,
    /// First fine bin of each coarse bin.
    off: Vec<u32>,
    /// Fine bins of each coarse bin (f32, ≥ 1).
    sub: Vec<f32>,
    /// `equalize_u16` level map.
    lut: Vec<u32>,
}

impl HistEq {
    /// For images of `width × height` pixels.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            idx: Vec::with_capacity(width * height),
            coarse: vec![0; PARTS * COARSE_COPIES * COARSE_BINS],
            fine: vec![0; PARTS * FINE_COPIES * FINE_LEN],
            off: vec![0; COARSE_BINS],
            sub: vec![1.0; COARSE_BINS],
            lut: vec![0; 1 << 16],
        }
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        4 * (self.idx.capacity()
            + self.coarse.capacity()
            + self.fine.capacity()
            + self.off.capacity()
            + self.sub.capacity()
            + self.lut.capacity())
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
        // f32 throughout; ranks ≤ 2^24 are exact in f32.
        let scale = (COARSE_BINS as f64 / (hi as f64 - lo as f64)) as f32;
        // The maximum lands mid-bin (as in the single-level version): a group of ties at
        // the maximum (saturated or clamped data) then gets its mid-rank when it has the
        // last bin to itself.
        let top = COARSE_BINS as f32 - 0.5;
        let part = s.len().div_ceil(PARTS).max(1);
        // Pass 2: coarse histogram, COARSE_COPIES interleaved copies per part.
        {
            let bins = Binning {
                lo,
                scale,
                top,
                off: &self.off,
                sub: &self.sub,
            };
            self.coarse
                .par_chunks_mut(COARSE_COPIES * COARSE_BINS)
                .zip(s.par_chunks(part))
                .for_each(|(h, p)| {
                    h.fill(0);
                    let mut it = p.chunks_exact(COARSE_COPIES);
                    for q in &mut it {
                        for (c, &v) in q.iter().enumerate() {
                            if v.is_finite() {
                                h[c * COARSE_BINS + bins.coarse(v)] += 1;
                            }
                        }
                    }
                    for &v in it.remainder() {
                        if v.is_finite() {
                            h[bins.coarse(v)] += 1;
                        }
                    }
                });
        }
        // Fine allocation: ⌈count · FINE_BINS / n⌉ sub-bins per occupied coarse bin.
        let per = FINE_BINS as f64 / n as f64;
        let mut acc = 0u32;
        for k in 0..COARSE_BINS {
            let mut c = 0u32;
            for p in 0..PARTS * COARSE_COPIES {
                c += self.coarse[p * COARSE_BINS + k];
            }
            let m = ((c as f64 * per).ceil() as u32).max(1);
            self.off[k] = acc;
            self.sub[k] = m as f32;
            acc += m;
        }
        debug_assert!((acc as usize) < FINE_LEN);
        let bins = Binning {
            lo,
            scale,
            top,
            off: &self.off,
            sub: &self.sub,
        };
        // Pass 3: fine histogram.
        self.fine
            .par_chunks_mut(FINE_COPIES * FINE_LEN)
            .zip(s.par_chunks(part))
            .for_each(|(h, p)| {
                h.fill(0);
                let mut it = p.chunks_exact(FINE_COPIES);
                for q in &mut it {
                    for (c, &v) in q.iter().enumerate() {
                        if v.is_finite() {
                            h[c * FINE_LEN + bins.place(v).0] += 1;
                        }
                    }
                }
                for &v in it.remainder() {
                    if v.is_finite() {
                        h[bins.place(v).0] += 1;
                    }
                }
            });
        // Sum the partials into part 0 copy 0, then exclusive prefix sums (the total in
        // the slot after the last bin).
        let (cum, rest) = self.fine.split_at_mut(FINE_LEN);
        for hk in rest.chunks_exact(FINE_LEN) {
            for (a, &b) in cum.iter_mut().zip(hk) {
                *a += b;
            }
        }
        let mut acc = 0u32;
        for c in cum.iter_mut() {
            let v = *c;
            *c = acc;
            acc += v;
        }
        let cum = &*cum;
        let inv = 1.0 / (n - 1) as f32;
        // Pass 4: ranks.
        d.par_chunks_mut(CHUNK)
            .zip(s.par_chunks(CHUNK))
            .for_each(|(d, s)| {
                for (d, &v) in d.iter_mut().zip(s) {
                    *d = if v.is_finite() {
                        let (j, f) = bins.place(v);
                        let (c0, c1) = (cum[j] as f32, cum[j + 1] as f32);
                        let r = (c0 + f * (c1 - c0) - 0.5).max(c0).min(c1 - 1.0);
                        r * inv
                    } else {
                        hole
                    };
                }
            });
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

    /// 16-bit equalisation: `round((cdf(v) − cdf_min) / (n − cdf_min) · 65535)`; an
    /// image of one level is copied unchanged.
    pub fn equalize_u16(
        &mut self,
        src: &Image<u16>,
        dst: &mut Image<u16>,
    ) -> Result<(), CoreError> {
        check_same_size("HistEq::equalize_u16 src/dst", src, dst)?;
        let s = src.as_slice();
        let h = &mut self.lut[..];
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
        let mut s = 99u64;
        let data: Vec<f32> = (0..w * h)
            .map(|i| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let u = (s >> 40) as f32 / (1u64 << 24) as f32;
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
        assert!(worst < 3e-4, "worst {worst}");
    }

    /// A smooth (noise-like) image with holes, as the front grid images are: the
    /// adaptive bins keep the worst pixel within ~1/FINE_BINS; the fill variant writes
    /// the hole value and the same ranks.
    #[test]
    fn fast_close_to_exact_smooth_and_fill() {
        let (w, h) = (257, 190);
        let mut s = 7u64;
        let data: Vec<f32> = (0..w * h)
            .map(|i| {
                let mut u = 0.0f32;
                for _ in 0..4 {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    u += (s >> 40) as f32 / (1u64 << 24) as f32;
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
        assert!(worst < 1.5 / FINE_BINS as f32, "worst {worst}");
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
