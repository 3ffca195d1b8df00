//! Direct separable Gaussian for small σ: the exact 3σ-truncated kernel, edge pixels
//! replicated, rows in parallel. Below [`FIR_MAX_SIGMA`] this is both exact and faster
//! than the recursive filter (whose cost does not shrink with σ and whose error grows
//! as σ falls: 3 % of the range at σ = 1).
//!
//! [`fir_masked`] is the small-σ normalised convolution `Σk·(v·m) / Σk·m` (the one
//! implementation behind `GaussianBlur::process_masked` and `front::MaskedBlur`): **one**
//! row-parallel pass, no scratch images. Per output row and per block of 256 columns
//! on the stack: the vertical taps, then the horizontal taps, both as shifted-slice
//! loops that vectorise. A row whose vertical window holds no hole (per-row flags,
//! [`row_holes`]) is a plain blur of the values (`Plain`: one accumulator, symmetric
//! taps paired); only rows near holes do the normalised convolution (`Masked`: value
//! and weight accumulators, a division). Both are one generic row function
//! (`direct_row`) over a per-row tap policy (`RowTaps`), monomorphised per policy; for
//! rows near holes it gives the former separate row function's results bit for bit in
//! fewer instructions. One pass replaces four (mask split, H, V, divide). The measured
//! times and instruction counts are in docs/bench.md ("Figures moved from source
//! comments").

use rayon::prelude::*;

use crate::image::Image;

use super::dispatch::{Detected, Isa};
use super::gaussian::MASK_MIN_WEIGHT;

/// Largest σ (px) served by the direct path.
pub const FIR_MAX_SIGMA: f32 = 3.0;

/// Rows per rayon task (≈ 8 k pixels at 1024 wide).
const ROWS_PER_TASK: usize = 8;

/// Horizontal pass: each row of `src` (`w` wide) convolved with `kernel` into `tmp`.
pub fn fir_horizontal(src: &[f32], w: usize, kernel: &[f32], tmp: &mut [f32]) {
    let r = kernel.len() / 2;
    tmp.par_chunks_mut(w * ROWS_PER_TASK)
        .zip(src.par_chunks(w * ROWS_PER_TASK))
        .for_each(|(t, s)| {
            for (trow, srow) in t.chunks_mut(w).zip(s.chunks(w)) {
                horizontal_row(srow, kernel, r, trow);
            }
        });
}

/// Vertical pass: columns of `tmp` (`w × h`) convolved with `kernel` into `dst`, row by
/// row (each output row is a weighted sum of whole input rows, which vectorises). The
/// kernel is symmetric, so mirrored rows are added first: `k0·t0 + Σ kj·(t−j + t+j)`,
/// half the multiplies and passes over the output row.
pub fn fir_vertical(tmp: &[f32], w: usize, h: usize, kernel: &[f32], dst: &mut [f32]) {
    let r = kernel.len() / 2;
    let row = |y: isize| {
        let yy = y.clamp(0, h as isize - 1) as usize;
        &tmp[yy * w..(yy + 1) * w]
    };
    dst.par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(ci, d)| {
            for (k, drow) in d.chunks_mut(w).enumerate() {
                let y = (ci * ROWS_PER_TASK + k) as isize;
                let k0 = kernel[r];
                for (o, &t) in drow.iter_mut().zip(row(y)) {
                    *o = k0 * t;
                }
                for j in 1..=r {
                    let kj = kernel[r + j];
                    let (a, b) = (row(y - j as isize), row(y + j as isize));
                    for ((o, &ta), &tb) in drow.iter_mut().zip(a).zip(b) {
                        *o += kj * (ta + tb);
                    }
                }
            }
        });
}

/// One row: the interior as mirrored-tap sweeps over whole slices (vectorised across
/// x), the `r` pixels at each end with replicated edges. (The previous per-pixel dot
/// product was a sequential float reduction per output and did not vectorise; its time
/// beside `cv2.GaussianBlur` is in docs/bench.md.)
fn horizontal_row(src: &[f32], kernel: &[f32], r: usize, out: &mut [f32]) {
    let w = src.len();
    let at = |x: isize| src[x.clamp(0, w as isize - 1) as usize];
    let edge = |x: usize| {
        let mut acc = 0.0;
        for (k, &kv) in kernel.iter().enumerate() {
            acc += kv * at(x as isize + k as isize - r as isize);
        }
        acc
    };
    if w <= 2 * r {
        for (x, o) in out.iter_mut().enumerate() {
            *o = edge(x);
        }
        return;
    }
    let n = w - 2 * r;
    let inner = &mut out[r..r + n];
    let k0 = kernel[r];
    for (o, &s) in inner.iter_mut().zip(&src[r..r + n]) {
        *o = k0 * s;
    }
    for j in 1..=r {
        let kj = kernel[r + j];
        let (a, b) = (&src[r - j..r - j + n], &src[r + j..r + j + n]);
        for ((o, &sa), &sb) in inner.iter_mut().zip(a).zip(b) {
            *o += kj * (sa + sb);
        }
    }
    for x in (0..r).chain(w - r..w) {
        out[x] = edge(x);
    }
}

/// Column pixels per stack block of [`fir_masked`].
const BLOCK: usize = 256;
/// Largest kernel radius of [`fir_masked`] (`⌈3 · FIR_MAX_SIGMA⌉`).
const MAX_R: usize = 9;
/// Accumulator length of a block: the block and `MAX_R` edge columns each side.
const ACC: usize = BLOCK + 2 * MAX_R;

/// `true` where row `y` of `img` holds a non-finite pixel.
pub fn row_holes(img: &Image<f32>, holes: &mut [bool]) {
    let w = img.width();
    if w == 0 {
        holes.fill(false);
        return;
    }
    holes
        .par_chunks_mut(ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, hs)| {
            for (k, hv) in hs.iter_mut().enumerate() {
                *hv = !img
                    .row(c * ROWS_PER_TASK + k)
                    .iter()
                    .fold(true, |a, v| a & v.is_finite());
            }
        });
}

/// Normalised convolution with the (odd, symmetric, unit-sum) `kernel` of radius ≤
/// `MAX_R` (9), edges replicated: `dst = Σk·(v·m) / Σk·m` with `m` = finiteness of `mask`
/// and `v` = `src` (only read where `m`); NaN where the weight is below
/// [`MASK_MIN_WEIGHT`] or (with `keep_holes`) where `mask` is not finite. `holes[y]`
/// must be `true` where row `y` of `mask` holds a non-finite pixel ([`row_holes`]):
/// rows whose whole vertical window is hole-free take the plain blur of `src`. All
/// images `dst`'s size, `holes` its height (the caller checks).
pub fn fir_masked(
    src: &Image<f32>,
    mask: &Image<f32>,
    holes: &[bool],
    kernel: &[f32],
    keep_holes: bool,
    dst: &mut Image<f32>,
) {
    fir_masked_with(Isa::detect(), src, mask, holes, kernel, keep_holes, dst);
}

/// [`fir_masked`] with the row code compiled for `isa` (every copy gives the same
/// bits; session 7: the AVX copies, 8 / 16 lanes, replaced the SSE2 one by default).
fn fir_masked_with(
    isa: Detected,
    src: &Image<f32>,
    mask: &Image<f32>,
    holes: &[bool],
    kernel: &[f32],
    keep_holes: bool,
    dst: &mut Image<f32>,
) {
    let (w, h) = dst.size();
    if w == 0 || h == 0 {
        return;
    }
    let k = kernel;
    let r = k.len() / 2;
    debug_assert!(r <= MAX_R);
    dst.as_mut_slice()
        .par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, rows)| {
            for (y, o) in (c * ROWS_PER_TASK..).zip(rows.chunks_mut(w)) {
                let win = &holes[y.saturating_sub(r)..(y + r + 1).min(h)];
                if win.iter().any(|&b| b) {
                    let taps = Masked {
                        src,
                        mask,
                        y,
                        k,
                        keep_holes,
                    };
                    direct_row_with(isa, &taps, r, o);
                } else {
                    // The window's 2r + 1 rows, clamped (the rest unused).
                    let mut rows: [&[f32]; 2 * MAX_R + 1] = [&[]; 2 * MAX_R + 1];
                    for (t, row) in rows[..=2 * r].iter_mut().enumerate() {
                        *row = src.row((y + t).saturating_sub(r).min(h - 1));
                    }
                    direct_row_with(isa, &Plain { rows, k }, r, o);
                }
            }
        });
}

/// What one output row of [`fir_masked`] reads and sums, per column block: the
/// vertical taps into the block's accumulators, then the horizontal taps into the
/// output. [`direct_row`] owns the block geometry and the edge replication.
trait RowTaps {
    /// The accumulators of one block (each [`ACC`] long, edge columns included).
    type Acc;
    /// Fresh accumulators.
    fn acc() -> Self::Acc;
    /// Vertical taps of columns `a..b` into `acc[lead..lead + b - a]` of each lane.
    fn vertical(&self, a: usize, b: usize, lead: usize, acc: &mut Self::Acc);
    /// Edge replication of each lane ([`replicate`]).
    fn replicate(acc: &mut Self::Acc, lead: usize, n: usize, len: usize);
    /// Horizontal taps of the block at `x0` from `acc` into `o` (the block's output).
    fn horizontal(&self, acc: &mut Self::Acc, x0: usize, o: &mut [f32]);
}

/// One output row of [`fir_masked`]: per block of [`BLOCK`] columns, the vertical
/// taps over the block and `r` columns each side (fewer at the image edges, which are
/// then replicated), then the horizontal taps.
fn direct_row<T: RowTaps>(taps: &T, r: usize, o: &mut [f32]) {
    direct_row_body(taps, r, o);
}

/// [`direct_row`] compiled with AVX2 + FMA (8 f32 lanes; no FMA contraction, so the
/// same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn direct_row_avx2<T: RowTaps>(taps: &T, r: usize, o: &mut [f32]) {
    direct_row_body(taps, r, o);
}

/// [`direct_row`] compiled with AVX-512 F/BW (16 f32 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
fn direct_row_avx512<T: RowTaps>(taps: &T, r: usize, o: &mut [f32]) {
    direct_row_body(taps, r, o);
}

/// [`direct_row`] with the chosen instruction set's copy of the code.
#[allow(unsafe_code)]
#[inline]
fn direct_row_with<T: RowTaps>(isa: Detected, taps: &T, r: usize, o: &mut [f32]) {
    match isa.isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: a `Detected` of `Avx2` is only made by `Isa::check` after
            // `is_x86_feature_detected!` found avx2 and fma, all this copy enables.
            unsafe { direct_row_avx2(taps, r, o) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: a `Detected` of `Avx512` is only made by `Isa::check` after
            // avx512f, avx512bw, avx2 and fma were detected, all this copy enables.
            unsafe { direct_row_avx512(taps, r, o) }
        }
        _ => direct_row(taps, r, o),
    }
}

/// The body of [`direct_row`] and its ISA copies.
#[inline(always)]
fn direct_row_body<T: RowTaps>(taps: &T, r: usize, o: &mut [f32]) {
    let w = o.len();
    let mut acc = T::acc();
    let mut x0 = 0;
    while x0 < w {
        let nb = BLOCK.min(w - x0);
        let a = x0.saturating_sub(r);
        let b = (x0 + nb + r).min(w);
        let lead = r - (x0 - a);
        taps.vertical(a, b, lead, &mut acc);
        T::replicate(&mut acc, lead, b - a, nb + 2 * r);
        taps.horizontal(&mut acc, x0, &mut o[x0..x0 + nb]);
        x0 += nb;
    }
}

/// Edge replication inside a block: `acc[..lead]` and `acc[lead + n..len]` copy the
/// nearest computed column (the image edge).
#[inline]
fn replicate(acc: &mut [f32], lead: usize, n: usize, len: usize) {
    let (first, last) = (acc[lead], acc[lead + n - 1]);
    acc[..lead].fill(first);
    acc[lead + n..len].fill(last);
}

/// `d = k[r]·s(r) + Σ_{t<r} k[t]·(s(t) + s(2r − t))`: the symmetric kernel with
/// mirrored taps added first (half the multiplies and passes over `d`).
#[inline(always)]
fn symmetric_taps<'a>(d: &mut [f32], k: &[f32], s: impl Fn(usize) -> &'a [f32]) {
    let r = k.len() / 2;
    for (d, &m) in d.iter_mut().zip(s(r)) {
        *d = k[r] * m;
    }
    for (t, &kt) in k[..r].iter().enumerate() {
        let (p, q) = (s(t), s(2 * r - t));
        for ((d, &p), &q) in d.iter_mut().zip(p).zip(q) {
            *d += kt * (p + q);
        }
    }
}

/// `(dv, dm) = Σ_t f(k[t], s(t))` tap by tap, `f` giving one tap's (value, weight)
/// terms from its two source columns.
#[inline(always)]
fn weighted_taps<'a>(
    dv: &mut [f32],
    dm: &mut [f32],
    k: &[f32],
    s: impl Fn(usize) -> (&'a [f32], &'a [f32]),
    f: impl Fn(f32, f32, f32) -> (f32, f32),
) {
    dv.fill(0.0);
    dm.fill(0.0);
    for (t, &kt) in k.iter().enumerate() {
        let (sv, sm) = s(t);
        for (((dv, dm), &v), &m) in dv.iter_mut().zip(dm.iter_mut()).zip(sv).zip(sm) {
            let (tv, tm) = f(kt, v, m);
            *dv += tv;
            *dm += tm;
        }
    }
}

/// A row whose vertical window holds no hole: the plain separable blur of `rows` (the
/// window, clamped at the image edges).
struct Plain<'a> {
    rows: [&'a [f32]; 2 * MAX_R + 1],
    k: &'a [f32],
}

impl RowTaps for Plain<'_> {
    type Acc = [f32; ACC];

    fn acc() -> Self::Acc {
        [0.0; ACC]
    }

    #[inline(always)]
    fn vertical(&self, a: usize, b: usize, lead: usize, acc: &mut Self::Acc) {
        symmetric_taps(&mut acc[lead..lead + b - a], self.k, |t| {
            &self.rows[t][a..b]
        });
    }

    #[inline(always)]
    fn replicate(acc: &mut Self::Acc, lead: usize, n: usize, len: usize) {
        replicate(acc, lead, n, len);
    }

    #[inline(always)]
    fn horizontal(&self, acc: &mut Self::Acc, _x0: usize, o: &mut [f32]) {
        let (nb, acc): (usize, &[f32; ACC]) = (o.len(), acc);
        symmetric_taps(o, self.k, |t| &acc[t..t + nb]);
    }
}

/// A row near holes: the normalised convolution of row `y`.
struct Masked<'a> {
    src: &'a Image<f32>,
    mask: &'a Image<f32>,
    y: usize,
    k: &'a [f32],
    keep_holes: bool,
}

/// The accumulators of a [`Masked`] block: vertical (value, weight) with edge columns,
/// horizontal (value, weight).
struct MaskedAcc {
    v: [f32; ACC],
    m: [f32; ACC],
    hv: [f32; BLOCK],
    hm: [f32; BLOCK],
}

impl RowTaps for Masked<'_> {
    type Acc = MaskedAcc;

    fn acc() -> Self::Acc {
        MaskedAcc {
            v: [0.0; ACC],
            m: [0.0; ACC],
            hv: [0.0; BLOCK],
            hm: [0.0; BLOCK],
        }
    }

    #[inline(always)]
    fn vertical(&self, a: usize, b: usize, lead: usize, acc: &mut Self::Acc) {
        let (y, k, r) = (self.y, self.k, self.k.len() / 2);
        let h = self.src.height();
        let n = b - a;
        weighted_taps(
            &mut acc.v[lead..lead + n],
            &mut acc.m[lead..lead + n],
            k,
            |t| {
                let yy = (y + t).saturating_sub(r).min(h - 1);
                (&self.src.row(yy)[a..b], &self.mask.row(yy)[a..b])
            },
            |kt, v, m| {
                let ok = m.is_finite();
                (if ok { kt * v } else { 0.0 }, if ok { kt } else { 0.0 })
            },
        );
    }

    #[inline(always)]
    fn replicate(acc: &mut Self::Acc, lead: usize, n: usize, len: usize) {
        replicate(&mut acc.v, lead, n, len);
        replicate(&mut acc.m, lead, n, len);
    }

    #[inline(always)]
    fn horizontal(&self, acc: &mut Self::Acc, x0: usize, o: &mut [f32]) {
        let nb = o.len();
        let (v, m) = (&acc.v, &acc.m);
        let (hv, hm) = (&mut acc.hv[..nb], &mut acc.hm[..nb]);
        weighted_taps(
            hv,
            hm,
            self.k,
            |t| (&v[t..t + nb], &m[t..t + nb]),
            |kt, p, q| (kt * p, kt * q),
        );
        let g = &self.mask.row(self.y)[x0..x0 + nb];
        for (((d, &v), &m), &g) in o.iter_mut().zip(hv.iter()).zip(hm.iter()).zip(g) {
            *d = if m < MASK_MIN_WEIGHT || (self.keep_holes && !g.is_finite()) {
                f32::NAN
            } else {
                v / m
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_testkit::rng::{Generator, Lcg};

    /// Every compiled copy of the row code gives the scalar copy's bits, on rows far
    /// from holes (plain blur) and near them (normalised), holes kept or filled, with
    /// a width that is not a multiple of the block or of any lane count.
    #[test]
    fn every_isa_gives_the_same_bits() {
        let (w, h) = (301, 57);
        let mut rng = Lcg::new(5);
        let mut src = Image::new(w, h, 0.0f32);
        for v in src.as_mut_slice() {
            *v = rng.uniform_f32() * 4.0 - 1.0;
        }
        let mut mask = src.clone();
        for _ in 0..40 {
            let (x, y) = (
                rng.uniform_f32() * w as f32,
                rng.uniform_f32() * (h / 2) as f32,
            );
            mask.set((x as usize).min(w - 1), (y as usize).min(h - 1), f32::NAN);
        }
        let mut holes = vec![false; h];
        row_holes(&mask, &mut holes);
        assert!(holes.iter().any(|&b| b) && holes.iter().any(|&b| !b));
        let sigma = 1.2f32;
        let r = (3.0 * sigma).ceil() as usize;
        let mut k: Vec<f32> = (0..=2 * r)
            .map(|i| (-((i as f32 - r as f32).powi(2)) / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f32 = k.iter().sum();
        k.iter_mut().for_each(|v| *v /= sum);
        let scalar = Isa::Scalar.check().expect("scalar always runs");
        for keep in [false, true] {
            let mut want = Image::new(w, h, 0.0f32);
            fir_masked_with(scalar, &src, &mask, &holes, &k, keep, &mut want);
            for isa in Isa::available() {
                let mut got = Image::new(w, h, 0.0f32);
                fir_masked_with(isa, &src, &mask, &holes, &k, keep, &mut got);
                let bits = |im: &Image<f32>| -> Vec<u32> {
                    im.as_slice().iter().map(|v| v.to_bits()).collect()
                };
                assert_eq!(bits(&got), bits(&want), "{:?} keep_holes {keep}", isa.isa());
            }
        }
    }
}
