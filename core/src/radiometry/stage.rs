//! The radiometric front-end stage (paper §4).
//!
//! Per frame, on caller-owned buffers, allocation-free:
//! 1. `corrected = gain · raw + offset` (two-point correction to the array's median
//!    pixel), then kelvin through the Planck curve by table ([`PlanckLut`]);
//! 2. bad pixels rebuilt from their precomputed good neighbours ([`BadFix`]);
//! 3. `temp_out` = temperature in °C; `ΔT = T − T_freestream`;
//! 4. `L = Gaussian(ΔT, lowpass_sigma_px)` (the masked variant when any ΔT is NaN);
//! 5. `var_out = ΔT / L − 1`, the local fractional variation of heat transfer, hence of
//!    shear stress (×100 gives percent). Where `|L| < min_heating_k` (or L is NaN) the
//!    pixel is NaN and counted as flagged.
//!
//! Dividing by the low-pass makes it agnostic of heating (ΔT > 0) or cooling (ΔT < 0).

use rayon::prelude::*;

use super::badfix::{BadFix, build_fixes};
use super::calibration::{BadPixel, RadiometricCalibration};
use super::lut::{PlanckLut, RAW_MAX_14BIT};
use crate::CoreError;
use crate::image::{Image, check_same_size};
use crate::kernels::GaussianBlur;
use crate::rig::ProcessingSpec;

/// Kelvin at 0 °C.
pub const ZERO_C_K: f32 = 273.15;
/// Rows per rayon task in the element-wise passes (4 rows = 16 KiB of f32 at 1024 wide).
const ROWS_PER_TASK: usize = 4;

/// Lanes of the vectorised element-wise loops.
const LANES: usize = 8;

/// ΔT into `d`; `(non-finite count, ΣΔT, finite count, min T, max T)` over good pixels.
fn temperature_stats(t: &[f32], d: &mut [f32], m: &[u8], fs: f32) -> (usize, f64, usize, f32, f32) {
    let mut nf = [0u32; LANES];
    let mut nok = [0u32; LANES];
    let mut sum = [0.0f32; LANES];
    let mut lo = [f32::INFINITY; LANES];
    let mut hi = [f32::NEG_INFINITY; LANES];
    let n = t.len() / LANES * LANES;
    for ((tc, dc), mc) in t
        .chunks_exact(LANES)
        .zip(d.chunks_exact_mut(LANES))
        .zip(m.chunks_exact(LANES))
    {
        for l in 0..LANES {
            let tv = tc[l];
            let dv = tv - fs;
            dc[l] = dv;
            // `x − x == 0` is the finite test in a form that vectorises (NaN/∞ give NaN).
            let fin = tv - tv == 0.0;
            let good = mc[l] != 0;
            let use_it = fin & good;
            nf[l] += u32::from(!fin & good);
            nok[l] += u32::from(use_it);
            sum[l] += if use_it { dv } else { 0.0 };
            lo[l] = if use_it && tv < lo[l] { tv } else { lo[l] };
            hi[l] = if use_it && tv > hi[l] { tv } else { hi[l] };
        }
    }
    let mut out = (0usize, 0.0f64, 0usize, f32::INFINITY, f32::NEG_INFINITY);
    for l in 0..LANES {
        out = (
            out.0 + nf[l] as usize,
            out.1 + sum[l] as f64,
            out.2 + nok[l] as usize,
            out.3.min(lo[l]),
            out.4.max(hi[l]),
        );
    }
    for i in n..t.len() {
        let (tv, good) = (t[i], m[i] != 0);
        d[i] = tv - fs;
        if good {
            if tv.is_finite() {
                out = (
                    out.0,
                    out.1 + (tv - fs) as f64,
                    out.2 + 1,
                    out.3.min(tv),
                    out.4.max(tv),
                );
            } else {
                out.0 += 1;
            }
        }
    }
    out
}

/// `v = d / l − 1` where `|l| ≥ guard`, else NaN; returns how many were flagged.
fn variation(v: &mut [f32], d: &[f32], l: &[f32], guard: f32) -> usize {
    let mut fl = [0u32; LANES];
    let n = v.len() / LANES * LANES;
    for k in (0..n).step_by(LANES) {
        for j in 0..LANES {
            let lv = l[k + j];
            let ok = lv.abs() >= guard; // false for NaN
            v[k + j] = if ok { d[k + j] / lv - 1.0 } else { f32::NAN };
            fl[j] += u32::from(!ok);
        }
    }
    let mut flagged: usize = fl.iter().map(|&c| c as usize).sum();
    for i in n..v.len() {
        let ok = l[i].abs() >= guard;
        v[i] = if ok { d[i] / l[i] - 1.0 } else { f32::NAN };
        flagged += usize::from(!ok);
    }
    flagged
}

/// What one frame's radiometry did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RadiometryStats {
    /// Pixels of `var_out` set NaN by the heating guard (|L| < min_heating_k or L NaN).
    pub flagged_pixels: usize,
    /// Good pixels whose corrected counts fell outside the Planck curve's domain (NaN T).
    pub nonfinite_temperature: usize,
    /// Bad pixels rebuilt this frame.
    pub rebuilt_pixels: usize,
    /// Bad pixels with no good neighbour in reach (left NaN).
    pub unrepaired_pixels: usize,
    /// Mean ΔT = T − T_freestream over finite good pixels, kelvin.
    pub mean_delta_t_k: f64,
    /// Coldest finite temperature of a good pixel, °C.
    pub min_temp_c: f32,
    /// Warmest finite temperature of a good pixel, °C.
    pub max_temp_c: f32,
}

/// The radiometric front-end for one calibration and processing spec.
#[derive(Debug)]
pub struct Radiometry {
    width: usize,
    height: usize,
    gain: Vec<f32>,
    offset: Vec<f32>,
    lut: PlanckLut,
    fixes: Vec<BadFix>,
    /// 1 for good pixels, 0 for bad (statistics are over good pixels).
    good: Vec<u8>,
    delta: Image<f32>,
    low: Image<f32>,
    blur: GaussianBlur,
    min_heating_k: f32,
}

impl Radiometry {
    /// Builds the stage: checks the calibration, precomputes the table and the
    /// bad-pixel recipes, sizes every buffer.
    pub fn new(
        calib: &RadiometricCalibration,
        processing: &ProcessingSpec,
    ) -> Result<Self, CoreError> {
        let (w, h) = (calib.width, calib.height);
        let n = w * h;
        for (what, len) in [
            ("calibration gain", calib.gain.len()),
            ("calibration offset", calib.offset.len()),
            ("calibration bad-pixel map", calib.bad.len()),
        ] {
            if len != n {
                return Err(CoreError::SizeMismatch {
                    what,
                    expected_w: w,
                    expected_h: h,
                    got_w: len,
                    got_h: 1,
                });
            }
        }
        if !(processing.min_heating_k.is_finite() && processing.min_heating_k >= 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "processing.min_heating_k",
                value: processing.min_heating_k,
                reason: "must be finite and ≥ 0",
            });
        }
        let c = calib.curve;
        if ![c.r, c.b, c.f, c.o].iter().all(|v| v.is_finite()) || c.b <= 0.0 {
            return Err(CoreError::InvalidParameter {
                name: "calibration.curve.b",
                value: c.b,
                reason: "Planck curve parameters must be finite with B > 0",
            });
        }
        let blur = GaussianBlur::new(w, h, processing.lowpass_sigma_px as f32)?;
        let (mut s_lo, mut s_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for i in (0..n).filter(|&i| calib.bad[i] == BadPixel::Good) {
            for raw in [0.0, RAW_MAX_14BIT] {
                let s = calib.gain[i] * raw + calib.offset[i];
                if s.is_finite() {
                    s_lo = s_lo.min(s);
                    s_hi = s_hi.max(s);
                }
            }
        }
        if !s_lo.is_finite() {
            (s_lo, s_hi) = (0.0, RAW_MAX_14BIT);
        }
        Ok(Self {
            width: w,
            height: h,
            gain: calib.gain.clone(),
            offset: calib.offset.clone(),
            lut: PlanckLut::new(c, s_lo, s_hi),
            fixes: build_fixes(w, h, &calib.bad),
            good: calib
                .bad
                .iter()
                .map(|&b| u8::from(b == BadPixel::Good))
                .collect(),
            delta: Image::new(w, h, 0.0),
            low: Image::new(w, h, 0.0),
            blur,
            min_heating_k: processing.min_heating_k as f32,
        })
    }

    /// `(width, height)` of the frames this stage takes.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Bytes of scratch and tables held.
    pub fn scratch_bytes(&self) -> usize {
        (self.gain.capacity() + self.offset.capacity()) * 4
            + self.good.capacity()
            + self.lut.bytes()
            + self.fixes.capacity() * core::mem::size_of::<BadFix>()
            + self.delta.bytes()
            + self.low.bytes()
            + self.blur.scratch_bytes()
    }

    /// The low-pass `L` of the last frame (kelvin), for diagnostics.
    pub fn lowpass(&self) -> &Image<f32> {
        &self.low
    }

    /// Raw counts → `temp_out` (°C) and `var_out` (ΔT / L − 1; ×100 for percent).
    pub fn process(
        &mut self,
        raw: &Image<u16>,
        freestream_c: f64,
        temp_out: &mut Image<f32>,
        var_out: &mut Image<f32>,
    ) -> Result<RadiometryStats, CoreError> {
        check_same_size("Radiometry raw/delta", &self.delta, raw)?;
        check_same_size("Radiometry temp_out", &self.delta, temp_out)?;
        check_same_size("Radiometry var_out", &self.delta, var_out)?;
        if !freestream_c.is_finite() {
            return Err(CoreError::InvalidParameter {
                name: "freestream_c",
                value: freestream_c,
                reason: "must be finite",
            });
        }
        let fs = freestream_c as f32;
        let chunk = self.width * ROWS_PER_TASK;
        let lut = &self.lut;
        // 1 + 3: counts → °C and ΔT; statistics over good pixels.
        let init = (0usize, 0.0f64, 0usize, f32::INFINITY, f32::NEG_INFINITY);
        let (nonfinite, sum, finite, tmin, tmax) = temp_out
            .as_mut_slice()
            .par_chunks_mut(chunk)
            .zip(self.delta.as_mut_slice().par_chunks_mut(chunk))
            .zip(raw.as_slice().par_chunks(chunk))
            .zip(
                self.gain
                    .par_chunks(chunk)
                    .zip(self.offset.par_chunks(chunk)),
            )
            .zip(self.good.par_chunks(chunk))
            .map(|((((t, d), r), (g, o)), m)| {
                // Corrected counts (vectorised), then the table (a gather).
                for i in 0..t.len() {
                    t[i] = g[i] * r[i] as f32 + o[i];
                }
                for v in t.iter_mut() {
                    *v = lut.kelvin(*v) - ZERO_C_K;
                }
                temperature_stats(t, d, m, fs)
            })
            .reduce(
                || init,
                |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3.min(b.3), a.4.max(b.4)),
            );
        // 2: bad pixels from good neighbours only.
        let (temp, delta) = (temp_out.as_mut_slice(), self.delta.as_mut_slice());
        let mut unrepaired = 0;
        for f in &self.fixes {
            let v = f.value(temp);
            unrepaired += usize::from(f.n == 0);
            temp[f.idx as usize] = v;
            delta[f.idx as usize] = v - fs;
        }
        let any_nan = nonfinite > 0 || unrepaired > 0;
        // 4: low-pass.
        if any_nan {
            self.blur.process_masked(&self.delta, &mut self.low)?;
        } else {
            self.blur.process(&self.delta, &mut self.low)?;
        }
        // 5: fractional variation with the heating guard.
        let guard = self.min_heating_k;
        let flagged: usize = var_out
            .as_mut_slice()
            .par_chunks_mut(chunk)
            .zip(self.delta.as_slice().par_chunks(chunk))
            .zip(self.low.as_slice().par_chunks(chunk))
            .map(|((v, d), l)| variation(v, d, l, guard))
            .sum();
        Ok(RadiometryStats {
            flagged_pixels: flagged,
            nonfinite_temperature: nonfinite,
            rebuilt_pixels: self.fixes.len() - unrepaired,
            unrepaired_pixels: unrepaired,
            mean_delta_t_k: if finite > 0 {
                sum / finite as f64
            } else {
                f64::NAN
            },
            min_temp_c: tmin,
            max_temp_c: tmax,
        })
    }
}
