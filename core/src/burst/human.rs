//! The human-readable image (paper §7): the %-variation average with an approximate
//! DC component added back, histogram-equalised to the full 16 bits.
//!
//! **DC image.** From the burst's front, laminar cells (x < x_front) are 0 and turbulent
//! cells carry the level D. D defaults to the level implied by the measured jump J of
//! the averaged %-variation across the front (median over rows of the mean over
//! [x_f − 3, x_f − 1] mm minus the mean over [x_f + 1, x_f + 3] mm): if the low-pass at
//! the front sits midway between the laminar and turbulent levels, a relative DC step D
//! produces `J = −2D / (2 + D)`, hence `D = −2J / (2 + J)`. Rows without a front are
//! filled by the NaN-aware low-pass from their neighbours. The DC image is low-passed with
//! the Gaussian that high-passed the original (σ converted from sensor to grid pixels,
//! [`HumanImage::sigma_grid_px`]) and added to the average; the sum is equalised on
//! floats and scaled to 0..=65535 (NaN → 0).
//!
//! **Coarse DC blur.** The DC image is smooth on the scale of σ (≈ 48 grid px), so it
//! is built directly as box averages over [`HumanImage::factor`]² cells (analytically:
//! per row, the share of the cell's columns right of the front), low-passed there with
//! σ / factor (NaN-aware, rows without a front are masks), and bilinearly interpolated
//! back while adding it to the average. factor = ⌊σ / 6⌋ in 1..=8: the box adds
//! (f² − 1)/12 px² to σ² (σ 48.00 → 48.05) and the interpolation error is ≈ f²/8 · |D″|
//! ≤ 1e-3 · |D|; test `coarse_dc_matches_full_resolution` bounds the whole difference
//! to the full-resolution masked blur: ≤ 5.4 % of |D| within σ of the border (the
//! edge replication acts on cell means instead of fine rows), ≤ 2.5 % beyond. (It
//! replaced two full-resolution recursive blurs; the render times are in
//! `docs/bench.md`, § Figures moved from source comments.)
//!
//! **Three passes over the grid** ([`HumanImage::render_burst`], what the pipeline
//! runs; [`HumanImage::render`] is the same from a finished average):
//! 1. per row: the burst average from the sums (written out: it is a product), then
//!    `lp = average + DC`, with the DC row a lerp of two rows of the blurred coarse DC
//!    already interpolated along x (`coarse_x`, built once per burst on the coarse
//!    rows: no per-cell gather), and the finite range of `lp`;
//! 2. the fine histogram of `lp` ([`BINS`] bins over the range, [`PARTS`] partial
//!    histograms in parallel) and its cumulative counts;
//! 3. per cell the interpolated rank, scaled to 0..=65535 and rounded, straight to u16.
//!
//! Bins, rank interpolation and arithmetic are those of `HistEq::process` followed by
//! `f32::round`, so the output is bit-identical to equalising on floats and scaling
//! (test `fused_render_matches_reference`, against the previous implementation
//! verbatim). What changed against that: no separate average, range and u16 passes and
//! no float equalised image (6 → 3 passes over the grid); the per-cell `f32::round`
//! (a libm call on the SSE2 baseline) and the branch on the rounding (a coin flip per
//! pixel: perf showed it as a third of the output pass) are a branch-free float trick;
//! the output pass is split into vectorisable stages around the two gathers of the
//! cumulative counts. Figures: `docs/pipeline.md` § Burst products.

use rayon::prelude::*;

use super::average::BurstAverager;
use crate::CoreError;
use crate::front::MaskedBlur;
use crate::grid::Grid;
use crate::image::Image;
use crate::kernels::histeq::{BINS, PARTS, bin_of, cumulative_histogram};
use crate::records::FrontLine;
use crate::resample::GridMap;
use crate::stats::frame::median_in_place;

/// Rows used for the jump estimate are capped (a fixed stack buffer).
const MAX_JUMP_ROWS: usize = 8192;

/// Grid rows per rayon task of the element-wise passes.
const ROWS_PER_TASK: usize = 8;

/// Human-readable image generator; owns its scratch.
#[derive(Debug, Clone)]
pub struct HumanImage {
    grid: Grid,
    factor: usize,
    blur: MaskedBlur,
    /// Partial histograms ([`PARTS`] × (`BINS` + 1)), the first one becoming the
    /// cumulative counts.
    hist: Vec<Vec<u32>>,
    /// `average + DC`, grid-sized; written in full by every render before it is read.
    /// Empty in a stage made by [`Self::sharing`] until a caller lends a plane.
    lp: Image<f32>,
    coarse: Image<f32>,
    coarse_lp: Image<f32>,
    /// The blurred coarse DC interpolated along x to the full width, one row per coarse
    /// row (so a fine row is a lerp of two of these rows).
    coarse_x: Image<f32>,
    /// Per output column: left coarse column and weight of the right one.
    col_lerp: Vec<(u32, f32)>,
}

/// Coarse-grid factor for a DC low-pass of σ grid pixels (see module docs).
fn coarse_factor(sigma: f64) -> usize {
    ((sigma / 6.0).floor() as usize).clamp(1, 8)
}

/// Bilinear coordinate of fine index `j` on a grid coarser by `f` with `n` cells:
/// (left cell, weight of the right one).
fn lerp_at(j: usize, f: usize, n: usize) -> (u32, f32) {
    let u = ((j as f64 + 0.5) / f as f64 - 0.5).clamp(0.0, (n - 1) as f64);
    let k = (u.floor() as usize).min(n.saturating_sub(2));
    (k as u32, (u - k as f64) as f32)
}

/// `(min, max, count)` of finite values, reduced.
type Range = (f32, f32, usize);

const EMPTY_RANGE: Range = (f32::INFINITY, f32::NEG_INFINITY, 0);

fn merge(a: Range, b: Range) -> Range {
    (a.0.min(b.0), a.1.max(b.1), a.2 + b.2)
}

/// `lp = avg + (top + t·(bot − top))` (a non-finite DC counts as 0) over one row, and
/// the range of the finite results, in 8 lanes so it vectorises.
#[inline]
fn lp_row(avg: &[f32], top: &[f32], bot: &[f32], t: f32, lp: &mut [f32]) -> Range {
    let (mut lo, mut hi, mut n) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8], [0u32; 8]);
    let w = lp.len();
    let (avg, top, bot) = (&avg[..w], &top[..w], &bot[..w]);
    let one = |a: f32, p: f32, q: f32| {
        let dc = p + t * (q - p);
        a + if dc.is_finite() { dc } else { 0.0 }
    };
    let body = w - w % 8;
    for (((l, a), p), q) in lp[..body]
        .chunks_exact_mut(8)
        .zip(avg.chunks_exact(8))
        .zip(top.chunks_exact(8))
        .zip(bot.chunks_exact(8))
    {
        for k in 0..8 {
            let v = one(a[k], p[k], q[k]);
            l[k] = v;
            let f = v.is_finite();
            lo[k] = if f && v < lo[k] { v } else { lo[k] };
            hi[k] = if f && v > hi[k] { v } else { hi[k] };
            n[k] += u32::from(f);
        }
    }
    let mut r = EMPTY_RANGE;
    for k in 0..8 {
        r = merge(r, (lo[k], hi[k], n[k] as usize));
    }
    for j in body..w {
        let v = one(avg[j], top[j], bot[j]);
        lp[j] = v;
        if v.is_finite() {
            r = merge(r, (v, v, 1));
        }
    }
    r
}

/// 2^23: adding it to a float in [0, 2^22) rounds it to an integer (ties to even), and
/// the bits of the sum are then `0x4B00_0000 + integer` — float ↔ integer conversions
/// that vectorise on SSE2 / NEON, unlike Rust's saturating `as` casts.
const MAGIC: f32 = 8_388_608.0;
const MAGIC_BITS: u32 = 0x4B00_0000;

/// `floor(x)` for x in [0, 2^22), branch-free.
#[inline(always)]
fn floor_pos(x: f32) -> f32 {
    let r = (x + MAGIC) - MAGIC;
    r - f32::from(u8::from(r > x))
}

/// The integer value of an integral float in [0, 2^22).
#[inline(always)]
fn int_of(y: f32) -> u32 {
    (y + MAGIC).to_bits().wrapping_sub(MAGIC_BITS)
}

/// `round(x)` for x in [0, 2^22) (half away from zero, as `f32::round`) without the
/// libm call the SSE2 baseline makes of `f32::round`, branch-free (the comparison is a
/// coin flip per pixel).
#[inline(always)]
fn round_pos(x: f32) -> f32 {
    let t = floor_pos(x);
    t + f32::from(u8::from(x - t >= 0.5))
}

impl HumanImage {
    /// For `grid`, with the normalisation low-pass σ already in grid pixels.
    /// Grids of more than 2^24 cells are rejected (ranks are exact in f32 up to 2^24).
    pub fn new(grid: Grid, sigma_grid_px: f64) -> Result<Self, CoreError> {
        Self::new_with_plane(grid, sigma_grid_px, true)
    }

    fn new_with_plane(grid: Grid, sigma_grid_px: f64, plane: bool) -> Result<Self, CoreError> {
        let (w, h) = (grid.width, grid.height);
        if w * h > 1 << 24 {
            return Err(CoreError::InvalidParameter {
                name: "human image grid cells",
                value: (w * h) as f64,
                reason: "at most 2^24 cells (f32 ranks)",
            });
        }
        let factor = coarse_factor(sigma_grid_px);
        let (cw, ch) = (w.div_ceil(factor).max(1), h.div_ceil(factor).max(1));
        Ok(Self {
            grid,
            factor,
            blur: MaskedBlur::new(cw, ch, (sigma_grid_px / factor as f64) as f32)?,
            hist: vec![vec![0u32; BINS + 1]; PARTS],
            lp: if plane {
                Image::new(w, h, 0.0)
            } else {
                Image::new(0, 0, 0.0)
            },
            coarse: Image::new(cw, ch, 0.0),
            coarse_lp: Image::new(cw, ch, 0.0),
            coarse_x: Image::new(w, ch, 0.0),
            col_lerp: (0..w).map(|j| lerp_at(j, factor, cw)).collect(),
        })
    }

    /// [`Self::new`] without its grid-sized `average + DC` plane: the caller lends a
    /// grid-sized plane that is dead while the burst is rendered by swapping it into
    /// [`Self::plane_mut`] around each render (the pipeline lends the front detector's
    /// low-pass plane, [`crate::front::FrontDetector::dead_plane_mut`]: one grid plane,
    /// 5.1 MiB at the rig's grid, fewer; docs/memory.md). A render without a lent plane
    /// returns [`CoreError::SizeMismatch`].
    pub fn sharing(grid: Grid, sigma_grid_px: f64) -> Result<Self, CoreError> {
        Self::new_with_plane(grid, sigma_grid_px, false)
    }

    /// The grid-sized `average + DC` plane's slot (see [`Self::sharing`]).
    pub fn plane_mut(&mut self) -> &mut Image<f32> {
        &mut self.lp
    }

    /// The normalisation σ (`processing.lowpass_sigma_px`, sensor pixels) in grid
    /// pixels, from a built map's local scale; `None` if the map has too few valid cells.
    pub fn sigma_grid_px(map: &GridMap, lowpass_sigma_px: f64) -> Option<f64> {
        map.grid_px_per_sensor_px().map(|s| s * lowpass_sigma_px)
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.blur.scratch_bytes()
            + self.hist.iter().map(|h| h.capacity() * 4).sum::<usize>()
            + self.lp.bytes()
            + self.coarse.bytes()
            + self.coarse_lp.bytes()
            + self.coarse_x.bytes()
            + self.col_lerp.capacity() * 8
    }

    /// Side of the coarse cells the DC image is blurred on (1 = full resolution).
    pub fn factor(&self) -> usize {
        self.factor
    }

    /// The DC level implied by the jump of `average` across `front` (see module docs);
    /// NaN without usable rows.
    pub fn dc_level_from_jump(&self, average: &Image<f32>, front: &FrontLine) -> f32 {
        self.level_from_jump(front, |i, a, b| mean_finite(&average.row(i)[a..=b]))
    }

    /// [`Self::dc_level_from_jump`] with `mean(row, first, last)` the mean of the finite
    /// averages over columns first..=last of a row (NaN if none).
    fn level_from_jump(&self, front: &FrontLine, mean: impl Fn(usize, usize, usize) -> f32) -> f32 {
        let g = self.grid;
        let (w1, w3) = (1.0 / g.pitch, 3.0 / g.pitch);
        let mut jumps = [0.0f32; MAX_JUMP_ROWS];
        let mut n = 0;
        for i in 0..g.height.min(front.x_mm.len()).min(MAX_JUMP_ROWS) {
            let xf = front.x_mm[i] as f64;
            if !xf.is_finite() {
                continue;
            }
            let c = g.col_of(xf);
            let span = |a: f64, b: f64| {
                let (a, b) = (
                    a.ceil().max(0.0) as usize,
                    b.floor().min((g.width - 1) as f64),
                );
                if b < 0.0 || a > b as usize {
                    return f32::NAN;
                }
                mean(i, a, b as usize)
            };
            let j = span(c - w3, c - w1) - span(c + w1, c + w3);
            if j.is_finite() {
                jumps[n] = j;
                n += 1;
            }
        }
        let jmp = median_in_place(&mut jumps[..n]) as f32;
        -2.0 * jmp / (2.0 + jmp)
    }

    fn check_size(&self, what: &'static str, size: (usize, usize)) -> Result<(), CoreError> {
        CoreError::check_size(what, (self.grid.width, self.grid.height), size)
    }

    /// Renders the human-readable image of `average` with `front` (e.g. the burst's
    /// median front) into `dst`. `level` is the turbulent DC level; `None` derives it
    /// from the jump. Returns the level used.
    pub fn render(
        &mut self,
        average: &Image<f32>,
        front: &FrontLine,
        level: Option<f32>,
        dst: &mut Image<u16>,
    ) -> Result<f32, CoreError> {
        self.check_size("HumanImage::render average vs grid", average.size())?;
        self.check_size("HumanImage::render dst vs grid", dst.size())?;
        let d = level.unwrap_or_else(|| self.dc_level_from_jump(average, front));
        let w = self.grid.width;
        let blocks = average.as_slice().par_chunks(w * ROWS_PER_TASK);
        self.render_rows(front, d, blocks, |b, k, _| &b[k * w..][..w], dst)
    }

    /// [`Self::render`] straight from the burst's sums: writes the burst average into
    /// `average` in the same pass that adds the DC (each average row is used while in
    /// L1), then equalises. The DC level (`None`: from the jump) is computed from the
    /// sums too. Returns the level used.
    pub fn render_burst(
        &mut self,
        acc: &BurstAverager,
        front: &FrontLine,
        level: Option<f32>,
        average: &mut Image<f32>,
        dst: &mut Image<u16>,
    ) -> Result<f32, CoreError> {
        self.check_size("HumanImage::render_burst sums vs grid", acc.size())?;
        self.check_size("HumanImage::render_burst average vs grid", average.size())?;
        self.check_size("HumanImage::render_burst dst vs grid", dst.size())?;
        let d = level.unwrap_or_else(|| {
            self.level_from_jump(front, |i, a, b| {
                let (mut s, mut k) = (0.0f32, 0usize);
                for j in a..=b {
                    let v = acc.mean_at(j, i);
                    if v.is_finite() {
                        s += v;
                        k += 1;
                    }
                }
                if k > 0 { s / k as f32 } else { f32::NAN }
            })
        });
        let w = self.grid.width;
        let blocks = average.as_mut_slice().par_chunks_mut(w * ROWS_PER_TASK);
        self.render_rows(
            front,
            d,
            blocks,
            |b, k, i| {
                let avg = &mut b[k * w..][..w];
                acc.average_row(i, avg);
                avg
            },
            dst,
        )
    }

    /// What [`Self::render`] and [`Self::render_burst`] share once the level `d` is
    /// known (non-finite: 0): the DC for `d`, then per row `lp = average + DC` and the
    /// finite range of `lp` (pass 1 of the module docs), then the equalisation into
    /// `dst`. The average rows come from `blocks`, one item per task of
    /// [`ROWS_PER_TASK`] rows: `avg_row(block, k, i)` is row `k` of the block, grid row
    /// `i` (for the burst, computed there from the sums). Returns the level used.
    fn render_rows<B: Send>(
        &mut self,
        front: &FrontLine,
        d: f32,
        blocks: impl IndexedParallelIterator<Item = B>,
        avg_row: impl Fn(&mut B, usize, usize) -> &[f32] + Sync,
        dst: &mut Image<u16>,
    ) -> Result<f32, CoreError> {
        self.check_size("HumanImage average + DC plane (lent?)", self.lp.size())?;
        let d = if d.is_finite() { d } else { 0.0 };
        self.build_dc(front, d)?;
        let w = self.grid.width;
        let (f, cx) = (self.factor, &self.coarse_x);
        let range = self
            .lp
            .as_mut_slice()
            .par_chunks_mut(w * ROWS_PER_TASK)
            .zip(blocks)
            .enumerate()
            .map(|(b, (rows, mut block))| {
                let mut r = EMPTY_RANGE;
                for (k, lp) in rows.chunks_mut(w).enumerate() {
                    let i = b * ROWS_PER_TASK + k;
                    let (top, bot, t) = dc_rows(cx, f, i);
                    r = merge(r, lp_row(avg_row(&mut block, k, i), top, bot, t, lp));
                }
                r
            })
            .reduce(|| EMPTY_RANGE, merge);
        self.equalise(range, dst);
        Ok(d)
    }

    /// The coarse DC image for level `d`, its masked blur, and the blur interpolated
    /// along x to the full width ([`Self::coarse_x`]).
    fn build_dc(&mut self, front: &FrontLine, d: f32) -> Result<(), CoreError> {
        let g = self.grid;
        // Coarse DC: per cell, the mean over its rows with a front of d × the share of
        // its columns at or right of the front (j ≥ c ⟺ j ≥ ⌈c⌉); NaN without rows.
        let (f, w, h) = (self.factor, g.width, g.height);
        let cw = self.coarse.width();
        self.coarse
            .as_mut_slice()
            .par_chunks_mut(cw)
            .enumerate()
            .for_each(|(cy, crow)| {
                crow.fill(0.0);
                let mut rows = 0usize;
                for i in cy * f..((cy + 1) * f).min(h) {
                    let xf = front.x_mm.get(i).copied().unwrap_or(f32::NAN) as f64;
                    if !xf.is_finite() {
                        continue;
                    }
                    rows += 1;
                    let js = g.col_of(xf).ceil().clamp(0.0, w as f64) as usize;
                    for (cx, v) in crow.iter_mut().enumerate() {
                        let (x0, x1) = (cx * f, ((cx + 1) * f).min(w));
                        *v += x1.saturating_sub(x0.max(js)) as f32 / (x1 - x0) as f32;
                    }
                }
                for v in crow.iter_mut() {
                    *v = if rows > 0 {
                        d * *v / rows as f32
                    } else {
                        f32::NAN
                    };
                }
            });
        self.blur
            .process(&self.coarse, &mut self.coarse_lp, false)?;
        // coarse_x[k][j] = lerp along x of coarse_lp row k (the bilinear's first axis).
        let (cl, lerp) = (&self.coarse_lp, &self.col_lerp);
        self.coarse_x
            .as_mut_slice()
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(k, row)| {
                let r = cl.row(k);
                for (o, &(c, u)) in row.iter_mut().zip(lerp) {
                    let c = c as usize;
                    let c1 = (c + 1).min(cw - 1);
                    *o = r[c] + u * (r[c1] - r[c]);
                }
            });
        Ok(())
    }

    /// Equalises `lp` (finite range `range`) to 16 bits into `dst`: the fine histogram
    /// of [`crate::kernels::HistEq::process`] (same bins, same rank interpolation, same
    /// arithmetic), scaled to 0..=65535 and rounded in the same pass (NaN → 0).
    fn equalise(&mut self, range: Range, dst: &mut Image<u16>) {
        let (lo, hi, n) = range;
        let w = self.grid.width;
        let s = self.lp.as_slice();
        let d = dst.as_mut_slice();
        if n == 0 || lo == hi {
            let mid = if n > 1 {
                round_pos(0.5 * 65535.0) as u16
            } else {
                0
            };
            d.par_chunks_mut(w * ROWS_PER_TASK)
                .zip(s.par_chunks(w * ROWS_PER_TASK))
                .for_each(|(d, s)| {
                    for (d, &v) in d.iter_mut().zip(s) {
                        *d = if v.is_finite() { mid } else { 0 };
                    }
                });
            return;
        }
        let scale = (BINS as f64 / (hi as f64 - lo as f64)) as f32;
        let top = BINS as f32 - 0.5;
        let bin = move |v: f32| -> f32 { ((v - lo) * scale).clamp(0.0, top) };
        cumulative_histogram(&mut self.hist, s, |v| bin_of(bin(v)) as usize);
        let cum = &self.hist[0][..];
        let inv = 1.0 / (n - 1) as f32;
        d.par_chunks_mut(w * ROWS_PER_TASK)
            .zip(s.par_chunks(w * ROWS_PER_TASK))
            .for_each(|(d, s)| {
                for (d, s) in d.chunks_mut(MAP_BLOCK).zip(s.chunks(MAP_BLOCK)) {
                    map_block(cum, &bin, inv, s, d);
                }
            });
    }
}

/// Cells per block of the equalisation's output pass (stack arrays, in L1).
const MAP_BLOCK: usize = 64;

/// Ranks → 16 bits for one block, in three passes so the arithmetic vectorises: bin
/// positions and their integer parts; the two cumulative counts per cell (the only
/// gathers); the interpolated rank, scaled and rounded (NaN → 0). The same arithmetic
/// as `HistEq::process` followed by `f32::round` (tested bit-identical).
#[inline]
fn map_block(cum: &[u32], bin: &impl Fn(f32) -> f32, inv: f32, s: &[f32], d: &mut [u16]) {
    let n = s.len().min(d.len()).min(MAP_BLOCK);
    let (s, d) = (&s[..n], &mut d[..n]);
    let mut b = [0.0f32; MAP_BLOCK];
    let mut kf = [0.0f32; MAP_BLOCK];
    let mut k = [0u32; MAP_BLOCK];
    let mut c0 = [0.0f32; MAP_BLOCK];
    let mut c1 = [0.0f32; MAP_BLOCK];
    for j in 0..n {
        // Non-finite cells take bin 0 (a valid index); their result is discarded below.
        let v = s[j];
        b[j] = if v.is_finite() { bin(v) } else { 0.0 };
        k[j] = bin_of(b[j]);
        // k < 2^16: through i32, one signed conversion (SSE2 has no unsigned one).
        kf[j] = k[j] as i32 as f32;
    }
    for j in 0..n {
        let i = (k[j] as usize).min(BINS - 1);
        // Counts ≤ cells < 2^31: through i32, one signed conversion (SSE2 has no
        // unsigned one).
        (c0[j], c1[j]) = (cum[i] as i32 as f32, cum[i + 1] as i32 as f32);
    }
    for j in 0..n {
        let r = (c0[j] + (b[j] - kf[j]) * (c1[j] - c0[j]) - 0.5)
            .max(c0[j])
            .min(c1[j] - 1.0);
        let q = int_of(round_pos(r * inv * 65535.0)) as u16;
        d[j] = if s[j].is_finite() { q } else { 0 };
    }
}

/// The two x-interpolated coarse rows around fine row `i` and the weight of the lower.
#[inline]
fn dc_rows(cx: &Image<f32>, f: usize, i: usize) -> (&[f32], &[f32], f32) {
    let ch = cx.height();
    let (k, t) = lerp_at(i, f, ch);
    let k = k as usize;
    (cx.row(k), cx.row((k + 1).min(ch - 1)), t)
}

/// Mean of the finite values (NaN if none).
fn mean_finite(v: &[f32]) -> f32 {
    let (mut s, mut k) = (0.0f32, 0usize);
    for &v in v {
        if v.is_finite() {
            s += v;
            k += 1;
        }
    }
    if k > 0 { s / k as f32 } else { f32::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::front::synth::Synth;

    /// The sawtooth front over x 400–600 mm, ±30 mm span: the scene, its grid, its
    /// averaged field and its true front line.
    fn sawtooth_scene() -> (Synth, Grid, Image<f32>, FrontLine) {
        let s = Synth {
            x_range: (400.0, 600.0),
            z_half: 30.0,
            ..crate::front::tests::sawtooth()
        };
        let g = s.grid();
        let avg = s.field();
        let mut front = FrontLine::new(g.height);
        for i in 0..g.height {
            front.x_mm[i] = s.front_x(g.z(i)) as f32;
        }
        (s, g, avg, front)
    }

    #[test]
    fn human_image_is_full_range_and_turbulent_darker() {
        let (s, g, avg, front) = sawtooth_scene();
        let mut h = HumanImage::new(g, 12.0).expect("test");
        let level = h.dc_level_from_jump(&avg, &front);
        // ΔT ratio turbulent/laminar ≈ 1/2.5 in the synthetic field: D ≈ −0.6.
        assert!(level < -0.3 && level > -0.9, "{level}");
        let mut out = Image::new(g.width, g.height, 0u16);
        h.render(&avg, &front, None, &mut out).expect("test");
        let max = *out.as_slice().iter().max().expect("test");
        assert_eq!(max, 65535);
        let i = g.height / 2;
        let c = g.col_of(s.front_x(g.z(i))) as usize;
        // Laminar side (upstream) brighter than turbulent far downstream.
        assert!(out.get(c - 40, i) > out.get((c + 120).min(g.width - 1), i));
    }

    /// A stage without its own plane renders the same image through a lent plane
    /// (taken back unchanged in size), and refuses to render without one.
    #[test]
    fn sharing_stage_renders_through_a_lent_plane() {
        let (_, g, avg, front) = sawtooth_scene();
        let mut own = HumanImage::new(g, 12.0).expect("test");
        let mut want = Image::new(g.width, g.height, 0u16);
        own.render(&avg, &front, None, &mut want).expect("test");
        let mut shared = HumanImage::sharing(g, 12.0).expect("test");
        let mut got = Image::new(g.width, g.height, 0u16);
        assert!(shared.render(&avg, &front, None, &mut got).is_err());
        let mut lent = Image::new(g.width, g.height, 123.0f32);
        std::mem::swap(shared.plane_mut(), &mut lent);
        shared.render(&avg, &front, None, &mut got).expect("test");
        std::mem::swap(shared.plane_mut(), &mut lent);
        assert_eq!(lent.size(), (g.width, g.height));
        assert_eq!(shared.plane_mut().size(), (0, 0));
        assert_eq!(got.as_slice(), want.as_slice());
        assert!(shared.scratch_bytes() + g.width * g.height * 4 <= own.scratch_bytes());
    }

    /// The previous (unfused) implementation, literally: per-cell bilinear DC, the
    /// float equalisation of `HistEq::process`, then scaling with `f32::round`.
    fn reference_render(
        h: &mut HumanImage,
        average: &Image<f32>,
        front: &FrontLine,
        d: f32,
    ) -> Image<u16> {
        let g = h.grid;
        h.build_dc(front, d).expect("test");
        let (f, cl) = (h.factor, &h.coarse_lp);
        let (cw, ch) = (cl.width(), cl.height());
        let mut lp = Image::new(g.width, g.height, 0.0f32);
        for i in 0..g.height {
            let (k, t) = lerp_at(i, f, ch);
            let (r0, r1) = (cl.row(k as usize), cl.row((k as usize + 1).min(ch - 1)));
            for j in 0..g.width {
                let (c, u) = h.col_lerp[j];
                let c = c as usize;
                let c1 = (c + 1).min(cw - 1);
                let top = r0[c] + u * (r0[c1] - r0[c]);
                let bot = r1[c] + u * (r1[c1] - r1[c]);
                let dc = top + t * (bot - top);
                lp.set(
                    j,
                    i,
                    average.get(j, i) + if dc.is_finite() { dc } else { 0.0 },
                );
            }
        }
        let mut eq = Image::new(g.width, g.height, 0.0f32);
        crate::kernels::HistEq::new(g.width, g.height)
            .process(&lp, &mut eq)
            .expect("test");
        let mut out = Image::new(g.width, g.height, 0u16);
        for (o, &e) in out.as_mut_slice().iter_mut().zip(eq.as_slice()) {
            *o = if e.is_finite() {
                (e * 65535.0).round() as u16
            } else {
                0
            };
        }
        out
    }

    /// The fused render (and `render_burst` from the sums) against the unfused
    /// reference: bit-identical, including NaN cells and rows without a front.
    #[test]
    fn fused_render_matches_reference() {
        let s = Synth {
            x_range: (400.0, 600.0),
            z_half: 30.0,
            noise: 0.02,
            ..crate::front::tests::sawtooth()
        };
        let g = s.grid();
        let mut front = FrontLine::new(g.height);
        for i in 0..g.height {
            front.x_mm[i] = if i % 17 == 3 {
                f32::NAN
            } else {
                s.front_x(g.z(i)) as f32
            };
        }
        // Three noisy frames with NaN holes, averaged.
        let mut acc = BurstAverager::new(g.width, g.height);
        for k in 0..3 {
            let mut im = Synth { seed: k, ..s }.field();
            for i in 0..g.height {
                for j in 0..g.width {
                    if (j + 3 * i + k as usize) % 41 == 0 || j < 5 {
                        im.set(j, i, f32::NAN);
                    }
                }
            }
            acc.add(&im).expect("test");
        }
        let mut avg = Image::new(g.width, g.height, 0.0f32);
        acc.average(&mut avg).expect("test");
        let mut h = HumanImage::new(g, 20.0).expect("test");
        let d = h.dc_level_from_jump(&avg, &front);
        assert!(d.is_finite() && d < 0.0, "{d}");
        let want = reference_render(&mut h, &avg, &front, d);
        let mut out = Image::new(g.width, g.height, 0u16);
        let used = h.render(&avg, &front, None, &mut out).expect("test");
        assert_eq!(used.to_bits(), d.to_bits());
        assert!(out.as_slice() == want.as_slice(), "render differs");
        let mut avg2 = Image::new(g.width, g.height, 1.0f32);
        let mut out2 = Image::new(g.width, g.height, 1u16);
        let used = h
            .render_burst(&acc, &front, None, &mut avg2, &mut out2)
            .expect("test");
        assert_eq!(used.to_bits(), d.to_bits());
        let bits = |im: &Image<f32>| {
            im.as_slice()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&avg2), bits(&avg));
        assert!(out2.as_slice() == want.as_slice(), "render_burst differs");
        // A flat image (one level) and an empty one.
        let flat = Image::new(g.width, g.height, 0.25f32);
        h.render(&flat, &front, Some(0.0), &mut out).expect("test");
        assert!(out.as_slice().iter().all(|&v| v == 32768));
        let none = Image::new(g.width, g.height, f32::NAN);
        h.render(&none, &front, Some(0.0), &mut out).expect("test");
        assert!(out.as_slice().iter().all(|&v| v == 0));
    }

    #[test]
    fn float_tricks_match_std() {
        let check = |x: f32| {
            assert_eq!(round_pos(x), x.round(), "{x}");
            assert_eq!(floor_pos(x), x.floor(), "{x}");
            assert_eq!(int_of(x.floor()), x as u32, "{x}");
        };
        for x in [
            0.0f32, 0.49999997, 0.5, 0.50000006, 1.5, 2.5, 32767.5, 65534.6, 65535.0,
        ] {
            check(x);
        }
        let mut x = 0.0f32;
        while x < 70000.0 {
            check(x);
            check(f32::from_bits(x.to_bits() + 1));
            x += 0.37;
        }
        // Every half-integer and its neighbours up to 2^17.
        for i in 0..(1u32 << 17) {
            let h = i as f32 + 0.5;
            for y in [
                h,
                f32::from_bits(h.to_bits() - 1),
                f32::from_bits(h.to_bits() + 1),
            ] {
                check(y);
            }
        }
    }

    /// The coarse DC blur against the full-resolution masked blur of the full DC
    /// image, at σ 48 (factor 8) with a sawtooth front and rows without a front.
    #[test]
    fn coarse_dc_matches_full_resolution() {
        let s = Synth {
            x_range: (300.0, 700.0),
            z_half: 80.0,
            ..crate::front::tests::sawtooth()
        };
        let g = s.grid();
        let avg = Image::new(g.width, g.height, 0.0f32);
        let mut front = FrontLine::new(g.height);
        for i in 0..g.height {
            front.x_mm[i] = if (40..52).contains(&i) {
                f32::NAN
            } else {
                s.front_x(g.z(i)) as f32
            };
        }
        let sigma = 48.0;
        let mut h = HumanImage::new(g, sigma).expect("test");
        assert_eq!(h.factor(), 8);
        let d = -0.6f32;
        let mut out = Image::new(g.width, g.height, 0u16);
        h.render(&avg, &front, Some(d), &mut out).expect("test");
        let mut dc = Image::new(g.width, g.height, 0.0f32);
        for i in 0..g.height {
            let xf = front.x_mm[i] as f64;
            for j in 0..g.width {
                let v = if !xf.is_finite() {
                    f32::NAN
                } else if (j as f64) < g.col_of(xf) {
                    0.0
                } else {
                    d
                };
                dc.set(j, i, v);
            }
        }
        let mut full = Image::new(g.width, g.height, 0.0f32);
        MaskedBlur::new(g.width, g.height, sigma as f32)
            .expect("test")
            .process(&dc, &mut full, false)
            .expect("test");
        // Near the border the edge conventions differ (replicated fine rows vs replicated
        // cell means along a slanted front): measured 0.033 (5.4 % of |D|) at the top
        // edge, 0.015 (2.5 %) beyond σ from the border, decaying inward.
        let (mut inner, mut edge) = (0.0f32, 0.0f32);
        for (k, (a, b)) in h.lp.as_slice().iter().zip(full.as_slice()).enumerate() {
            let (x, y) = (k % g.width, k / g.width);
            let e = (a - b).abs();
            if x >= 48 && y >= 48 && x + 48 < g.width && y + 48 < g.height {
                inner = inner.max(e);
            } else {
                edge = edge.max(e);
            }
        }
        eprintln!(
            "coarse vs full DC: inner {inner}, edge {edge} (|D| = {})",
            d.abs()
        );
        assert!(inner < 0.03 * d.abs(), "inner {inner}");
        assert!(edge < 0.1 * d.abs(), "edge {edge}");
    }
}
