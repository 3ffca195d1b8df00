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
    blur: MaskedBlur,
    heq: HistEq,
    dc: Image<f32>,
    lp: Image<f32>,
}

impl HumanImage {
    /// For `grid`, with the normalisation low-pass σ already in grid pixels.
    pub fn new(grid: Grid, sigma_grid_px: f64) -> Result<Self, CoreError> {
        let (w, h) = (grid.width, grid.height);
        Ok(Self {
            grid,
            blur: MaskedBlur::new(w, h, sigma_grid_px as f32)?,
            heq: HistEq::new(w, h),
            dc: Image::new(w, h, 0.0),
            lp: Image::new(w, h, 0.0),
        })
    }

    /// The normalisation σ (`processing.lowpass_sigma_px`, sensor pixels) in grid
    /// pixels, from a built map's local scale; `None` if the map has too few valid cells.
    pub fn sigma_grid_px(map: &GridMap, lowpass_sigma_px: f64) -> Option<f64> {
        map.grid_px_per_sensor_px().map(|s| s * lowpass_sigma_px)
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.blur.scratch_bytes() + self.heq.scratch_bytes() + self.dc.bytes() + self.lp.bytes()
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
        for i in 0..g.height {
            let xf = front.x_mm.get(i).copied().unwrap_or(f32::NAN) as f64;
            let row = self.dc.row_mut(i);
            if !xf.is_finite() {
                row.fill(f32::NAN);
                continue;
            }
            let c = g.col_of(xf);
            for (j, v) in row.iter_mut().enumerate() {
                *v = if (j as f64) < c { 0.0 } else { d };
            }
        }
        self.blur.process(&self.dc, &mut self.lp, false)?;
        for (l, &a) in self.lp.as_mut_slice().iter_mut().zip(average.as_slice()) {
            let dc = if l.is_finite() { *l } else { 0.0 };
            *l = a + dc;
        }
        // Equalise into dc (reused as scratch), then scale to u16.
        self.heq.process(&self.lp, &mut self.dc)?;
        for (o, &e) in dst.as_mut_slice().iter_mut().zip(self.dc.as_slice()) {
            *o = if e.is_finite() {
                (e * 65535.0).round() as u16
            } else {
                0
            };
        }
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
}
