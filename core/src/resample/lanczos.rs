//! Lanczos interpolation of the sensor image at the exact map positions.
//!
//! For an output cell mapping to sensor position (u, v), the separable kernel
//! `L(x) = sinc(x)·sinc(x/a)` is evaluated at the 2a tap distances per axis for that very
//! position (no sub-pixel quantisation) and the weights are normalised to sum 1.
//! Taps off the sensor or on a non-finite (flagged) pixel are dropped and the rest
//! renormalised, provided the nearest tap is valid and the valid taps carry at
//! least [`MIN_VALID_WEIGHT`] of the full kernel weight; otherwise the output is NaN.
//!
//! The weights come from a table of L at 1/1024-pixel phases, linearly interpolated at
//! the exact fractional offset: max |error| ≈ h²/8 · max|L''| < 1e-6 (tested), i.e.
//! exact to f32 working precision without a per-tap sine or division (a per-pixel
//! polynomial sine measured slower than a table lookup).
//!
//! Speed: `cargo bench --bench resample` and `irfront-bench`; the figures of each step
//! below are in `docs/bench.md` (§ Figures moved from source comments). What paid,
//! measured one at a time: testing the interior on the float position (no floor, no
//! integer range checks; NaN fails the test) and a pairwise final dot; two passes over
//! 64-cell blocks, coordinates first; the kernel on explicit `[f32; 4]` groups (LLVM had
//! picked 2-lane ops for `[f32; 8]`). A per-output "window valid" flag was not needed:
//! one `is_finite` on the result sends the rare window holding a flagged pixel to the
//! exact path. Session 3: the kernel's horizontal reduction moved out to a third pass
//! over the block (four lane sums per cell stored, then reduced in the same order),
//! which put the kernel back on full 4-lane SSE2 vectors, the output bit for bit the
//! same (test `interior_fast_path_is_bit_identical_to_scalar_reference`).
//! Then the per-cell scalar work around the kernel went: pass 1 also computes the table
//! phase and fraction of both axes, with an exact magic-number floor that vectorises
//! (`split_floor`; `as i32` had been four saturating scalar conversions per cell), the
//! weights of both axes get their own vector pass (LLVM had built the row weights from
//! scalar ops), the per-row window bounds tests are hoisted to one test per output row,
//! and the block arrays are initialised once per row (instruction counts in the commit
//! log), the output again bit for bit the same.
//!
//! Session 7: on x86_64 with AVX2 the row loop for a ≤ 4 (L = 8 lanes) is the
//! `std::arch` one of `super::avx`, the default there: the same operations in the same
//! order, pass 1 on eight cells per step, the weights as 256-bit lerps, one 256-bit
//! load per window row, the reduction right after the kernel. The portable body below
//! compiled for AVX2 had been slower than SSE2 (LLVM vectorised passes 2a/2b across
//! cells with weight-table gathers, and pass 3 loaded two cells' 16-byte sums as one
//! 32-byte vector); the baseline (SSE2, NEON) still runs the portable body. Figures in
//! `docs/bench.md`.
//!
//! [`Lanczos::remap_accumulate`] is the same remap with the burst accumulation fused
//! into the row loop: each finished grid row is added to the burst sums
//! (`burst::BurstAverager`) while it is in L1, so the pipeline does not read the grid
//! image back for the average. The grid image is identical to [`Lanczos::remap`]'s
//! (tested bit for bit, as are the sums against a separate `add`).
//!
//! Hand-written rather than a resize crate: crates such as fast_image_resize do
//! regular-grid resizing only, not arbitrary per-pixel maps with NaN-aware taps.

use rayon::prelude::*;

use super::map::GridMap;
use crate::CoreError;
use crate::burst::average::{BurstAverager, RowAcc};
use crate::image::Image;
use crate::kernels::dispatch::{Detected, Isa};

/// Output rows per rayon task. A 1649-wide row is ~10 µs of work at a = 3; 4 rows per
/// task keep scheduling overhead below 1 % while balancing two cores.
const ROWS_PER_TASK: usize = 4;

/// Output cells per block of the two-pass row loop (stack arrays, in L1).
pub(super) const BLOCK: usize = 64;

/// Column lanes of the weight table and fast path: 2a taps padded with zero weights to
/// a SIMD-friendly width (the padded lanes read real, in-bounds pixels; a NaN there
/// only sends the sample to the exact slow path).
fn lanes(a: usize) -> usize {
    if a <= 4 { 8 } else { 16 }
}

/// Minimum fraction of the full kernel weight the valid taps must carry.
pub const MIN_VALID_WEIGHT: f32 = 0.6;

/// A Lanczos-a interpolator.
#[derive(Debug, Clone)]
pub struct Lanczos {
    a: usize,
    table: Vec<f32>,
    /// The compiled copy of the row loop that runs (`default_isa` unless set).
    isa: Detected,
}

/// Phases per pixel of the weight table.
pub const PHASES: usize = 1024;

/// The Lanczos kernel `sinc(x)·sinc(x/a)`, in f64.
fn kernel(x: f64, a: f64) -> f64 {
    if x.abs() < 1e-12 {
        return 1.0;
    }
    let px = std::f64::consts::PI * x;
    a * px.sin() * (px / a).sin() / (px * px)
}

/// The 2a weights of one axis at fractional offset `f` ∈ [0, 1) for taps
/// `k = 1 − a ..= a` from `floor(u)`, interpolated linearly between the two nearest
/// table phases (`table[p * N + m] = L(p/PHASES + a − 1 − m) / Σ_m L(…)`, each phase
/// normalised to sum 1, so the interpolated weights sum to 1 as well).
#[inline(always)]
fn weights<const N: usize>(table: &[f32], f: f32) -> [f32; N] {
    let p = f * PHASES as f32;
    // `as i32` is one instruction; `as usize` from f32 is a branchy sequence on x86.
    // p ∈ [0, PHASES) for f ∈ [0, 1); the min guards f rounded up to 1 (slow path).
    let i = (p as i32 as usize).min(PHASES - 1);
    let t = p - i as f32;
    // One bounds check for both phases; LLVM then knows both halves hold N lanes.
    let both = &table[i * N..][..2 * N];
    let (lo, hi) = both.split_at(N);
    lerp4(lo, hi, t)
}

/// [`weights`] from a phase index `i` (clamped to `≤ PHASES − 1` and converted by the
/// caller, see [`remap_row`]'s pass 1) and its interpolation fraction `t`: the same
/// operations, without the float → int conversion. With `table.len()` tested once by
/// the caller, LLVM can prove the slice in bounds from the `min`.
#[inline(always)]
fn weights_at<const N: usize>(table: &[f32], i: u32, t: f32) -> [f32; N] {
    let i = (i as usize).min(PHASES - 1);
    let both = &table[i * N..][..2 * N];
    let (lo, hi) = both.split_at(N);
    lerp4(lo, hi, t)
}

/// `lo + t·(hi − lo)` lane by lane, in 4-lane groups (N is 8 or 16), so LLVM emits
/// full-width vector ops.
#[inline(always)]
fn lerp4<const N: usize>(lo: &[f32], hi: &[f32], t: f32) -> [f32; N] {
    let mut w = [0.0f32; N];
    for c in 0..N / 4 {
        let (l, h) = (ld4(lo, 4 * c), ld4(hi, 4 * c));
        for k in 0..4 {
            w[4 * c + k] = l[k] + t * (h[k] - l[k]);
        }
    }
    w
}

impl Lanczos {
    /// A Lanczos kernel of half-width `a` (1..=8; the rig default is 3).
    pub fn new(a: usize) -> Result<Self, CoreError> {
        if !(1..=8).contains(&a) {
            return Err(CoreError::InvalidParameter {
                name: "lanczos_a",
                value: a as f64,
                reason: "must be 1..=8",
            });
        }
        let n = 2 * a;
        let lanes = lanes(a);
        let mut table = vec![0.0f32; (PHASES + 1) * lanes];
        for p in 0..=PHASES {
            let f = p as f64 / PHASES as f64;
            let row: [f64; 16] = std::array::from_fn(|m| {
                let x = f + a as f64 - 1.0 - m as f64;
                if m < n { kernel(x, a as f64) } else { 0.0 }
            });
            let sum: f64 = row.iter().sum();
            for m in 0..n {
                table[p * lanes + m] = (row[m] / sum) as f32;
            }
        }
        Ok(Self {
            a,
            table,
            isa: default_isa(a),
        })
    }

    /// The instruction set whose copy of the row loop runs.
    pub fn isa(&self) -> Isa {
        self.isa.isa()
    }

    /// Forces the instruction set (tests, benches); an error if this CPU cannot run it.
    pub fn set_isa(&mut self, isa: Isa) -> Result<(), CoreError> {
        self.isa = isa.require()?;
        Ok(())
    }

    /// The half-width a.
    pub fn a(&self) -> usize {
        self.a
    }

    /// Bytes held (the weight table).
    pub fn scratch_bytes(&self) -> usize {
        self.table.capacity() * 4
    }

    /// Interpolates `src` (the sensor image, NaN = flagged) at every map position into
    /// `dst` (the grid image; NaN where the map is invalid or too few taps are valid).
    /// Allocation-free.
    pub fn remap(
        &self,
        src: &Image<f32>,
        map: &GridMap,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        self.remap_impl(src, map, dst, None)
    }

    /// [`Self::remap`], and each finished grid row is added to the burst sums `acc`
    /// while it is still in L1 (the fused accumulation of the burst average, see
    /// `burst::average`). `dst` is the same as from [`Self::remap`].
    pub fn remap_accumulate(
        &self,
        src: &Image<f32>,
        map: &GridMap,
        dst: &mut Image<f32>,
        acc: &mut BurstAverager,
    ) -> Result<(), CoreError> {
        check_grid_size("Lanczos::remap_accumulate sums vs grid", map, acc.size())?;
        self.remap_impl(src, map, dst, Some(acc))
    }

    fn remap_impl(
        &self,
        src: &Image<f32>,
        map: &GridMap,
        dst: &mut Image<f32>,
        acc: Option<&mut BurstAverager>,
    ) -> Result<(), CoreError> {
        check_grid_size("Lanczos::remap dst vs grid", map, dst.size())?;
        let (t, i) = (&self.table, self.isa);
        match self.a {
            1 => remap_n::<2, 8>(i, t, src, map, dst, acc),
            2 => remap_n::<4, 8>(i, t, src, map, dst, acc),
            3 => remap_n::<6, 8>(i, t, src, map, dst, acc),
            4 => remap_n::<8, 8>(i, t, src, map, dst, acc),
            5 => remap_n::<10, 16>(i, t, src, map, dst, acc),
            6 => remap_n::<12, 16>(i, t, src, map, dst, acc),
            7 => remap_n::<14, 16>(i, t, src, map, dst, acc),
            _ => remap_n::<16, 16>(i, t, src, map, dst, acc),
        }
        Ok(())
    }
}

/// The copy [`Lanczos::new`] picks for half-width `a`: [`Isa::detect`], except that on
/// x86_64 the AVX2 and AVX-512 copies are the default only for `a ≤ 4` (L = 8 lanes),
/// where they run the intrinsic row loop of `super::avx`. For wider kernels they
/// run the portable body, which LLVM vectorises across cells with gathers and which
/// measured slower than SSE2 (`docs/bench.md`). Every copy is selectable (`set_isa`)
/// and bit-identical (tested).
fn default_isa(a: usize) -> Detected {
    let d = Isa::detect();
    match d.isa() {
        Isa::Avx2 | Isa::Avx512 if a > 4 => Isa::Sse2.check().unwrap_or(d),
        _ => d,
    }
}

/// [`CoreError::SizeMismatch`] (`what`) unless `size` is the map's grid size.
fn check_grid_size(
    what: &'static str,
    map: &GridMap,
    size: (usize, usize),
) -> Result<(), CoreError> {
    let g = map.grid();
    CoreError::check_size(what, (g.width, g.height), size)
}

fn remap_n<const T: usize, const L: usize>(
    isa: Detected,
    table: &[f32],
    src: &Image<f32>,
    map: &GridMap,
    dst: &mut Image<f32>,
    acc: Option<&mut BurstAverager>,
) {
    let w = dst.width();
    let chunks = dst
        .as_mut_slice()
        .par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate();
    let rows = |chunk: usize, rows: &mut [f32], mut acc: Option<RowAcc<'_>>| {
        for (ri, out) in rows.chunks_mut(w).enumerate() {
            let i = chunk * ROWS_PER_TASK + ri;
            // Only the row's span of valid cells is sampled; outside it, NaN.
            let span = map.span(i);
            out[..span.start].fill(f32::NAN);
            out[span.end..].fill(f32::NAN);
            remap_row_with::<T, L>(isa, table, src, &map.row(i)[span.clone()], &mut out[span]);
            if let Some(a) = acc.as_mut() {
                a.add_row(ri, out);
            }
        }
    };
    match acc.and_then(|a| a.frame_rows(ROWS_PER_TASK)) {
        Some(blocks) => chunks
            .zip(blocks)
            .for_each(|((chunk, r), a)| rows(chunk, r, Some(a))),
        None => chunks.for_each(|(chunk, r)| rows(chunk, r, None)),
    }
}

/// [`remap_row`] with the chosen instruction set's copy of the code.
#[allow(unsafe_code)]
#[inline]
fn remap_row_with<const T: usize, const L: usize>(
    isa: Detected,
    table: &[f32],
    src: &Image<f32>,
    pos: &[[f32; 2]],
    out: &mut [f32],
) {
    match isa.isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: a `Detected` of `Avx2` is only made by `Isa::check` after
            // `is_x86_feature_detected!` found avx2 and fma, all this copy enables.
            unsafe { remap_row_avx2::<T, L>(table, src, pos, out) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: a `Detected` of `Avx512` is only made by `Isa::check` after
            // avx512f, avx512bw, avx2 and fma were detected, all this copy enables.
            unsafe { remap_row_avx512::<T, L>(table, src, pos, out) }
        }
        _ => remap_row::<T, L>(table, src, pos, out),
    }
}

/// [`remap_row_body`] compiled for the target's baseline (SSE2 / NEON).
// Not inlined: one call per row is free and keeps the row loop visible to `perf`.
#[inline(never)]
fn remap_row<const T: usize, const L: usize>(
    table: &[f32],
    src: &Image<f32>,
    pos: &[[f32; 2]],
    out: &mut [f32],
) {
    remap_row_body::<T, L>(table, src, pos, out);
}

/// [`remap_row_body`] compiled with AVX2 + FMA (8 f32 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(unsafe_code)]
fn remap_row_avx2<const T: usize, const L: usize>(
    table: &[f32],
    src: &Image<f32>,
    pos: &[[f32; 2]],
    out: &mut [f32],
) {
    if L == 8 {
        // SAFETY: this copy runs only with AVX2 detected (`remap_row_with`), the only
        // feature `remap_row_avx` uses.
        unsafe { super::avx::remap_row_avx::<T>(table, src, pos, out) }
    } else {
        remap_row_body::<T, L>(table, src, pos, out);
    }
}

/// [`remap_row_body`] compiled with AVX-512 F/BW (16 f32 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
#[allow(unsafe_code)]
fn remap_row_avx512<const T: usize, const L: usize>(
    table: &[f32],
    src: &Image<f32>,
    pos: &[[f32; 2]],
    out: &mut [f32],
) {
    if L == 8 {
        // SAFETY: this copy runs only with AVX2 detected (`remap_row_with`), the only
        // feature `remap_row_avx` uses.
        unsafe { super::avx::remap_row_avx::<T>(table, src, pos, out) }
    } else {
        remap_row_body::<T, L>(table, src, pos, out);
    }
}

/// One output row. The interior test is done on the float position itself (a NaN
/// fails it), so the common case needs neither `floor` nor integer range checks; the
/// border, flagged taps and invalid cells go to the exact [`sample`].
#[inline(always)]
fn remap_row_body<const T: usize, const L: usize>(
    table: &[f32],
    src: &Image<f32>,
    pos: &[[f32; 2]],
    out: &mut [f32],
) {
    let half = T / 2;
    let (sw, sh) = (src.width(), src.height());
    // The table's size (never otherwise: `Lanczos::new` builds it so) and sensors far
    // below `split_floor`'s range: the exact path otherwise.
    if table.len() != (PHASES + 1) * L {
        return exact_row::<T, L>(table, src, pos, out);
    }
    // The window's row slices in `interior` (`win[m·sw..][..L]` of a window of `n`
    // lanes) are in bounds for every cell or for none: testing that here, in the
    // same terms, lets LLVM drop those per-row tests from the cell loop.
    let n = (T - 1) * sw + L;
    if sw.max(sh) >= SPLIT_FLOOR_MAX || (0..T).any(|m| m * sw > n || n - m * sw < L) {
        return exact_row::<T, L>(table, src, pos, out);
    }
    // floor(u) + 1 − half ≥ 0 and floor(u) + 1 − half + L ≤ sw (all L lanes readable),
    // floor(v) + 1 − half ≥ 0 and floor(v) + 1 − half + T ≤ sh.
    let (u_lo, v_lo) = ((half - 1) as f32, (half - 1) as f32);
    let u_hi = (sw + half) as f32 - L as f32;
    let v_hi = (sh + half) as f32 - T as f32;
    let data = src.as_slice();
    let phases = PHASES as f32;
    // Block arrays, on the stack, filled afresh for each block (initialised once per
    // row: a tail block reads stale but valid entries past its end in pass 2a only).
    let mut ok = [false; BLOCK];
    let mut iu = [0i32; BLOCK];
    let mut iv = [0i32; BLOCK];
    let mut ju = [0u32; BLOCK];
    let mut jv = [0u32; BLOCK];
    let mut tu = [0.0f32; BLOCK];
    let mut tv = [0.0f32; BLOCK];
    let mut wx = [[0.0f32; L]; BLOCK];
    let mut wy = [[0.0f32; L]; BLOCK];
    let mut part = [[0.0f32; 4]; BLOCK];
    for (pos, out) in pos.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
        // Pass 1 (vectorises over cells): interior flag, window corner, and the table
        // phase + interpolation fraction of both axes (what `weights` computes, here
        // on vectors: no per-cell saturating float → int conversions in pass 2).
        for (k, p) in pos.iter().enumerate() {
            let (u, v) = (p[0], p[1]);
            ok[k] = u >= u_lo && u < u_hi && v >= v_lo && v < v_hi;
            let (uc, vc) = if ok[k] { (u, v) } else { (u_lo, v_lo) };
            // uc, vc ∈ [0, 2²²): `split_floor` is `(x as i32, x − (x as i32) as f32)`.
            let ((iuk, fu), (ivk, fv)) = (split_floor(uc), split_floor(vc));
            (iu[k], iv[k]) = (iuk, ivk);
            // As in `weights`: p = f · PHASES ∈ [0, PHASES) since f ∈ [0, 1), so its
            // floor is the table phase (the `min` there never binds) and the rest t.
            let ((jut, tut), (jvt, tvt)) = (split_floor(fu * phases), split_floor(fv * phases));
            (ju[k], jv[k]) = (jut as u32, jvt as u32);
            (tu[k], tv[k]) = (tut, tvt);
        }
        // Pass 2a: the weights of both axes of every cell into block arrays (in the
        // kernel, LLVM built the row weights from scalar loads and ops, since it uses
        // them as broadcast scalars; here they are vector lerps and stores).
        for k in 0..BLOCK {
            wx[k] = weights_at::<L>(table, ju[k], tu[k]);
            wy[k] = weights_at::<L>(table, jv[k], tv[k]);
        }
        // Pass 2b: the taps, as four partial sums per cell (NaN: not interior). The
        // 4-lane store is what makes LLVM's SLP vectoriser keep the kernel on full
        // 4-lane vectors; reduced in the kernel it picked 2-lane ones (`perf annotate`).
        for (k, s) in part.iter_mut().enumerate().take(pos.len()) {
            *s = if ok[k] {
                let off = (iv[k] as usize + 1 - half) * sw + (iu[k] as usize + 1 - half);
                interior::<T, L>(data, sw, off, &wx[k], &wy[k])
            } else {
                [f32::NAN; 4]
            };
        }
        // Pass 3: the pairwise reduction; the rest goes to the exact path.
        for ((o, p), s) in out.iter_mut().zip(pos).zip(&part) {
            let v = (s[0] + s[2]) + (s[1] + s[3]);
            *o = if v.is_finite() {
                v
            } else {
                sample::<T, L>(table, src, p[0], p[1])
            };
        }
    }
}

/// Positions below this are in [`split_floor`]'s exact range.
pub(super) const SPLIT_FLOOR_MAX: usize = 1 << 22;

/// `(⌊x⌋ as i32, x − ⌊x⌋)` for `0 ≤ x < 2²²`, bit for bit what `x as i32` and
/// `x − (x as i32) as f32` give there, but in plain float and integer lane operations
/// that vectorise on SSE2 (`x as i32` is a saturating conversion that LLVM emits as a
/// scalar `cvttss2si` + NaN and overflow fix-ups per lane): `x + 2²³` rounds x to the
/// nearest integer in the low mantissa bits, exactly; one compare steps that down to
/// the floor; `x − ⌊x⌋` is exact.
#[inline(always)]
pub(super) fn split_floor(x: f32) -> (i32, f32) {
    const MAGIC: f32 = 8_388_608.0; // 2^23
    let m = x + MAGIC;
    let r = m - MAGIC;
    let down = r > x;
    let i = (m.to_bits() as i32 - MAGIC.to_bits() as i32) - down as i32;
    let fl = if down { r - 1.0 } else { r };
    (i, x - fl)
}

/// Every cell of a row by the exact [`sample`] (the fallback of [`remap_row`] outside
/// its fast path's preconditions).
#[cold]
pub(super) fn exact_row<const T: usize, const L: usize>(
    table: &[f32],
    src: &Image<f32>,
    pos: &[[f32; 2]],
    out: &mut [f32],
) {
    for (o, p) in out.iter_mut().zip(pos) {
        *o = sample::<T, L>(table, src, p[0], p[1]);
    }
}

/// Four f32 lanes: one SSE2 / NEON register. The interior kernel is written on
/// explicit `[f32; 4]` groups because on plain `[f32; 8]` loops LLVM's SLP
/// vectoriser picked 2-lane (64-bit) operations (seen in `perf annotate`); and it
/// returns its four lane sums, for [`remap_row`] to store and reduce, because with the
/// horizontal reduction inside it LLVM (rustc 1.95) again built the whole kernel on
/// 2-lane operations (twice the `mulps`, all loads `movsd`).
type F4 = [f32; 4];

#[inline(always)]
fn ld4(s: &[f32], at: usize) -> F4 {
    let c = &s[at..at + 4];
    [c[0], c[1], c[2], c[3]]
}

/// The all-on-sensor sample of the L × T window at `data[off..]` (row stride `sw`)
/// with the column and row weights `wx`, `wy`. Rows are combined first (T axpys of L
/// contiguous lanes in 4-lane groups, two interleaved accumulators to halve the
/// dependency chain), then one dot with `wx`. The table rows are normalised, so the
/// weights already sum to 1. Returns the four lane sums, which [`remap_row`] adds
/// pairwise, `(s0 + s2) + (s1 + s3)`; NaN if any tap is NaN.
#[inline(always)]
fn interior<const T: usize, const L: usize>(
    data: &[f32],
    sw: usize,
    off: usize,
    wx: &[f32; L],
    wy: &[f32; L],
) -> F4 {
    let q = L / 4;
    let win = &data[off..][..(T - 1) * sw + L];
    let mut even = [[0.0f32; 4]; 4];
    let mut odd = [[0.0f32; 4]; 4];
    for m in (0..T).step_by(2) {
        let a = &win[m * sw..][..L];
        let b = &win[(m + 1) * sw..][..L];
        let (wa, wb) = (wy[m], wy[m + 1]);
        for c in 0..q {
            let (xa, xb) = (ld4(a, 4 * c), ld4(b, 4 * c));
            for i in 0..4 {
                // The first row pair is stored, not added to 0: `0 + x` differs from x
                // only for x = −0, and the sign of a zero here never reaches the
                // output (`acc` starts at +0 and can never become −0, and ±0 + y = y
                // for y ≠ 0), so the result bits are the scalar reference's.
                if m == 0 {
                    even[c][i] = wa * xa[i];
                    odd[c][i] = wb * xb[i];
                } else {
                    even[c][i] += wa * xa[i];
                    odd[c][i] += wb * xb[i];
                }
            }
        }
    }
    let mut acc = [0.0f32; 4];
    for c in 0..q {
        let w = ld4(wx, 4 * c);
        for i in 0..4 {
            acc[i] += (even[c][i] + odd[c][i]) * w[i];
        }
    }
    acc
}

/// `floor` without the libm call the SSE2 baseline makes of `f32::floor`
/// (positions are bounded by the sensor size, far inside the i32 range).
#[inline(always)]
fn floor_fast(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

/// One Lanczos sample at (u, v), exact at the border and around flagged taps (the
/// slow path: [`remap_row`] sends only cells [`interior`] cannot do here).
#[inline(always)]
pub(super) fn sample<const T: usize, const L: usize>(
    table: &[f32],
    src: &Image<f32>,
    u: f32,
    v: f32,
) -> f32 {
    if !(u.is_finite() && v.is_finite()) {
        return f32::NAN;
    }
    let half = (T / 2) as isize;
    let (sw, sh) = (src.width() as isize, src.height() as isize);
    let (fu0, fv0) = (floor_fast(u), floor_fast(v));
    let (iu, iv) = (fu0 as isize, fv0 as isize);
    let wx = weights::<L>(table, u - fu0);
    let wy = weights::<L>(table, v - fv0);
    let c0 = iu + 1 - half;
    let r0 = iv + 1 - half;
    let data = src.as_slice();
    // Border or flagged taps: renormalise over the valid ones.
    let mut acc = 0.0f32;
    let mut wsum = 0.0f32;
    let mut near_ok = true;
    let near_m = (half - 1 + (v - fv0 >= 0.5) as isize) as usize;
    let near_k = (half - 1 + (u - fu0 >= 0.5) as isize) as usize;
    for (m, &wym) in wy.iter().take(T).enumerate() {
        let r = r0 + m as isize;
        for (k, &wxk) in wx.iter().take(T).enumerate() {
            let c = c0 + k as isize;
            let near = m == near_m && k == near_k;
            let val = if r >= 0 && r < sh && c >= 0 && c < sw {
                data[(r * sw + c) as usize]
            } else {
                f32::NAN
            };
            if val.is_finite() {
                let ww = wym * wxk;
                acc += ww * val;
                wsum += ww;
            } else if near {
                near_ok = false;
            }
        }
    }
    if near_ok && wsum >= MIN_VALID_WEIGHT {
        acc / wsum
    } else {
        f32::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use irfront_testkit::rng::{Generator, Lcg};

    fn analytic(u: f64, v: f64) -> f64 {
        (2.0 * std::f64::consts::PI * u / 37.0).sin()
            * (2.0 * std::f64::consts::PI * v / 53.0).cos()
            + 0.01 * u
            - 0.005 * v
    }

    fn src_image(w: usize, h: usize) -> Image<f32> {
        let mut im = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                im.set(x, y, analytic(x as f64, y as f64) as f32);
            }
        }
        im
    }

    /// A map of arbitrary (rotated, scaled, offset) positions, built by hand.
    fn custom_map(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 2]) -> GridMap {
        let grid = Grid {
            x_min: 0.0,
            z_max: 0.0,
            pitch: 1.0,
            width: w,
            height: h,
        };
        let mut m = GridMap::for_grid(grid);
        m.set_positions_for_test(f);
        m
    }

    #[test]
    fn weights_match_the_exact_kernel() {
        // Table interpolation error bound: h²/8 · max|L''| ≈ 4e-7 for h = 1/1024.
        let l = Lanczos::new(3).expect("test");
        let mut worst = 0.0f64;
        for i in 0..10_000 {
            let f = i as f32 / 10_000.0;
            let w = weights::<8>(&l.table, f);
            assert!(w[6] == 0.0 && w[7] == 0.0);
            let exact: Vec<f64> = (0..6)
                .map(|m| kernel(f as f64 + 2.0 - m as f64, 3.0))
                .collect();
            let sum: f64 = exact.iter().sum();
            for (m, &wm) in w.iter().take(6).enumerate() {
                worst = worst.max((wm as f64 - exact[m] / sum).abs());
            }
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
        assert!(worst < 1e-6, "worst {worst}");
        let w = weights::<8>(&l.table, 0.0);
        assert_eq!(w[2], 1.0);
        assert!(w.iter().enumerate().all(|(k, &x)| k == 2 || x.abs() < 1e-6));
    }

    #[test]
    fn identity_map_reproduces_pixels() {
        let src = src_image(64, 48);
        let map = custom_map(64, 48, |j, i| [j as f32, i as f32]);
        let mut dst = Image::new(64, 48, 0.0);
        Lanczos::new(3)
            .expect("test")
            .remap(&src, &map, &mut dst)
            .expect("test");
        for (a, b) in src.as_slice().iter().zip(dst.as_slice()) {
            assert!((a - b).abs() < 1e-5, "{a} {b}");
        }
    }

    #[test]
    fn smooth_image_reproduced_at_subpixel_positions() {
        let src = src_image(128, 128);
        let (c, s) = (0.3f32.cos(), 0.3f32.sin());
        let map = custom_map(70, 60, |j, i| {
            let (x, y) = (j as f32 * 0.83, i as f32 * 0.91);
            [20.0 + c * x - s * y + 0.123, 30.0 + s * x + c * y + 0.457]
        });
        let mut dst = Image::new(70, 60, 0.0);
        for a in [3usize, 4] {
            Lanczos::new(a)
                .expect("test")
                .remap(&src, &map, &mut dst)
                .expect("test");
            let mut worst = 0.0f64;
            for i in 0..60 {
                for j in 0..70 {
                    let p = map.at(j, i).expect("test");
                    let e = (dst.get(j, i) as f64 - analytic(p[0] as f64, p[1] as f64)).abs();
                    worst = worst.max(e);
                }
            }
            assert!(worst < 4e-3, "a={a}: worst {worst}");
        }
    }

    #[test]
    fn nan_taps_are_renormalised_or_rejected() {
        let mut src = Image::new(32, 32, 1.0f32);
        src.set(10, 10, f32::NAN);
        let map = custom_map(3, 1, |j, _| match j {
            0 => [12.3, 10.4], // NaN two columns away: renormalised
            1 => [10.2, 10.3], // NaN at the nearest tap: rejected
            _ => [0.2, 5.0],   // at the sensor edge: renormalised
        });
        let mut dst = Image::new(3, 1, 0.0);
        Lanczos::new(3)
            .expect("test")
            .remap(&src, &map, &mut dst)
            .expect("test");
        assert!((dst.get(0, 0) - 1.0).abs() < 1e-6);
        assert!(dst.get(1, 0).is_nan());
        assert!((dst.get(2, 0) - 1.0).abs() < 1e-6);
    }

    /// An 80 × 50 map of uniformly scattered positions in `lo + [0, span)` (seeded), and
    /// the positions in cell order.
    fn scattered_map(seed: u64, lo: [f32; 2], span: [f32; 2]) -> (Vec<[f32; 2]>, GridMap) {
        let mut rng = Lcg::new(seed);
        let pts: Vec<[f32; 2]> = (0..4000)
            .map(|_| {
                [
                    lo[0] + span[0] * rng.uniform_f32(),
                    lo[1] + span[1] * rng.uniform_f32(),
                ]
            })
            .collect();
        let map = custom_map(80, 50, |j, i| pts[i * 80 + j]);
        (pts, map)
    }

    #[test]
    fn fast_path_matches_exact_f64_lanczos() {
        let src = src_image(96, 80);
        let (pts, map) = scattered_map(7, [3.0, 3.0], [89.0, 73.0]);
        let mut dst = Image::new(80, 50, 0.0);
        Lanczos::new(3)
            .expect("test")
            .remap(&src, &map, &mut dst)
            .expect("test");
        let mut worst = 0.0f64;
        for (n, p) in pts.iter().enumerate() {
            let (u, v) = (p[0] as f64, p[1] as f64);
            let (fu, fv) = (u.floor(), v.floor());
            let (mut acc, mut ws) = (0.0, 0.0);
            for m in -2..=3 {
                for k in -2..=3 {
                    let w = kernel(u - fu - k as f64, 3.0) * kernel(v - fv - m as f64, 3.0);
                    let s = src.get((fu as i64 + k) as usize, (fv as i64 + m) as usize);
                    acc += w * s as f64;
                    ws += w;
                }
            }
            worst = worst.max((dst.as_slice()[n] as f64 - acc / ws).abs());
        }
        assert!(worst < 1e-5, "worst {worst}");
    }

    /// The interior kernel in plain scalar code, in the fast path's order of
    /// operations: per column the even and the odd rows summed separately, then the
    /// dot with the column weights into four lane sums, reduced `(s0 + s2) + (s1 + s3)`.
    fn interior_reference<const T: usize, const L: usize>(
        table: &[f32],
        src: &Image<f32>,
        u: f32,
        v: f32,
    ) -> f32 {
        let (iu, iv) = (u as i32, v as i32);
        let wx = weights::<L>(table, u - iu as f32);
        let wy = weights::<L>(table, v - iv as f32);
        let (c0, r0) = (iu as usize + 1 - T / 2, iv as usize + 1 - T / 2);
        let mut lane = [0.0f32; 4];
        for (j, &wxj) in wx.iter().enumerate() {
            let (mut even, mut odd) = (0.0f32, 0.0f32);
            for (m, &wym) in wy.iter().enumerate().take(T) {
                let x = wym * src.get(c0 + j, r0 + m);
                if m % 2 == 0 {
                    even += x;
                } else {
                    odd += x;
                }
            }
            lane[j % 4] += (even + odd) * wxj;
        }
        (lane[0] + lane[2]) + (lane[1] + lane[3])
    }

    /// The AVX copies are the default for a ≤ 4 only (their intrinsic row loop); a
    /// wider kernel keeps the baseline there. Follows `Isa::detect` elsewhere.
    #[test]
    fn default_isa_follows_the_kernel_width() {
        let best = Isa::detect().isa();
        for a in 1..=8 {
            let got = Lanczos::new(a).expect("test").isa();
            let want = match best {
                Isa::Avx2 | Isa::Avx512 if a > 4 => Isa::Sse2,
                other => other,
            };
            assert_eq!(got, want, "a = {a}");
        }
    }

    /// The vectorised interior path against [`interior_reference`], bit for bit, at
    /// a = 3, 4 and 6 (L = 8, 8, 16 lanes).
    #[test]
    fn interior_fast_path_is_bit_identical_to_scalar_reference() {
        let src = src_image(96, 80);
        let (pts, map) = scattered_map(5, [8.0, 8.0], [76.0, 60.0]);
        // Every compiled copy this CPU runs (here scalar, SSE2, AVX2, AVX-512; NEON
        // under the aarch64 qemu run), bit for bit.
        let check = |a: usize, reference: &dyn Fn(&[f32], [f32; 2]) -> f32| {
            let mut l = Lanczos::new(a).expect("test");
            for isa in Isa::available() {
                l.set_isa(isa.isa()).expect("test");
                let mut dst = Image::new(80, 50, 0.0);
                l.remap(&src, &map, &mut dst).expect("test");
                for (n, p) in pts.iter().enumerate() {
                    let want = reference(&l.table, *p);
                    let got = dst.as_slice()[n];
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "a={a} {isa:?} cell {n} at {p:?}"
                    );
                }
            }
        };
        check(3, &|t, p| interior_reference::<6, 8>(t, &src, p[0], p[1]));
        check(4, &|t, p| interior_reference::<8, 8>(t, &src, p[0], p[1]));
        check(6, &|t, p| interior_reference::<12, 16>(t, &src, p[0], p[1]));
    }

    #[test]
    fn remap_equals_exact_slow_path_everywhere_with_flagged_pixels() {
        // Every cell — interior, border, off-sensor, NaN map, windows holding flagged
        // pixels — must equal the exact renormalising sample (the fast path only runs
        // where it gives the same value).
        let mut src = src_image(64, 64);
        let mut rng = Lcg::new(11);
        for _ in 0..60 {
            let (x, y) = (
                (rng.uniform_f32() * 64.0) as usize,
                (rng.uniform_f32() * 64.0) as usize,
            );
            src.set(x.min(63), y.min(63), f32::NAN);
        }
        let pts: Vec<[f32; 2]> = (0..3000)
            .map(|n| {
                if n % 97 == 0 {
                    [f32::NAN; 2]
                } else {
                    [
                        -3.0 + 70.0 * rng.uniform_f32(),
                        -3.0 + 70.0 * rng.uniform_f32(),
                    ]
                }
            })
            .collect();
        let map = custom_map(60, 50, |j, i| pts[i * 60 + j]);
        let mut dst = Image::new(60, 50, 0.0);
        let mut l = Lanczos::new(3).expect("test");
        l.remap(&src, &map, &mut dst).expect("test");
        // Every compiled copy gives the same bits as the chosen one.
        for isa in Isa::available() {
            l.set_isa(isa.isa()).expect("test");
            let mut other = Image::new(60, 50, 0.0);
            l.remap(&src, &map, &mut other).expect("test");
            assert_eq!(bits(&other), bits(&dst), "{isa:?}");
        }
        let (mut nan, mut fin) = (0, 0);
        for (n, p) in pts.iter().enumerate() {
            let slow = sample::<6, 8>(&l.table, &src, p[0], p[1]);
            let got = dst.as_slice()[n];
            if slow.is_nan() {
                assert!(got.is_nan(), "cell {n} at {p:?}: {got} vs NaN");
                nan += 1;
            } else {
                assert!(
                    (got - slow).abs() < 1e-5,
                    "cell {n} at {p:?}: {got} vs {slow}"
                );
                fin += 1;
            }
        }
        assert!(nan > 100 && fin > 1500, "{nan} NaN, {fin} finite");
    }

    /// The bit patterns of an image's cells (NaN-safe exact comparison).
    fn bits(im: &Image<f32>) -> Vec<u32> {
        im.as_slice().iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn only_the_span_of_valid_cells_is_sampled() {
        // Rows invalid at both ends by varying runs, one row invalid throughout, holes
        // inside the span: the spans are found; every valid cell has the bits it has
        // when the whole row is valid (a cell depends only on its own position), every
        // invalid one is NaN, in every compiled copy.
        let src = src_image(64, 64);
        let (w, h) = (70, 12);
        let pos = |j: usize, i: usize| -> [f32; 2] {
            let (lo, hi) = (i * 3, w - 2 * i);
            if i == 5 || j < lo || j >= hi || (j == lo + 7 && i % 2 == 0) {
                [f32::NAN; 2]
            } else {
                [2.0 + j as f32 * 0.83, 3.0 + i as f32 * 4.1]
            }
        };
        let map = custom_map(w, h, pos);
        assert_eq!(map.span(0), 0..w);
        assert_eq!(map.span(4), 12..w - 8);
        assert_eq!(map.span(5), 0..0);
        let all = |j: usize, i: usize| [2.0 + j as f32 * 0.83, 3.0 + i as f32 * 4.1];
        let full = custom_map(w, h, all);
        let mut l = Lanczos::new(3).expect("test");
        for isa in Isa::available() {
            l.set_isa(isa.isa()).expect("test");
            let mut dst = Image::new(w, h, 7.0);
            l.remap(&src, &map, &mut dst).expect("test");
            let mut whole = Image::new(w, h, 7.0);
            l.remap(&src, &full, &mut whole).expect("test");
            for i in 0..h {
                for j in 0..w {
                    let got = dst.get(j, i);
                    if pos(j, i)[0].is_nan() {
                        assert!(got.is_nan(), "{isa:?} cell ({j}, {i}): {got}");
                    } else {
                        let want = whole.get(j, i);
                        assert_eq!(got.to_bits(), want.to_bits(), "{isa:?} cell ({j}, {i})");
                        assert!(got.is_finite());
                    }
                }
            }
        }
    }

    #[test]
    fn parallel_remap_is_bit_identical_to_serial() {
        let src = src_image(128, 128);
        let map = custom_map(150, 130, |j, i| {
            [
                2.0 + j as f32 * 0.81 + i as f32 * 0.05,
                1.0 + i as f32 * 0.93 - j as f32 * 0.03,
            ]
        });
        let l = Lanczos::new(3).expect("test");
        let mut a = Image::new(150, 130, 0.0);
        l.remap(&src, &map, &mut a).expect("test");
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("test");
        let mut b = Image::new(150, 130, 0.0);
        pool.install(|| l.remap(&src, &map, &mut b).expect("test"));
        assert_eq!(bits(&a), bits(&b));
    }

    /// The fused accumulation: the same grid image as `remap`, and the same sums as
    /// adding those images afterwards (over two bursts, with off-sensor and flagged
    /// cells, and a size mismatch rejected).
    #[test]
    fn remap_accumulate_equals_remap_then_add() {
        let mut src = src_image(96, 80);
        for k in 0..40 {
            src.set((k * 37) % 96, (k * 11) % 80, f32::NAN);
        }
        let (w, h) = (110, 90);
        let l = Lanczos::new(3).expect("test");
        let mut fused = BurstAverager::new(w, h);
        let mut plain = BurstAverager::new(w, h);
        let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        for burst in 0..2 {
            fused.reset();
            plain.reset();
            for f in 0..3 {
                let off = (burst * 3 + f) as f32 * 0.37;
                let map = custom_map(w, h, |j, i| {
                    [
                        j as f32 * 0.9 - 5.0 + off,
                        i as f32 * 0.95 - 3.0 + off * 0.5,
                    ]
                });
                l.remap(&src, &map, &mut a).expect("test");
                plain.add(&a).expect("test");
                l.remap_accumulate(&src, &map, &mut b, &mut fused)
                    .expect("test");
                assert_eq!(bits(&a), bits(&b));
            }
            let (mut ma, mut mb) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            plain.average(&mut ma).expect("test");
            fused.average(&mut mb).expect("test");
            assert_eq!(bits(&ma), bits(&mb));
            assert!(ma.as_slice().iter().any(|v| v.is_nan()));
            assert!(ma.as_slice().iter().filter(|v| v.is_finite()).count() > w * h / 2);
        }
        let map = custom_map(w, h, |j, i| [j as f32, i as f32]);
        let mut small = BurstAverager::new(w - 1, h);
        assert!(l.remap_accumulate(&src, &map, &mut b, &mut small).is_err());
    }
}
