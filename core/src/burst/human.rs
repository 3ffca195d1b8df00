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
//! edge replication acts on cell means instead of fine rows), ≤ 2.5 % beyond. Measured 1649×813, σ 48, 2 threads, loaded
//! machine (A/B in the same minute): render 31–37 ms (two full-resolution recursive
//! blurs, serial passes) → 18–25 ms, now mostly the float equalisation.

use rayon::prelude::*;

use crate::CoreError;
use crate::front::MaskedBlur;
use crate::grid::Grid;
use crate::image::Image;
use crate::kernels::HistEq;
use crate::records::FrontLine;
use crate::resample::GridMap;
use crate::stats::frame::median_in_place;

/// Rows used for the jump estimate are capped (a fixed stack buffer).
const MAX_JUMP_ROWS: usize = 8192;

/// Human-readable image generator; owns its scratch.
#[derive(Debug, Clone)]
pub struct HumanImage {
    grid: Grid,
    factor: usize,
    blur: MaskedBlur,
    heq: HistEq,
    dc: Image<f32>,
    lp: Image<f32>,
    coarse: Image<f32>,
    coarse_lp: Image<f32>,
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

impl HumanImage {
    /// For `grid`, with the normalisation low-pass σ already in grid pixels.
    pub fn new(grid: Grid, sigma_grid_px: f64) -> Result<Self, CoreError> {
        let (w, h) = (grid.width, grid.height);
        let factor = coarse_factor(sigma_grid_px);
        let (cw, ch) = (w.div_ceil(factor).max(1), h.div_ceil(factor).max(1));
        Ok(Self {
            grid,
            factor,
            blur: MaskedBlur::new(cw, ch, (sigma_grid_px / factor as f64) as f32)?,
            heq: HistEq::new(w, h),
            dc: Image::new(w, h, 0.0),
            lp: Image::new(w, h, 0.0),
            coarse: Image::new(cw, ch, 0.0),
            coarse_lp: Image::new(cw, ch, 0.0),
            col_lerp: (0..w).map(|j| lerp_at(j, factor, cw)).collect(),
        })
    }

    /// The normalisation σ (`processing.lowpass_sigma_px`, sensor pixels) in grid
    /// pixels, from a built map's local scale; `None` if the map has too few valid cells.
    pub fn sigma_grid_px(map: &GridMap, lowpass_sigma_px: f64) -> Option<f64> {
        map.grid_px_per_sensor_px().map(|s| s * lowpass_sigma_px)
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.blur.scratch_bytes()
            + self.heq.scratch_bytes()
            + self.dc.bytes()
            + self.lp.bytes()
            + self.coarse.bytes()
            + self.coarse_lp.bytes()
            + self.col_lerp.capacity() * 8
    }

    /// Side of the coarse cells the DC image is blurred on (1 = full resolution).
    pub fn factor(&self) -> usize {
        self.factor
    }

    /// The DC level implied by the jump of `average` across `front` (see module docs);
    /// NaN without usable rows.
    pub fn dc_level_from_jump(&self, average: &Image<f32>, front: &FrontLine) -> f32 {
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
            let mean = |a: f64, b: f64| {
                let (a, b) = (
                    a.ceil().max(0.0) as usize,
                    b.floor().min((g.width - 1) as f64),
                );
                if b < 0.0 {
                    return f32::NAN;
                }
                let row = average.row(i);
                let (mut s, mut k) = (0.0f32, 0usize);
                for &v in row.iter().take(b as usize + 1).skip(a) {
                    if v.is_finite() {
                        s += v;
                        k += 1;
                    }
                }
                if k > 0 { s / k as f32 } else { f32::NAN }
            };
            let j = mean(c - w3, c - w1) - mean(c + w1, c + w3);
            if j.is_finite() {
                jumps[n] = j;
                n += 1;
            }
        }
        let jmp = median_in_place(&mut jumps[..n]) as f32;
        -2.0 * jmp / (2.0 + jmp)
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
        let g = self.grid;
        if average.size() != (g.width, g.height) || dst.size() != (g.width, g.height) {
            return Err(CoreError::SizeMismatch {
                what: "HumanImage::render average/dst vs grid",
                expected_w: g.width,
                expected_h: g.height,
                got_w: average.width(),
                got_h: average.height(),
            });
        }
        let mut d = level.unwrap_or_else(|| self.dc_level_from_jump(average, front));
        if !d.is_finite() {
            d = 0.0;
        }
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
        // lp = average + bilinear(coarse_lp) (NaN DC → 0).
        let (cl, lerp) = (&self.coarse_lp, &self.col_lerp);
        let ch = cl.height();
        self.lp
            .as_mut_slice()
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(i, row)| {
                let (k, t) = lerp_at(i, f, ch);
                let (r0, r1) = (cl.row(k as usize), cl.row((k as usize + 1).min(ch - 1)));
                for ((l, &a), &(c, u)) in row.iter_mut().zip(average.row(i)).zip(lerp) {
                    let c = c as usize;
                    let c1 = (c + 1).min(cw - 1);
                    let top = r0[c] + u * (r0[c1] - r0[c]);
                    let bot = r1[c] + u * (r1[c1] - r1[c]);
                    let dc = top + t * (bot - top);
                    *l = a + if dc.is_finite() { dc } else { 0.0 };
                }
            });
        // Equalise into dc (reused as scratch), then scale to u16.
        self.heq.process(&self.lp, &mut self.dc)?;
        dst.as_mut_slice()
            .par_chunks_mut(w)
            .zip(self.dc.as_slice().par_chunks(w))
            .for_each(|(o, e)| {
                for (o, &e) in o.iter_mut().zip(e) {
                    *o = if e.is_finite() {
                        (e * 65535.0).round() as u16
                    } else {
                        0
                    };
                }
            });
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::front::synth::Synth;

    #[test]
    fn human_image_is_full_range_and_turbulent_darker() {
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
