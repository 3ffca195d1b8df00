//! 3×3 and 5×5 median filters, edge pixels replicated.
//!
//! Fast paths (rayon over row blocks, no allocation):
//! - 3×3: each column triple is sorted once (3 compare-exchanges) and shared by the three
//!   windows that contain it; the median is then `med3(max of lows, med3 of mids, min of
//!   highs)` — exact (Paeth / Smith 1990).
//! - 5×5: each column of five is sorted once (9 compare-exchanges) and shared; per pixel
//!   the five rows of the column-sorted window are sorted (a column-sorted then
//!   row-sorted matrix stays column-sorted), after which element (i, j) has at least
//!   (i+1)(j+1) elements ≤ it and (5−i)(5−j) ≥ it, so only 13 candidates can be the
//!   median and it is their median (found by forgetful selection).
//!
//! The fast paths expect finite input (NaN orders differently from the reference's
//! `total_cmp`); references are kept as `median3_reference` / `median5_reference`.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Pixels per inner block: the presorted columns of a block live on the stack.
const CHUNK: usize = 64;
/// Rows per rayon task.
const ROWS_PER_TASK: usize = 16;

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
    if a < b { a } else { b }
}

#[inline(always)]
fn mx(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

#[inline(always)]
fn med3(a: f32, b: f32, c: f32) -> f32 {
    mx(mn(a, b), mn(mx(a, b), c))
}

fn rows_parallel(
    src: &Image<f32>,
    dst: &mut Image<f32>,
    row: impl Fn(&Image<f32>, usize, &mut [f32]) + Sync,
) -> Result<(), CoreError> {
    check_same_size("median src/dst", src, dst)?;
    let w = src.width();
    if w == 0 {
        return Ok(());
    }
    dst.as_mut_slice()
        .par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(blk, out)| {
            for (k, o) in out.chunks_mut(w).enumerate() {
                row(src, blk * ROWS_PER_TASK + k, o);
            }
        });
    Ok(())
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
/// Output rows per rayon task of the 3×3 path.
const BAND3: usize = 16;

/// Horizontally sorted triples (low, middle, high) of one input row over a block:
/// entry `c` is the sorted `(x − 1, x, x + 1)` for `x = x0 + c`.
struct Tri3 {
    lo: [f32; CW3],
    mid: [f32; CW3],
    hi: [f32; CW3],
}

/// Stack scratch of the 3×3 path (one per rayon task): a ring of four input rows'
/// triples and a padded copy of an edge block's input row.
struct Scratch3 {
    t: [Tri3; 4],
    pad: [f32; CW3 + 2],
}

impl Scratch3 {
    fn new() -> Self {
        Self {
            t: core::array::from_fn(|_| Tri3 {
                lo: [0.0; CW3],
                mid: [0.0; CW3],
                hi: [0.0; CW3],
            }),
            pad: [0.0; CW3 + 2],
        }
    }
}

/// Triples of `row` for block columns `x0 .. x0 + n` into `t` (3 compare-exchanges).
#[inline(always)]
fn tri_row(row: &[f32], x0: usize, n: usize, pad: &mut [f32; CW3 + 2], t: &mut Tri3) {
    let w = row.len();
    let p: &[f32] = if x0 >= 1 && x0 + n < w {
        &row[x0 - 1..x0 + n + 1]
    } else {
        gather_clamped(row, x0 as isize - 1, &mut pad[..n + 2]);
        &pad[..n + 2]
    };
    let (lo, mid, hi) = (&mut t.lo[..n], &mut t.mid[..n], &mut t.hi[..n]);
    for c in 0..n {
        let (a, b, d) = (p[c], p[c + 1], p[c + 2]);
        let (a, b) = (mn(a, b), mx(a, b));
        let (b, d) = (mn(b, d), mx(b, d));
        lo[c] = mn(a, b);
        mid[c] = mx(a, b);
        hi[c] = d;
    }
}

/// Output rows from the triples of input rows `t0, t1, t2, t3` (consecutive): row
/// `t0..t2` into `o0` and row `t1..t3` into `o1`, sharing the max / min / sorted pair of
/// their common rows `t1, t2`; then `med3(max of lows, med3 of mids, min of highs)`.
#[inline(always)]
fn emit3_pair(t: [&Tri3; 4], n: usize, o0: &mut [f32], o1: &mut [f32]) {
    let (o0, o1) = (&mut o0[..n], &mut o1[..n]);
    let [t0, t1, t2, t3] = t;
    for c in 0..n {
        let lo = mx(t1.lo[c], t2.lo[c]);
        let hi = mn(t1.hi[c], t2.hi[c]);
        let (p, q) = (mn(t1.mid[c], t2.mid[c]), mx(t1.mid[c], t2.mid[c]));
        o0[c] = med3(mx(lo, t0.lo[c]), mx(p, mn(q, t0.mid[c])), mn(hi, t0.hi[c]));
        o1[c] = med3(mx(lo, t3.lo[c]), mx(p, mn(q, t3.mid[c])), mn(hi, t3.hi[c]));
    }
}

/// One output row from the triples of input rows `t0, t1, t2`.
#[inline(always)]
fn emit3_one(t: [&Tri3; 3], n: usize, o: &mut [f32]) {
    let o = &mut o[..n];
    let [t0, t1, t2] = t;
    for c in 0..n {
        let lo = mx(mx(t0.lo[c], t1.lo[c]), t2.lo[c]);
        let hi = mn(mn(t0.hi[c], t1.hi[c]), t2.hi[c]);
        let mid = med3(t0.mid[c], t1.mid[c], t2.mid[c]);
        o[c] = med3(lo, mid, hi);
    }
}

/// The 3×3 median of the band of output rows starting at `y0` (`out`, row-major).
fn median3_band(src: &Image<f32>, y0: usize, out: &mut [f32], s: &mut Scratch3) {
    let (w, h) = src.size();
    let rows = out.len() / w;
    // Input row of band-relative index j ∈ −1 ..= rows, clamped to the image.
    let row = |j: usize| src.row((y0 + j).saturating_sub(1).min(h - 1));
    let mut x0 = 0;
    while x0 < w {
        let n = CW3.min(w - x0);
        // Ring slot of padded input index j (input row y0 + j − 1) is j % 4.
        tri_row(row(0), x0, n, &mut s.pad, &mut s.t[0]);
        tri_row(row(1), x0, n, &mut s.pad, &mut s.t[1]);
        let mut k = 0;
        while k + 2 <= rows {
            tri_row(row(k + 2), x0, n, &mut s.pad, &mut s.t[(k + 2) % 4]);
            tri_row(row(k + 3), x0, n, &mut s.pad, &mut s.t[(k + 3) % 4]);
            let t = [0, 1, 2, 3].map(|i| &s.t[(k + i) % 4]);
            let (o0, o1) = out[k * w..(k + 2) * w].split_at_mut(w);
            emit3_pair(t, n, &mut o0[x0..], &mut o1[x0..]);
            k += 2;
        }
        if k < rows {
            tri_row(row(k + 2), x0, n, &mut s.pad, &mut s.t[(k + 2) % 4]);
            let t = [0, 1, 2].map(|i| &s.t[(k + i) % 4]);
            emit3_one(t, n, &mut out[k * w + x0..]);
        }
        x0 += n;
    }
}

/// `K` lanes of `CHUNK` pixels: the 5×5 fast path works on whole arrays (structure of
/// arrays), so every compare-exchange is a vectorised min/max over a block of pixels.
type Lanes<const K: usize> = [[f32; CHUNK]; K];

#[inline(always)]
fn cx_lanes<const K: usize>(v: &mut Lanes<K>, i: usize, j: usize) {
    let (lo, hi) = v.split_at_mut(j);
    let (a, b) = (&mut lo[i], &mut hi[0]);
    for x in 0..CHUNK {
        let (p, q) = (a[x], b[x]);
        a[x] = mn(p, q);
        b[x] = mx(p, q);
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

/// Window index r·5 + j of the 13 median candidates after column and row sorts.
const CANDIDATES: [usize; 13] = [3, 4, 7, 8, 9, 11, 12, 13, 15, 16, 17, 20, 21];

fn median5_row(src: &Image<f32>, y: usize, out: &mut [f32]) {
    let (w, h) = src.size();
    let rows: [&[f32]; 5] = core::array::from_fn(|k| src.row((y + k).saturating_sub(2).min(h - 1)));
    // Column-sorted values for CHUNK + 4 columns, padded to whole lanes.
    let mut col: [[f32; CHUNK + 4]; 5] = [[0.0; CHUNK + 4]; 5];
    let mut win: Lanes<25> = [[0.0; CHUNK]; 25];
    let mut cand: Lanes<13> = [[0.0; CHUNK]; 13];
    let mut x0 = 0;
    while x0 < w {
        let n = CHUNK.min(w - x0);
        for (r, c) in col.iter_mut().enumerate() {
            if x0 >= 2 && x0 + n + 2 <= w {
                // Interior block: a plain copy instead of a clamped gather.
                c[..n + 4].copy_from_slice(&rows[r][x0 - 2..x0 + n + 2]);
            } else {
                for (k, v) in c.iter_mut().enumerate().take(n + 4) {
                    *v = rows[r][(x0 + k).saturating_sub(2).min(w - 1)];
                }
            }
        }
        for (i, j) in SORT5 {
            let (lo, hi) = col.split_at_mut(j);
            for k in 0..CHUNK + 4 {
                let (p, q) = (lo[i][k], hi[0][k]);
                lo[i][k] = mn(p, q);
                hi[0][k] = mx(p, q);
            }
        }
        for r in 0..5 {
            for j in 0..5 {
                win[r * 5 + j].copy_from_slice(&col[r][j..j + CHUNK]);
            }
        }
        for r in 0..5 {
            for (i, j) in SORT5 {
                cx_lanes(&mut win, r * 5 + i, r * 5 + j);
            }
        }
        for (c, &k) in cand.iter_mut().zip(CANDIDATES.iter()) {
            *c = win[k];
        }
        // Median of the 13 by forgetful selection: keep 8, drop min and max, add one, …
        let (mut lo, hi) = (0, 8);
        for next in 8..13 {
            for i in lo + 1..hi {
                cx_lanes(&mut cand, lo, i);
            }
            for i in lo + 1..hi - 1 {
                cx_lanes(&mut cand, i, hi - 1);
            }
            cand[hi - 1] = cand[next];
            lo += 1;
        }
        for i in 0..n {
            out[x0 + i] = med3(cand[lo][i], cand[lo + 1][i], cand[lo + 2][i]);
        }
        x0 += n;
    }
}

/// 3×3 median of `src` into `dst` (fast path; finite input).
pub fn median3(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    check_same_size("median src/dst", src, dst)?;
    let w = src.width();
    if w == 0 {
        return Ok(());
    }
    dst.as_mut_slice()
        .par_chunks_mut(w * BAND3)
        .enumerate()
        .for_each(|(blk, out)| median3_band(src, blk * BAND3, out, &mut Scratch3::new()));
    Ok(())
}

/// 5×5 median of `src` into `dst` (fast path; finite input).
pub fn median5(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    rows_parallel(src, dst, median5_row)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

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
        let mut s = 0x1234_5678_9abc_def1u64;
        let data = (0..w * h)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                ((s >> 33) as u32 % levels) as f32
            })
            .collect();
        Image::from_vec(w, h, data).unwrap()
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
            let src = noisy(w, h, levels);
            let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            median3(&src, &mut a).unwrap();
            median3_reference(&src, &mut b).unwrap();
            assert_eq!(a, b, "3x3 {w}x{h}");
            median5(&src, &mut a).unwrap();
            median5_reference(&src, &mut b).unwrap();
            assert_eq!(a, b, "5x5 {w}x{h}");
        }
    }
}
