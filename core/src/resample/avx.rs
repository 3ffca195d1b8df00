//! The Lanczos row loop for 8 weight lanes (a ≤ 4) on AVX2, in `std::arch` intrinsics
//! ([`super::lanczos`]'s AVX2 and AVX-512 copies run it).
//!
//! It computes the portable row loop's operations in the same order, so every output
//! is bit for bit the baseline's (tested against the scalar reference for every
//! compiled copy in `lanczos::tests`): pass 1 (interior test, window corner, table
//! phase and fraction of both axes) on eight cells per step, the weights of both axes
//! as one 256-bit lerp each, then per cell the tap sum with one 256-bit load per window
//! row, reduced to the four lane sums and pairwise right away. Written with
//! intrinsics because the portable body compiled for AVX2 was slower than for SSE2:
//! LLVM vectorised the per-cell passes across cells with weight-table gathers, and
//! loaded two cells' 16-byte lane sums as one 32-byte vector in the last pass (a
//! failed store-to-load forward per cell).

use std::arch::x86_64::{
    __m256, __m256i, _CMP_GE_OQ, _CMP_GT_OQ, _CMP_LT_OQ, _mm_add_ps, _mm_add_ss, _mm_cvtss_f32,
    _mm_movehdup_ps, _mm_movehl_ps, _mm_setzero_ps, _mm256_add_epi32, _mm256_add_ps, _mm256_and_ps,
    _mm256_blendv_ps, _mm256_castpd_ps, _mm256_castps_pd, _mm256_castps_si256,
    _mm256_castps256_ps128, _mm256_cmp_ps, _mm256_extractf128_ps, _mm256_loadu_ps,
    _mm256_movemask_ps, _mm256_mul_ps, _mm256_permute4x64_pd, _mm256_set1_epi32, _mm256_set1_ps,
    _mm256_shuffle_ps, _mm256_storeu_ps, _mm256_storeu_si256, _mm256_sub_epi32, _mm256_sub_ps,
};

use super::lanczos::{BLOCK, PHASES, SPLIT_FLOOR_MAX, exact_row, sample, split_floor};
use crate::image::Image;

/// Weight lanes (the table's row width for a ≤ 4).
const L: usize = 8;

/// One output row of a Lanczos-(T/2) remap, T ≤ 8 taps per axis: the portable
/// `remap_row_body::<T, 8>` on AVX2 vectors.
///
/// # Safety
/// The CPU must run AVX2 (the caller holds a `Detected` of AVX2 or AVX-512). Inlined
/// into the `target_feature` copies of the row loop, which enable it.
#[allow(unsafe_code)]
#[inline(always)]
pub(super) unsafe fn remap_row_avx<const T: usize>(
    table: &[f32],
    src: &Image<f32>,
    pos: &[[f32; 2]],
    out: &mut [f32],
) {
    let half = T / 2;
    let (sw, sh) = (src.width(), src.height());
    // The portable body's preconditions, in its terms (table size, split_floor's range,
    // every window row slice in bounds); the exact path otherwise.
    if T > L || T % 2 != 0 || table.len() != (PHASES + 1) * L {
        return exact_row::<T, L>(table, src, pos, out);
    }
    let n = (T - 1) * sw + L;
    if sw.max(sh) >= SPLIT_FLOOR_MAX || (0..T).any(|m| m * sw > n || n - m * sw < L) {
        return exact_row::<T, L>(table, src, pos, out);
    }
    let (u_lo, v_lo) = ((half - 1) as f32, (half - 1) as f32);
    let u_hi = (sw + half) as f32 - L as f32;
    let v_hi = (sh + half) as f32 - T as f32;
    let data = src.as_slice();
    let phases = PHASES as f32;
    let mut ok = [false; BLOCK];
    let mut iu = [0i32; BLOCK];
    let mut iv = [0i32; BLOCK];
    let mut ju = [0u32; BLOCK];
    let mut jv = [0u32; BLOCK];
    let mut tu = [0.0f32; BLOCK];
    let mut tv = [0.0f32; BLOCK];
    let mut wx = [[0.0f32; L]; BLOCK];
    let mut wy = [[0.0f32; L]; BLOCK];
    // SAFETY (this block): AVX2 by this function's contract. Every load reads 8 f32
    // from a slice of at least 8 (`flat` halves, table rows `[..8]` / `[8..16]`, the
    // window rows `[..8]`, `wx[k]`); every store writes 8 lanes into an array slice of
    // exactly 8 (`[k..k + 8]`, `wx[k]`, `wy[k]`). i32 and u32 lanes are stored as
    // 256-bit integers into `[i32; 8]` / `[u32; 8]` slices (same size, no alignment
    // needed by `storeu`).
    unsafe {
        let (ulo, uhi) = (_mm256_set1_ps(u_lo), _mm256_set1_ps(u_hi));
        let (vlo, vhi) = (_mm256_set1_ps(v_lo), _mm256_set1_ps(v_hi));
        let magic = _mm256_set1_ps(8_388_608.0);
        let magic_bits = _mm256_set1_epi32(8_388_608.0f32.to_bits() as i32);
        let one = _mm256_set1_ps(1.0);
        let vphases = _mm256_set1_ps(phases);
        // `split_floor` on 8 lanes, the same operations: (⌊x⌋ as i32, x − ⌊x⌋).
        let split = |x: __m256| -> (__m256i, __m256) {
            let m = _mm256_add_ps(x, magic);
            let r = _mm256_sub_ps(m, magic);
            let down = _mm256_cmp_ps::<_CMP_GT_OQ>(r, x);
            // `− down as i32`: the compare mask is −1 where down.
            let i = _mm256_add_epi32(
                _mm256_sub_epi32(_mm256_castps_si256(m), magic_bits),
                _mm256_castps_si256(down),
            );
            let fl = _mm256_blendv_ps(r, _mm256_sub_ps(r, one), down);
            (i, _mm256_sub_ps(x, fl))
        };
        // The 64-bit quarters [0 2 1 3] → [0 1 2 3] after a per-half shuffle.
        let fix = |x: __m256| {
            _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(x)))
        };
        let lerp = |j: u32, t: f32, w: &mut [f32; L]| {
            // `weights_at`: lo + t·(hi − lo) between the two nearest table phases.
            let i = (j as usize).min(PHASES - 1);
            let both = &table[i * L..][..2 * L];
            let lo = _mm256_loadu_ps(both[..L].as_ptr());
            let hi = _mm256_loadu_ps(both[L..].as_ptr());
            let r = _mm256_add_ps(lo, _mm256_mul_ps(_mm256_set1_ps(t), _mm256_sub_ps(hi, lo)));
            _mm256_storeu_ps(w.as_mut_ptr(), r);
        };
        for (pos, out) in pos.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            // Pass 1, eight cells per step.
            let groups = pos.len() / 8;
            for g in 0..groups {
                let k = 8 * g;
                let flat = pos[k..k + 8].as_flattened();
                let a = _mm256_loadu_ps(flat[..8].as_ptr()); // u0 v0 u1 v1 | u2 v2 u3 v3
                let c = _mm256_loadu_ps(flat[8..].as_ptr()); // u4 v4 u5 v5 | u6 v6 u7 v7
                let u = fix(_mm256_shuffle_ps::<0b10_00_10_00>(a, c));
                let v = fix(_mm256_shuffle_ps::<0b11_01_11_01>(a, c));
                // Ordered compares: false for NaN, as Rust's `>=` and `<`.
                let inside = _mm256_and_ps(
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GE_OQ>(u, ulo),
                        _mm256_cmp_ps::<_CMP_LT_OQ>(u, uhi),
                    ),
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_GE_OQ>(v, vlo),
                        _mm256_cmp_ps::<_CMP_LT_OQ>(v, vhi),
                    ),
                );
                let bits = _mm256_movemask_ps(inside);
                for (l, o) in ok[k..k + 8].iter_mut().enumerate() {
                    *o = bits & (1 << l) != 0;
                }
                let (iuk, fu) = split(_mm256_blendv_ps(ulo, u, inside));
                let (ivk, fv) = split(_mm256_blendv_ps(vlo, v, inside));
                let (juk, tuk) = split(_mm256_mul_ps(fu, vphases));
                let (jvk, tvk) = split(_mm256_mul_ps(fv, vphases));
                _mm256_storeu_si256(iu[k..k + 8].as_mut_ptr().cast(), iuk);
                _mm256_storeu_si256(iv[k..k + 8].as_mut_ptr().cast(), ivk);
                _mm256_storeu_si256(ju[k..k + 8].as_mut_ptr().cast(), juk);
                _mm256_storeu_si256(jv[k..k + 8].as_mut_ptr().cast(), jvk);
                _mm256_storeu_ps(tu[k..k + 8].as_mut_ptr(), tuk);
                _mm256_storeu_ps(tv[k..k + 8].as_mut_ptr(), tvk);
            }
            // The block's last cells one at a time (the portable pass 1).
            for (k, p) in pos.iter().enumerate().skip(8 * groups) {
                let (u, v) = (p[0], p[1]);
                ok[k] = u >= u_lo && u < u_hi && v >= v_lo && v < v_hi;
                let (uc, vc) = if ok[k] { (u, v) } else { (u_lo, v_lo) };
                let ((iuk, fu), (ivk, fv)) = (split_floor(uc), split_floor(vc));
                (iu[k], iv[k]) = (iuk, ivk);
                let ((jut, tut), (jvt, tvt)) = (split_floor(fu * phases), split_floor(fv * phases));
                (ju[k], jv[k]) = (jut as u32, jvt as u32);
                (tu[k], tv[k]) = (tut, tvt);
            }
            // Pass 2a: the weights of both axes (stale but valid entries past a tail
            // block's end are recomputed and never read).
            for k in 0..pos.len() {
                lerp(ju[k], tu[k], &mut wx[k]);
                lerp(jv[k], tv[k], &mut wy[k]);
            }
            // Passes 2b + 3: the taps as the portable `interior` sums them (even and
            // odd rows apart, the first pair stored, then `(0 + p[i]) + p[4 + i]` of
            // p = (even + odd) · wx), reduced `(s0 + s2) + (s1 + s3)`; the rest goes to
            // the exact path.
            for (k, (o, p)) in out.iter_mut().zip(pos).enumerate() {
                let v = if ok[k] {
                    let off = (iv[k] as usize + 1 - half) * sw + (iu[k] as usize + 1 - half);
                    let win = &data[off..][..(T - 1) * sw + L];
                    let row = |m: usize| _mm256_loadu_ps(win[m * sw..][..L].as_ptr());
                    let wyk = &wy[k];
                    let mut even = _mm256_mul_ps(_mm256_set1_ps(wyk[0]), row(0));
                    let mut odd = _mm256_mul_ps(_mm256_set1_ps(wyk[1]), row(1));
                    let mut m = 2;
                    while m + 1 < T {
                        even = _mm256_add_ps(even, _mm256_mul_ps(_mm256_set1_ps(wyk[m]), row(m)));
                        odd = _mm256_add_ps(
                            odd,
                            _mm256_mul_ps(_mm256_set1_ps(wyk[m + 1]), row(m + 1)),
                        );
                        m += 2;
                    }
                    let pw =
                        _mm256_mul_ps(_mm256_add_ps(even, odd), _mm256_loadu_ps(wx[k].as_ptr()));
                    let lo = _mm256_castps256_ps128(pw);
                    let hi = _mm256_extractf128_ps::<1>(pw);
                    // s = [s0 s1 s2 s3]; t = [s0 + s2, s1 + s3, ..]; t0 + t1.
                    let s = _mm_add_ps(_mm_add_ps(_mm_setzero_ps(), lo), hi);
                    let t = _mm_add_ps(s, _mm_movehl_ps(s, s));
                    _mm_cvtss_f32(_mm_add_ss(t, _mm_movehdup_ps(t)))
                } else {
                    f32::NAN
                };
                *o = if v.is_finite() {
                    v
                } else {
                    sample::<T, L>(table, src, p[0], p[1])
                };
            }
        }
    }
}
