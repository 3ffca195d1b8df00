//! Radiometric fitting from uniform-plate stacks (paper §4).
//!
//! 1. Per pixel, per plate: temporal mean and variance ([`crate::plate_stats`]).
//! 2. Bad-pixel map ([`crate::bad_pixels`]).
//! 3. Two-point gain/offset from the coldest and warmest plates, normalising every pixel
//!    to the array's median response: `corrected = gain · raw + offset` with
//!    `gain = median(warm − cold) / (warm − cold)` and
//!    `offset = median(cold) − gain · cold`.
//! 4. The counts → temperature curve through all plates: the good-pixel mean of the
//!    corrected plate means vs plate temperature ([`crate::planck_fit`]).
//! 5. Per plate, the RMS over good pixels of (curve⁻¹(corrected mean) − plate T), kelvin.

use irfront_core::Image;
use irfront_core::radiometry::{BadPixel, RadiometricCalibration};
use rayon::prelude::*;

use crate::bad_pixels::classify;
pub use crate::error::CalibError;
use crate::planck_fit::fit_planck;
use crate::plate_stats::{TemporalStats, median, temporal_stats};

/// Kelvin at 0 °C.
const ZERO_C_K: f64 = 273.15;

/// Several frames of one uniform plate at a known temperature.
#[derive(Debug, Clone)]
pub struct PlateStack {
    /// Plate temperature, °C.
    pub temp_c: f64,
    /// Raw frames of the plate.
    pub frames: Vec<Image<u16>>,
}

/// One plate reduced to its per-pixel temporal statistics (e.g. by
/// [`crate::plate_stats::TemporalAccumulator`] while its frames are read one at a
/// time): what [`fit_moments`] needs of it.
#[derive(Debug, Clone)]
pub struct PlateMoments {
    /// Plate temperature, °C.
    pub temp_c: f64,
    /// Frames the statistics were taken over.
    pub frames: usize,
    /// Per-pixel temporal mean and variance.
    pub stats: TemporalStats,
}

fn check_input(plates: &[PlateStack]) -> Result<(usize, usize), CalibError> {
    if plates.len() < 3 {
        return Err(CalibError::NotEnoughData {
            need: "at least 3 plates",
            got: format!("{} plates", plates.len()),
        });
    }
    let Some(first) = plates[0].frames.first() else {
        return Err(CalibError::NotEnoughData {
            need: "at least 2 frames per plate",
            got: "a plate with none".into(),
        });
    };
    let (w, h) = first.size();
    for p in plates {
        if p.frames.len() < 2 {
            return Err(CalibError::NotEnoughData {
                need: "at least 2 frames per plate",
                got: format!("{} at {} °C", p.frames.len(), p.temp_c),
            });
        }
        if !p.temp_c.is_finite() {
            return Err(CalibError::NotEnoughData {
                need: "finite plate temperatures",
                got: format!("{}", p.temp_c),
            });
        }
        for f in &p.frames {
            if f.size() != (w, h) {
                return Err(CalibError::SizeMismatch {
                    what: format!("plate frame at {} °C", p.temp_c),
                    expected_w: w,
                    expected_h: h,
                    got_w: f.width(),
                    got_h: f.height(),
                });
            }
        }
    }
    Ok((w, h))
}

/// [`fit`] on plates given as (plate temperature °C, frames), as the simulator
/// (`irfront_sim::SimCamera::plates`) renders them.
pub fn fit_rendered(
    plates: Vec<(f64, Vec<Image<u16>>)>,
) -> Result<RadiometricCalibration, CalibError> {
    let stacks: Vec<PlateStack> = plates
        .into_iter()
        .map(|(temp_c, frames)| PlateStack { temp_c, frames })
        .collect();
    fit(&stacks)
}

/// Fits gain/offset, the bad-pixel map and the counts → temperature curve.
pub fn fit(plates: &[PlateStack]) -> Result<RadiometricCalibration, CalibError> {
    let (w, h) = check_input(plates)?;
    let moments = plates
        .iter()
        .map(|p| PlateMoments {
            temp_c: p.temp_c,
            frames: p.frames.len(),
            stats: temporal_stats(&p.frames),
        })
        .collect();
    fit_moments(w, h, moments)
}

/// [`fit`] on plates already reduced to their temporal statistics (`width × height`
/// each): the same checks and the same result as [`fit`] on the frames, without the
/// frames (at the rig's sizes 30 frames of 2 MiB fewer held at once; docs/memory.md).
/// Residuals come back in the order of `plates`.
pub fn fit_moments(
    width: usize,
    height: usize,
    plates: Vec<PlateMoments>,
) -> Result<RadiometricCalibration, CalibError> {
    let (w, h) = (width, height);
    if plates.len() < 3 {
        return Err(CalibError::NotEnoughData {
            need: "at least 3 plates",
            got: format!("{} plates", plates.len()),
        });
    }
    for p in &plates {
        if p.frames < 2 {
            return Err(CalibError::NotEnoughData {
                need: "at least 2 frames per plate",
                got: format!("{} at {} °C", p.frames, p.temp_c),
            });
        }
        if !p.temp_c.is_finite() {
            return Err(CalibError::NotEnoughData {
                need: "finite plate temperatures",
                got: format!("{}", p.temp_c),
            });
        }
        if p.stats.mean.len() != w * h || p.stats.var.len() != w * h {
            return Err(CalibError::SizeMismatch {
                what: format!("plate statistics at {} °C", p.temp_c),
                expected_w: w * h,
                expected_h: 1,
                got_w: p.stats.mean.len().min(p.stats.var.len()),
                got_h: 1,
            });
        }
    }
    let mut order: Vec<usize> = (0..plates.len()).collect();
    order.sort_by(|&a, &b| plates[a].temp_c.total_cmp(&plates[b].temp_c));
    let (tc, tw) = (
        plates[order[0]].temp_c,
        plates[order[order.len() - 1]].temp_c,
    );
    if tw - tc < 1.0 {
        return Err(CalibError::NotEnoughData {
            need: "coldest and warmest plates at least 1 K apart",
            got: format!("{tc} °C and {tw} °C"),
        });
    }
    let temps: Vec<f64> = plates.iter().map(|p| p.temp_c).collect();
    // The statistics coldest first (moved, not copied).
    let mut slots: Vec<Option<TemporalStats>> = plates.into_iter().map(|p| Some(p.stats)).collect();
    let stats: Vec<TemporalStats> = order.iter().filter_map(|&i| slots[i].take()).collect();
    let bad = classify(&stats);
    let (cold, warm) = (&stats[0], &stats[stats.len() - 1]);
    let n = w * h;
    let good: Vec<usize> = (0..n).filter(|&i| bad[i] == BadPixel::Good).collect();
    if good.len() < n / 2 {
        return Err(CalibError::NotEnoughData {
            need: "a majority of good pixels",
            got: format!("{} of {n}", good.len()),
        });
    }
    let resp_good: Vec<f64> = good.iter().map(|&i| warm.mean[i] - cold.mean[i]).collect();
    let med_resp = median(&resp_good);
    let cold_good: Vec<f64> = good.iter().map(|&i| cold.mean[i]).collect();
    let med_cold = median(&cold_good);
    let (gain, offset): (Vec<f32>, Vec<f32>) = (0..n)
        .into_par_iter()
        .map(|i| {
            if bad[i] != BadPixel::Good {
                return (1.0, 0.0);
            }
            let g = med_resp / (warm.mean[i] - cold.mean[i]);
            (g as f32, (med_cold - g * cold.mean[i]) as f32)
        })
        .unzip();
    // Array-mean corrected counts per plate (good pixels), with the applied f32 gain/offset.
    let corrected = |p: &crate::plate_stats::TemporalStats, i: usize| {
        gain[i] as f64 * p.mean[i] + offset[i] as f64
    };
    let s: Vec<f64> = stats
        .iter()
        .map(|p| good.par_iter().map(|&i| corrected(p, i)).sum::<f64>() / good.len() as f64)
        .collect();
    let t_k: Vec<f64> = order.iter().map(|&i| temps[i] + ZERO_C_K).collect();
    let curve = fit_planck(&t_k, &s)?;
    let sorted_residual: Vec<f64> = stats
        .iter()
        .zip(&t_k)
        .map(|(p, &t)| {
            let ss: f64 = good
                .par_iter()
                .map(|&i| (curve.temperature_k(corrected(p, i)) - t).powi(2))
                .sum();
            (ss / good.len() as f64).sqrt()
        })
        .collect();
    // Residuals in the caller's plate order.
    let mut plate_residual_k = vec![0.0; temps.len()];
    for (k, &i) in order.iter().enumerate() {
        plate_residual_k[i] = sorted_residual[k];
    }
    Ok(RadiometricCalibration {
        width: w,
        height: h,
        gain,
        offset,
        bad,
        curve,
        plate_residual_k,
    })
}
