//! 3×3 and 5×5 median filters, edge pixels replicated.
//!
//! Both fast paths are rows first: every *input* row is sorted horizontally once per
//! block of columns (each pixel's window of 3 or 5 along the row) and kept in a small
//! stack ring while the band walks down, and output rows are made in pairs that share
//! the work of their common input rows. All the arithmetic is `if a < b { a } else { b }`
//! min / max over plain slices at fixed offsets, which LLVM vectorises with lanes =
//! adjacent output pixels (SSE2 `minps`/`maxps` on the default x86_64 target, NEON on
//! aarch64). No allocation: the scratch is stack arrays made once per rayon task.
//!
//! - 3×3: the horizontal triple of each input row is sorted once (3 compare-exchanges);
//!   the median is `med3(max of lows, med3 of mids, min of highs)` over the window's
//!   three rows — exact (Paeth / Smith 1990). Output rows `y, y + 1` share rows `y` and
//!   `y + 1`: one max of lows, one min of highs and one sorted pair of mids serve both,
//!   so a row costs 10 min/max plus 6 for its input row's triple. Bands of `BAND3` rows,
//!   blocks of `CW3` columns (four rows of triples stay in L1).
//! - 5×5: each input row's horizontal window of five is sorted once (9 compare-exchanges),
//!   and each pair of consecutive sorted rows is merged once into a sorted ten (Batcher
//!   odd–even merge, 13 compare-exchanges). Output rows `y, y + 1` have input rows
//!   `y − 1 ..= y + 2` in common: the two merged pairs of those give, by a merge pruned
//!   to ranks 7–12 of the twenty (the 25-median is at rank 12 of the 25, so at most five
//!   of the other row's values lie below it and it is at rank 7–12 among the twenty),
//!   six values; each output is then rank 5 of those six and its own fifth row,
//!   `min over i + j = 6 of max(six[i − 1], row[j − 1])`. `med25_pair` does all of
//!   that for two outputs in 56 min/max (generated straight-line code; it and `merge55`
//!   are checked on every sorted 0/1 input, which by the 0-1 principle covers every
//!   input). Per output pixel: 28 (selection) + 13 (a pair merge per two rows) + ~20
//!   (the input row's sort, with the band's 4 halo rows) ≈ 61 min/max, against 99
//!   compare-exchanges of the classic per-pixel 25-median network. Bands of `BAND5`
//!   rows, blocks of `CW5` columns.
//!
//! On x86_64 the same band code is also compiled with AVX2 + FMA and with AVX-512
//! enabled (`target_feature` copies, no intrinsics), chosen once per process by
//! [`Isa::detect`] (or forced: [`median3_with`], [`median5_with`]); tests run every copy
//! the CPU can run against the scalar references, bit for bit.
//!
//! The SSE2 3×3 is bound by min/max throughput (four pixels per vector); the wider
//! copies do the same work on 8 or 16 lanes. The measured times of each copy beside
//! OpenCV's `cv2.medianBlur` are in docs/bench.md ("Figures moved from source comments").
//!
//! The fast paths expect finite input (NaN orders differently from the reference's
//! `total_cmp`); references are kept as `median3_reference` / `median5_reference`.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};
use crate::kernels::dispatch::{Detected, Isa};

fn median_n<const N: usize>(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    check_same_size("median src/dst", src, dst)?;
    let (w, h) = src.size();
    let r = (N / 2) as isize;
    let mut win = [0.0f32; 25];
    for y in 0..h {
        for x in 0..w {
            let mut n = 0;
            for dy in -r..=r {
                let yy = (y as isize + dy).clamp(0, h as isize - 1) as usize;
                for dx in -r..=r {
                    let xx = (x as isize + dx).clamp(0, w as isize - 1) as usize;
                    win[n] = src.get(xx, yy);
                    n += 1;
                }
            }
            let s = &mut win[..n];
            s.sort_unstable_by(|a, b| a.total_cmp(b));
            dst.set(x, y, s[n / 2]);
        }
    }
    Ok(())
}

/// 3×3 median of `src` into `dst` (scalar reference: sorts every window).
pub fn median3_reference(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    median_n::<3>(src, dst)
}

/// 5×5 median of `src` into `dst` (scalar reference: sorts every window).
pub fn median5_reference(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    median_n::<5>(src, dst)
}

#[inline(always)]
fn mn(a: f32, b: f32) -> f32 {
    // The select is exactly x86 `minps`; on aarch64 it would be a compare and a bit
    // select, where `f32::min` is one `fminnm`. The two differ only on NaN (the fast
    // paths expect finite input) and on which zero of ±0 is returned (equal values).
    #[cfg(target_arch = "aarch64")]
    {
        a.min(b)
    }
    #[cfg(not(target_arch = "aarch64"))]
    {
        if a < b { a } else { b }
    }
}

#[inline(always)]
fn mx(a: f32, b: f32) -> f32 {
    #[cfg(target_arch = "aarch64")]
    {
        a.max(b)
    }
    #[cfg(not(target_arch = "aarch64"))]
    {
        if a > b { a } else { b }
    }
}

#[inline(always)]
fn med3(a: f32, b: f32, c: f32) -> f32 {
    mx(mn(a, b), mn(mx(a, b), c))
}

/// `out[c] = row[clamp(x_start + c, 0, w − 1)]`: a plain copy of the in-range part
/// and the replicated edge pixel outside it.
fn gather_clamped(row: &[f32], x_start: isize, out: &mut [f32]) {
    let w = row.len() as isize;
    let m = out.len() as isize;
    // Output positions whose source lies inside the row: [a, b).
    let a = (-x_start).clamp(0, m) as usize;
    let b = (w - x_start).clamp(a as isize, m) as usize;
    out[..a].fill(row[0]);
    if b > a {
        let s0 = (x_start + a as isize) as usize;
        out[a..b].copy_from_slice(&row[s0..s0 + (b - a)]);
    }
    out[b..].fill(row[row.len() - 1]);
}

/// Columns per 3×3 block: four rows of horizontal triples of a block stay in L1.
const CW3: usize = 256;
/// Output rows per rayon task of the 3×3 path (each band re-sorts 2 halo rows; 16 and
/// 32 measured the same within noise, 32 halves the halo).
const BAND3: usize = 32;

/// Horizontally sorted triples (low, middle, high) of one input row over a block:
/// entry `c` is the sorted `(x − 1, x, x + 1)` for `x = x0 + c`.
struct Tri3 {
    lo: [f32; CW3],
    mid: [f32; CW3],
    hi: [f32; CW3],
}

/// Stack scratch of the 3×3 path (one per rayon task): a ring of four input rows'
/// triples and padded copies of two input rows for edge blocks.
struct Scratch3 {
    t: [Tri3; 4],
    pad: [[f32; CW3 + 2]; 2],
}

impl Scratch3 {
    fn new() -> Self {
        const Z: Tri3 = Tri3 {
            lo: [0.0; CW3],
            mid: [0.0; CW3],
            hi: [0.0; CW3],
        };
        Self {
            t: [Z; 4],
            pad: [[0.0; CW3 + 2]; 2],
        }
    }
}

/// Input columns `x0 − 1 .. x0 + n + 1` of `row`: the row itself inside, a clamped
/// copy in `pad` at the image edges.
#[inline(always)]
fn padded<'a>(row: &'a [f32], x0: usize, n: usize, pad: &'a mut [f32; CW3 + 2]) -> &'a [f32] {
    if x0 >= 1 && x0 + n < row.len() {
        &row[x0 - 1..x0 + n + 1]
    } else {
        gather_clamped(row, x0 as isize - 1, &mut pad[..n + 2]);
        &pad[..n + 2]
    }
}

/// Sorted triple of `(a, b, d)` (3 compare-exchanges).
#[inline(always)]
fn sort3(a: f32, b: f32, d: f32) -> (f32, f32, f32) {
    let (a, b) = (mn(a, b), mx(a, b));
    let (b, d) = (mn(b, d), mx(b, d));
    (mn(a, b), mx(a, b), d)
}

/// Triples of padded row `p` (from [`padded`]) for `n` block columns into `t`.
#[inline(always)]
fn tri_row(p: &[f32], n: usize, t: &mut Tri3) {
    let p = &p[..n + 2];
    let (lo, mid, hi) = (&mut t.lo[..n], &mut t.mid[..n], &mut t.hi[..n]);
    for c in 0..n {
        (lo[c], mid[c], hi[c]) = sort3(p[c], p[c + 1], p[c + 2]);
    }
}

/// Output rows from consecutive input rows 0..3: `t0, t1` are triples already in the
/// ring, rows 2 and 3 come padded (`p2`, `p3`) and their triples are computed here and
/// stored for the next pair. Row `0..2` goes to `o0`, row `1..3` to `o1`; the two share
/// the max / min / sorted pair of rows 1, 2; each is `med3(max of lows, med3 of mids,
/// min of highs)`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn emit3_pair(
    t0: &Tri3,
    t1: &Tri3,
    t2: &mut Tri3,
    t3: &mut Tri3,
    p2: &[f32],
    p3: &[f32],
    n: usize,
    o0: &mut [f32],
    o1: &mut [f32],
) {
    let (o0, o1, p2, p3) = (&mut o0[..n], &mut o1[..n], &p2[..n + 2], &p3[..n + 2]);
    let (l0, m0, h0) = (&t0.lo[..n], &t0.mid[..n], &t0.hi[..n]);
    let (l1, m1, h1) = (&t1.lo[..n], &t1.mid[..n], &t1.hi[..n]);
    let (l2, m2, h2) = (&mut t2.lo[..n], &mut t2.mid[..n], &mut t2.hi[..n]);
    let (l3, m3, h3) = (&mut t3.lo[..n], &mut t3.mid[..n], &mut t3.hi[..n]);
    for c in 0..n {
        let (a2, b2, c2) = sort3(p2[c], p2[c + 1], p2[c + 2]);
        let (a3, b3, c3) = sort3(p3[c], p3[c + 1], p3[c + 2]);
        (l2[c], m2[c], h2[c]) = (a2, b2, c2);
        (l3[c], m3[c], h3[c]) = (a3, b3, c3);
        let lo = mx(l1[c], a2);
        let hi = mn(h1[c], c2);
        let (p, q) = (mn(m1[c], b2), mx(m1[c], b2));
        o0[c] = med3(mx(lo, l0[c]), mx(p, mn(q, m0[c])), mn(hi, h0[c]));
        o1[c] = med3(mx(lo, a3), mx(p, mn(q, b3)), mn(hi, c3));
    }
}

/// One output row from the triples of input rows `t0, t1, t2`.
#[inline(always)]
fn emit3_one(t: [&Tri3; 3], n: usize, o: &mut [f32]) {
    let [t0, t1, t2] = t;
    for (c, o) in o[..n].iter_mut().enumerate() {
        let lo = mx(mx(t0.lo[c], t1.lo[c]), t2.lo[c]);
        let hi = mn(mn(t0.hi[c], t1.hi[c]), t2.hi[c]);
        let mid = med3(t0.mid[c], t1.mid[c], t2.mid[c]);
        *o = med3(lo, mid, hi);
    }
}

/// The 3×3 median of the band of output rows starting at `y0` (`out`, row-major).
#[inline(always)]
fn median3_band(src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch3) {
    let (w, h) = src.size();
    let rows = out.len() / w;
    // Input row of padded index j (band row j − 1), clamped; its ring slot is j % 4.
    let row = |j: usize| src.row((y0 + j).saturating_sub(1).min(h - 1));
    let mut x0 = 0;
    while x0 < w {
        let n = CW3.min(w - x0);
        let [pad0, pad1] = &mut s.pad;
        tri_row(padded(row(0), x0, n, pad0), n, &mut s.t[0]);
        tri_row(padded(row(1), x0, n, pad0), n, &mut s.t[1]);
        let mut k = 0;
        while k + 2 <= rows {
            // k is even: the ring holds rows k, k + 1 in slots (k % 4, k % 4 + 1).
            let [a, b, c, d] = &mut s.t;
            let (t0, t1, t2, t3) = if k % 4 == 0 {
                (a, b, c, d)
            } else {
                (c, d, a, b)
            };
            let p2 = padded(row(k + 2), x0, n, pad0);
            let p3 = padded(row(k + 3), x0, n, pad1);
            let (o0, o1) = out[k * w..(k + 2) * w].split_at_mut(w);
            emit3_pair(t0, t1, t2, t3, p2, p3, n, &mut o0[x0..], &mut o1[x0..]);
            k += 2;
        }
        if k < rows {
            let [a, b, c, d] = &mut s.t;
            let (t0, t1, t2) = if k % 4 == 0 { (a, b, c) } else { (c, d, a) };
            tri_row(padded(row(k + 2), x0, n, pad0), n, t2);
            emit3_one([t0, t1, t2], n, &mut out[k * w + x0..]);
        }
        x0 += n;
    }
}

/// Columns per 5×5 block: the ring of sorted rows and the two pair merges of a block
/// are 60 arrays of `CW5` floats, 15 KiB, half of L1 (narrower blocks measured slower,
/// wider ones no faster; 64 leaves room for an SMT sibling; the block widths measured
/// are in docs/bench.md).
const CW5: usize = 64;
/// Output rows per rayon task of the 5×5 path (each band re-sorts 4 halo rows; 32 and
/// 64 measured the same within noise).
const BAND5: usize = 32;
/// Slots in the ring of horizontally sorted input rows (6 are live at a time).
const RING5: usize = 8;

/// The five horizontally sorted values of one input row over a block: `v[i][c]` is the
/// `i`-th smallest of pixels `x − 2 ..= x + 2` for `x = x0 + c`.
type Sorted5 = [[f32; CW5]; 5];
/// Two consecutive sorted rows merged: `v[i][c]` is the `i`-th smallest of their ten.
type Merged10 = [[f32; CW5]; 10];

/// Stack scratch of the 5×5 path, one per rayon task.
struct Scratch5 {
    rows: [Sorted5; RING5],
    pairs: [Merged10; 2],
    pad: [f32; CW5 + 4],
    sink: [f32; CW5],
}

impl Scratch5 {
    fn new() -> Self {
        Self {
            rows: [[[0.0; CW5]; 5]; RING5],
            pairs: [[[0.0; CW5]; 10]; 2],
            pad: [0.0; CW5 + 4],
            sink: [0.0; CW5],
        }
    }
}

const SORT5: [(usize, usize); 9] = [
    (0, 1),
    (3, 4),
    (2, 4),
    (2, 3),
    (1, 4),
    (0, 3),
    (0, 2),
    (1, 3),
    (1, 2),
];

#[inline(always)]
fn sort5(mut v: [f32; 5]) -> [f32; 5] {
    for (i, j) in SORT5 {
        let (a, b) = (v[i], v[j]);
        (v[i], v[j]) = (mn(a, b), mx(a, b));
    }
    v
}

/// Merges two sorted quintuples (Batcher's odd–even merge, 13 compare-exchanges).
#[inline(always)]
#[rustfmt::skip]
fn merge55(p: [f32; 5], q: [f32; 5]) -> [f32; 10] {
    let t0 = mn(p[0], q[0]);
    let t1 = mx(p[0], q[0]);
    let t2 = mn(p[4], q[4]);
    let t3 = mx(p[4], q[4]);
    let t4 = mn(t2, t1);
    let t5 = mx(t2, t1);
    let t6 = mn(p[2], q[2]);
    let t7 = mx(p[2], q[2]);
    let t8 = mn(t6, t4);
    let t9 = mx(t6, t4);
    let t10 = mn(t7, t5);
    let t11 = mx(t7, t5);
    let t12 = mn(p[1], q[1]);
    let t13 = mx(p[1], q[1]);
    let t14 = mn(p[3], q[3]);
    let t15 = mx(p[3], q[3]);
    let t16 = mn(t14, t13);
    let t17 = mx(t14, t13);
    let t18 = mn(t12, t8);
    let t19 = mx(t12, t8);
    let t20 = mn(t16, t9);
    let t21 = mx(t16, t9);
    let t22 = mn(t17, t10);
    let t23 = mx(t17, t10);
    let t24 = mn(t15, t11);
    let t25 = mx(t15, t11);
    [t0, t18, t19, t20, t21, t22, t23, t24, t25, t3]
}

/// Medians of `p ∪ q ∪ a` and `p ∪ q ∪ f` (all sorted; 56 min/max): ranks 7–12 of
/// the merged `p ∪ q` (pruned odd–even merge), then rank 5 of those six and `a` (or `f`)
/// as `min over i + j = 6 of max(core[i − 1], a[j − 1])`.
#[inline(always)]
#[rustfmt::skip]
fn med25_pair(p: &[f32; 10], q: &[f32; 10], a: &[f32; 5], f: &[f32; 5]) -> (f32, f32) {
    let t1 = mx(p[0], q[0]);
    let t2 = mn(p[8], q[8]);
    let t4 = mn(t2, t1);
    let t5 = mx(t2, t1);
    let t6 = mn(p[4], q[4]);
    let t7 = mx(p[4], q[4]);
    let t9 = mx(t6, t4);
    let t10 = mn(t7, t5);
    let t13 = mx(p[2], q[2]);
    let t14 = mn(p[6], q[6]);
    let t16 = mn(t14, t13);
    let t17 = mx(t14, t13);
    let t21 = mx(t16, t9);
    let t22 = mn(t17, t10);
    let t23 = mx(t17, t10);
    let t27 = mx(p[1], q[1]);
    let t28 = mn(p[9], q[9]);
    let t30 = mn(t28, t27);
    let t31 = mx(t28, t27);
    let t32 = mn(p[5], q[5]);
    let t33 = mx(p[5], q[5]);
    let t35 = mx(t32, t30);
    let t36 = mn(t33, t31);
    let t39 = mx(p[3], q[3]);
    let t40 = mn(p[7], q[7]);
    let t42 = mn(t40, t39);
    let t43 = mx(t40, t39);
    let t46 = mn(t42, t35);
    let t47 = mx(t42, t35);
    let t48 = mn(t43, t36);
    let t58 = mn(t46, t21);
    let t59 = mx(t46, t21);
    let t60 = mn(t47, t22);
    let t61 = mx(t47, t22);
    let t62 = mn(t48, t23);
    let t63 = mx(t48, t23);
    let t70 = mx(t58, a[4]);
    let t71 = mx(t59, a[3]);
    let t72 = mx(t60, a[2]);
    let t73 = mx(t61, a[1]);
    let t74 = mx(t62, a[0]);
    let t75 = mn(t70, t71);
    let t76 = mn(t72, t73);
    let t77 = mn(t74, t63);
    let t78 = mn(t75, t76);
    let t79 = mn(t78, t77);
    let t80 = mx(t58, f[4]);
    let t81 = mx(t59, f[3]);
    let t82 = mx(t60, f[2]);
    let t83 = mx(t61, f[1]);
    let t84 = mx(t62, f[0]);
    let t85 = mn(t80, t81);
    let t86 = mn(t82, t83);
    let t87 = mn(t84, t63);
    let t88 = mn(t85, t86);
    let t89 = mn(t88, t87);
    (t79, t89)
}

/// Sorts each window of five horizontally adjacent pixels of `row` for block columns
/// `x0 .. x0 + n` (9 compare-exchanges).
#[inline(always)]
fn sort_row5(row: &[f32], x0: usize, n: usize, pad: &mut [f32; CW5 + 4], out: &mut Sorted5) {
    let w = row.len();
    let p: &[f32] = if x0 >= 2 && x0 + n + 2 <= w {
        &row[x0 - 2..x0 + n + 2]
    } else {
        gather_clamped(row, x0 as isize - 2, &mut pad[..n + 4]);
        &pad[..n + 4]
    };
    let p = &p[..n + 4];
    let [o0, o1, o2, o3, o4] = out;
    let (o0, o1, o2, o3, o4) = (
        &mut o0[..n],
        &mut o1[..n],
        &mut o2[..n],
        &mut o3[..n],
        &mut o4[..n],
    );
    for c in 0..n {
        let v = sort5([p[c], p[c + 1], p[c + 2], p[c + 3], p[c + 4]]);
        (o0[c], o1[c], o2[c], o3[c], o4[c]) = (v[0], v[1], v[2], v[3], v[4]);
    }
}

/// Merges two sorted rows into a sorted ten.
#[inline(always)]
fn merge_rows(a: &Sorted5, b: &Sorted5, n: usize, out: &mut Merged10) {
    for c in 0..n {
        let m = merge55(
            [a[0][c], a[1][c], a[2][c], a[3][c], a[4][c]],
            [b[0][c], b[1][c], b[2][c], b[3][c], b[4][c]],
        );
        for (o, v) in out.iter_mut().zip(m) {
            o[c] = v;
        }
    }
}

/// Output rows `k` and `k + 1` of a block: `p` merges input rows `k − 1, k`, `q` rows
/// `k + 1, k + 2`, `a` is row `k − 2` and `f` row `k + 3`.
#[inline(always)]
fn emit5_pair(
    p: &Merged10,
    q: &Merged10,
    a: &Sorted5,
    f: &Sorted5,
    n: usize,
    o0: &mut [f32],
    o1: &mut [f32],
) {
    let (o0, o1) = (&mut o0[..n], &mut o1[..n]);
    for c in 0..n {
        let pv: [f32; 10] = core::array::from_fn(|i| p[i][c]);
        let qv: [f32; 10] = core::array::from_fn(|i| q[i][c]);
        let av: [f32; 5] = core::array::from_fn(|i| a[i][c]);
        let fv: [f32; 5] = core::array::from_fn(|i| f[i][c]);
        (o0[c], o1[c]) = med25_pair(&pv, &qv, &av, &fv);
    }
}

/// The 5×5 median of the band of output rows starting at `y0` (`out`, row-major).
#[inline(always)]
fn median5_band(src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch5) {
    let (w, h) = src.size();
    let rows = out.len() / w;
    // Input row of padded index j (band row j − 2), clamped to the image; ring slot j % RING5.
    let row = |j: usize| src.row((y0 + j).saturating_sub(2).min(h - 1));
    let mut x0 = 0;
    while x0 < w {
        let n = CW5.min(w - x0);
        for j in 0..4 {
            sort_row5(row(j), x0, n, &mut s.pad, &mut s.rows[j]);
        }
        {
            let [r1, r2] = [1, 2].map(|j| &s.rows[j]);
            merge_rows(r1, r2, n, &mut s.pairs[0]);
        }
        let mut k = 0;
        while k < rows {
            // Needs padded rows k .. k + 5; k .. k + 3 are sorted, p merges k + 1, k + 2.
            sort_row5(row(k + 4), x0, n, &mut s.pad, &mut s.rows[(k + 4) % RING5]);
            sort_row5(row(k + 5), x0, n, &mut s.pad, &mut s.rows[(k + 5) % RING5]);
            let (pi, qi) = ((k / 2) % 2, (k / 2 + 1) % 2);
            {
                let (r3, r4) = (&s.rows[(k + 3) % RING5], &s.rows[(k + 4) % RING5]);
                merge_rows(r3, r4, n, &mut s.pairs[qi]);
            }
            let (a, f) = (&s.rows[k % RING5], &s.rows[(k + 5) % RING5]);
            let (o0, rest) = out[k * w..].split_at_mut(w);
            let o1: &mut [f32] = if k + 1 < rows {
                &mut rest[x0..]
            } else {
                &mut s.sink[..]
            };
            emit5_pair(&s.pairs[pi], &s.pairs[qi], a, f, n, &mut o0[x0..], o1);
            k += 2;
        }
        x0 += n;
    }
}

/// The band code compiled with AVX2 + FMA (8 f32 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn median3_band_avx2(src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch3) {
    median3_band(src, y0, out, s);
}

/// The band code compiled with AVX-512 F/BW (16 f32 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
fn median3_band_avx512(src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch3) {
    median3_band(src, y0, out, s);
}

/// The band code compiled with AVX2 + FMA (8 f32 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn median5_band_avx2(src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch5) {
    median5_band(src, y0, out, s);
}

/// The band code compiled with AVX-512 F/BW (16 f32 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
fn median5_band_avx512(src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch5) {
    median5_band(src, y0, out, s);
}

/// One band of the 3×3 median with the chosen copy of the code.
#[allow(unsafe_code)]
fn band3(isa: Detected, src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch3) {
    match isa.isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: a `Detected` of `Avx2` is only made by `Isa::check` after
            // `is_x86_feature_detected!` found avx2 and fma, all this copy enables.
            unsafe { median3_band_avx2(src, y0, out, s) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: a `Detected` of `Avx512` is only made by `Isa::check` after
            // avx512f, avx512bw, avx2 and fma were detected, all this copy enables.
            unsafe { median3_band_avx512(src, y0, out, s) }
        }
        _ => median3_band(src, y0, out, s),
    }
}

/// One band of the 5×5 median with the chosen copy of the code.
#[allow(unsafe_code)]
fn band5(isa: Detected, src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch5) {
    match isa.isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: a `Detected` of `Avx2` is only made by `Isa::check` after
            // `is_x86_feature_detected!` found avx2 and fma, all this copy enables.
            unsafe { median5_band_avx2(src, y0, out, s) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: a `Detected` of `Avx512` is only made by `Isa::check` after
            // avx512f, avx512bw, avx2 and fma were detected, all this copy enables.
            unsafe { median5_band_avx512(src, y0, out, s) }
        }
        _ => median5_band(src, y0, out, s),
    }
}

/// [`median3`] with a given instruction set's copy of the code (tests, benches).
pub fn median3_with(
    isa: Detected,
    src: &Image<f32>,
    dst: &mut Image<f32>,
) -> Result<(), CoreError> {
    check_same_size("median src/dst", src, dst)?;
    let w = src.width();
    if w == 0 {
        return Ok(());
    }
    dst.as_mut_slice()
        .par_chunks_mut(w * BAND3)
        .enumerate()
        .for_each_init(Scratch3::new, |s, (blk, out)| {
            band3(isa, src, blk * BAND3, out, s)
        });
    Ok(())
}

/// [`median5`] with a given instruction set's copy of the code (tests, benches).
pub fn median5_with(
    isa: Detected,
    src: &Image<f32>,
    dst: &mut Image<f32>,
) -> Result<(), CoreError> {
    check_same_size("median src/dst", src, dst)?;
    let w = src.width();
    if w == 0 {
        return Ok(());
    }
    dst.as_mut_slice()
        .par_chunks_mut(w * BAND5)
        .enumerate()
        .for_each_init(Scratch5::new, |s, (blk, out)| {
            band5(isa, src, blk * BAND5, out, s)
        });
    Ok(())
}

/// 3×3 median of `src` into `dst` (fast path, [`Isa::detect`]'s copy; finite input).
pub fn median3(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    median3_with(Isa::detect(), src, dst)
}

/// 5×5 median of `src` into `dst` (fast path, [`Isa::detect`]'s copy; finite input).
pub fn median5(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    median5_with(Isa::detect(), src, dst)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use irfront_testkit::rng::{Generator, XorShift64};

    #[test]
    fn removes_impulse() {
        let mut src = Image::new(9, 9, 1.0f32);
        src.set(4, 4, 100.0);
        let mut dst = Image::new(9, 9, 0.0f32);
        median3(&src, &mut dst).unwrap();
        assert_eq!(dst.get(4, 4), 1.0);
        median5(&src, &mut dst).unwrap();
        assert_eq!(dst.get(4, 4), 1.0);
    }

    #[test]
    fn sort5_sorts_every_binary_input() {
        for bits in 0..32u32 {
            let mut v: [f32; 5] = core::array::from_fn(|i| ((bits >> i) & 1) as f32);
            for (i, j) in SORT5 {
                let (a, b) = (v[i], v[j]);
                (v[i], v[j]) = (mn(a, b), mx(a, b));
            }
            assert!(v.windows(2).all(|p| p[0] <= p[1]), "{bits:05b}");
        }
    }

    fn noisy(w: usize, h: usize, levels: u32) -> Image<f32> {
        let mut rng = XorShift64::new(0x1234_5678_9abc_def1);
        let data = (0..w * h)
            .map(|_| ((rng.next_u64() >> 33) as u32 % levels) as f32)
            .collect();
        Image::from_vec(w, h, data).unwrap()
    }

    /// Every copy of the code this CPU can run (on this x86_64 machine: scalar, SSE2,
    /// AVX2, AVX-512; NEON under the aarch64 qemu run).
    fn isas() -> Vec<Detected> {
        Isa::available().collect()
    }

    fn check(w: usize, h: usize, levels: u32) {
        let src = noisy(w, h, levels);
        let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        median3_reference(&src, &mut b).unwrap();
        for isa in isas() {
            a.fill(f32::NAN);
            median3_with(isa, &src, &mut a).unwrap();
            assert_eq!(a, b, "3x3 {w}x{h} levels {levels} {isa:?}");
        }
        median5_reference(&src, &mut b).unwrap();
        for isa in isas() {
            a.fill(f32::NAN);
            median5_with(isa, &src, &mut a).unwrap();
            assert_eq!(a, b, "5x5 {w}x{h} levels {levels} {isa:?}");
        }
    }

    #[test]
    fn fast_equals_reference() {
        // Few levels → many ties; many levels → all distinct; odd sizes hit every edge.
        for &(w, h, levels) in &[
            (1, 1, 5),
            (2, 3, 5),
            (7, 5, 3),
            (70, 41, 4),
            (131, 67, 1 << 20),
        ] {
            check(w, h, levels);
        }
    }

    #[test]
    fn thin_and_odd_sizes_equal_reference() {
        // 1-px-wide / tall, widths that are not a multiple of any lane count, and sizes
        // one either side of the block widths and band heights.
        let sizes = [
            (1, 2),
            (2, 1),
            (1, 40),
            (40, 1),
            (3, 3),
            (4, 4),
            (5, 2),
            (6, 7),
            (9, 11),
            (13, 1),
            (17, 3),
            (CW5 - 1, 5),
            (CW5 + 1, 4),
            (CW3 - 1, 3),
            (CW3, 2),
            (CW3 + 1, 5),
            (2 * CW3 + 3, 3),
            (11, BAND3 - 1),
            (7, BAND3 + 1),
            (9, 2 * BAND5 + 1),
            (5, BAND5 + 3),
        ];
        for (w, h) in sizes {
            check(w, h, 3);
            check(w, h, 1 << 20);
        }
    }

    #[test]
    fn gather_clamped_replicates_edges() {
        let row = [1.0, 2.0, 3.0];
        let mut out = [0.0; 7];
        gather_clamped(&row, -2, &mut out);
        assert_eq!(out, [1.0, 1.0, 1.0, 2.0, 3.0, 3.0, 3.0]);
        let mut out = [0.0; 2];
        gather_clamped(&row, 5, &mut out);
        assert_eq!(out, [3.0, 3.0]);
        gather_clamped(&row, -9, &mut out);
        assert_eq!(out, [1.0, 1.0]);
    }

    /// A sorted 0/1 list of `len` with its first 1 at `ones_from`.
    fn step<const N: usize>(ones_from: usize) -> [f32; N] {
        core::array::from_fn(|i| f32::from(u8::from(i >= ones_from)))
    }

    #[test]
    fn merge55_merges_every_binary_input() {
        // 0-1 principle: a min/max network that is right on every 0/1 input (of the
        // sorted form it assumes) is right on every input.
        for zp in 0..=5 {
            for zq in 0..=5 {
                let (p, q) = (step::<5>(zp), step::<5>(zq));
                let mut all: Vec<f32> = p.iter().chain(&q).copied().collect();
                all.sort_by(f32::total_cmp);
                assert_eq!(merge55(p, q).to_vec(), all, "{zp} {zq}");
            }
        }
    }

    #[test]
    fn med25_pair_is_the_median_on_every_binary_input() {
        for zp in 0..=10 {
            for zq in 0..=10 {
                for za in 0..=5 {
                    for zf in 0..=5 {
                        let (p, q) = (step::<10>(zp), step::<10>(zq));
                        let (a, f) = (step::<5>(za), step::<5>(zf));
                        let med = |x: &[f32; 5]| {
                            let mut all: Vec<f32> = p.iter().chain(&q).chain(x).copied().collect();
                            all.sort_by(f32::total_cmp);
                            all[12]
                        };
                        assert_eq!(med25_pair(&p, &q, &a, &f), (med(&a), med(&f)));
                    }
                }
            }
        }
    }
}
