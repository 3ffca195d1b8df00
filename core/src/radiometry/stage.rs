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
//!
//! Passes: 1 and 3 are one rayon pass over row chunks (counts, table, ΔT, finite count);
//! 2 touches only the listed bad pixels; 4's last (horizontal) pass runs 5 on each row
//! group while it is in cache ([`GaussianBlur::process_then`]). With
//! [`Radiometry::process_with_counts`] pass 1 also stores the corrected counts, the
//! radiance-linear image for fiducial detection.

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

/// `x · 0 == 0` is the finite test in a form that vectorises (NaN and ±∞ give NaN).
#[inline(always)]
fn finite(x: f32) -> bool {
    x * 0.0 == 0.0
}

/// ΔT into `d`; returns how many of `t` are not finite.
fn delta_and_count(t: &[f32], d: &mut [f32], fs: f32) -> usize {
    let mut nf = [0u32; LANES];
    for (tc, dc) in t.chunks_exact(LANES).zip(d.chunks_exact_mut(LANES)) {
        for l in 0..LANES {
            dc[l] = tc[l] - fs;
            nf[l] += u32::from(!finite(tc[l]));
        }
    }
    let n = t.len() / LANES * LANES;
    let mut out: usize = nf.iter().map(|&c| c as usize).sum();
    for i in n..t.len() {
        d[i] = t[i] - fs;
        out += usize::from(!finite(t[i]));
    }
    out
}

/// Corrected counts in `t` → °C in place, ΔT into `d`; returns how many are not finite.
#[inline]
fn to_celsius_and_delta(lut: &PlanckLut, t: &mut [f32], d: &mut [f32], fs: f32) -> usize {
    for v in t.iter_mut() {
        *v = lut.kelvin(*v) - ZERO_C_K;
    }
    delta_and_count(t, d, fs)
}

/// Per-chunk results of the last pass: flagged, finite count, ΣΔT, min ΔT, max ΔT.
type VarStats = (usize, usize, f64, f32, f32);

/// `v = d / l − 1` where `|l| ≥ guard`, else NaN; with the ΔT statistics.
fn variation(v: &mut [f32], d: &[f32], l: &[f32], guard: f32) -> VarStats {
    let mut fl = [0u32; LANES];
    let mut nok = [0u32; LANES];
    let mut sum = [0.0f32; LANES];
    let mut lo = [f32::INFINITY; LANES];
    let mut hi = [f32::NEG_INFINITY; LANES];
    let n = v.len() / LANES * LANES;
    for k in (0..n).step_by(LANES) {
        for j in 0..LANES {
            let (dv, lv) = (d[k + j], l[k + j]);
            let ok = lv.abs() >= guard; // false for NaN
            v[k + j] = if ok { dv / lv - 1.0 } else { f32::NAN };
            fl[j] += u32::from(!ok);
            let f = finite(dv);
            nok[j] += u32::from(f);
            sum[j] += if f { dv } else { 0.0 };
            lo[j] = if f && dv < lo[j] { dv } else { lo[j] };
            hi[j] = if f && dv > hi[j] { dv } else { hi[j] };
        }
    }
    let mut out: VarStats = (0, 0, 0.0, f32::INFINITY, f32::NEG_INFINITY);
    for j in 0..LANES {
        out = (
            out.0 + fl[j] as usize,
            out.1 + nok[j] as usize,
            out.2 + sum[j] as f64,
            out.3.min(lo[j]),
            out.4.max(hi[j]),
        );
    }
    for i in n..v.len() {
        let ok = l[i].abs() >= guard;
        v[i] = if ok { d[i] / l[i] - 1.0 } else { f32::NAN };
        out.0 += usize::from(!ok);
        if finite(d[i]) {
            out = (
                out.0,
                out.1 + 1,
                out.2 + d[i] as f64,
                out.3.min(d[i]),
                out.4.max(d[i]),
            );
        }
    }
    out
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
    /// Mean ΔT = T − T_freestream over finite pixels (bad ones at their rebuilt value), K.
    pub mean_delta_t_k: f64,
    /// Coldest finite temperature (bad pixels at their rebuilt value), °C.
    pub min_temp_c: f32,
    /// Warmest finite temperature (bad pixels at their rebuilt value), °C.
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
        self.run(raw, freestream_c, temp_out, var_out, None)
    }

    /// [`Radiometry::process`], also writing `counts_out`: the gain/offset-corrected
    /// counts (radiance-linear, rising with temperature) with bad pixels rebuilt from
    /// the same good neighbours. Fiducial edges are symmetric in this image (the sensor
    /// averages radiance over a pixel), unlike in °C, where the Planck curve skews
    /// the edges of cold (reflecting) fiducials; detect fiducials on it. No extra
    /// allocation; costs one more image write.
    pub fn process_with_counts(
        &mut self,
        raw: &Image<u16>,
        freestream_c: f64,
        temp_out: &mut Image<f32>,
        var_out: &mut Image<f32>,
        counts_out: &mut Image<f32>,
    ) -> Result<RadiometryStats, CoreError> {
        check_same_size("Radiometry counts_out", &self.delta, counts_out)?;
        self.run(raw, freestream_c, temp_out, var_out, Some(counts_out))
    }

    fn run(
        &mut self,
        raw: &Image<u16>,
        freestream_c: f64,
        temp_out: &mut Image<f32>,
        var_out: &mut Image<f32>,
        mut counts_out: Option<&mut Image<f32>>,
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
        let w = self.width;
        let chunk = w * ROWS_PER_TASK;
        let lut = &self.lut;
        // 1 + 3, one pass over row chunks: corrected counts → °C → ΔT.
        let gain_offset = self
            .gain
            .par_chunks(chunk)
            .zip(self.offset.par_chunks(chunk));
        let temp_delta = temp_out
            .as_mut_slice()
            .par_chunks_mut(chunk)
            .zip(self.delta.as_mut_slice().par_chunks_mut(chunk));
        let nonfinite_all: usize = match counts_out.as_deref_mut() {
            Some(c) => temp_delta
                .zip(c.as_mut_slice().par_chunks_mut(chunk))
                .zip(raw.as_slice().par_chunks(chunk))
                .zip(gain_offset)
                .map(|((((t, d), c), r), (g, o))| {
                    for i in 0..t.len() {
                        let s = g[i] * r[i] as f32 + o[i];
                        c[i] = s;
                        t[i] = s;
                    }
                    to_celsius_and_delta(lut, t, d, fs)
                })
                .sum(),
            None => temp_delta
                .zip(raw.as_slice().par_chunks(chunk))
                .zip(gain_offset)
                .map(|(((t, d), r), (g, o))| {
                    for i in 0..t.len() {
                        t[i] = g[i] * r[i] as f32 + o[i];
                    }
                    to_celsius_and_delta(lut, t, d, fs)
                })
                .sum(),
        };
        // 2: bad pixels from good neighbours only (only the listed pixels are touched).
        let (temp, delta) = (temp_out.as_mut_slice(), self.delta.as_mut_slice());
        let (mut unrepaired, mut bad_nonfinite) = (0, 0);
        for f in &self.fixes {
            let v = f.value(temp);
            unrepaired += usize::from(f.n == 0);
            bad_nonfinite += usize::from(!temp[f.idx as usize].is_finite());
            temp[f.idx as usize] = v;
            delta[f.idx as usize] = v - fs;
        }
        if let Some(c) = counts_out {
            let c = c.as_mut_slice();
            for f in &self.fixes {
                c[f.idx as usize] = f.value(c);
            }
        }
        // Bad pixels' own (overwritten) values do not count.
        let nonfinite = nonfinite_all - bad_nonfinite;
        let any_nan = nonfinite > 0 || unrepaired > 0;
        // 4 + 5: low-pass, and the fractional variation with the heating guard.
        let guard = self.min_heating_k;
        let identity = || (0, 0, 0.0, f32::INFINITY, f32::NEG_INFINITY);
        let reduce = |a: VarStats, b: VarStats| {
            (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3.min(b.3), a.4.max(b.4))
        };
        let (flagged, finite, sum, dmin, dmax) = if any_nan {
            self.blur.process_masked(&self.delta, &mut self.low)?;
            var_out
                .as_mut_slice()
                .par_chunks_mut(chunk)
                .zip(self.delta.as_slice().par_chunks(chunk))
                .zip(self.low.as_slice().par_chunks(chunk))
                .map(|((v, d), l)| variation(v, d, l, guard))
                .reduce(identity, reduce)
        } else {
            // Fused: each row group is divided while the low-pass rows are in cache.
            let delta = self.delta.as_slice();
            self.blur.process_then(
                &self.delta,
                &mut self.low,
                var_out,
                |y0, l, v| variation(v, &delta[y0 * w..y0 * w + l.len()], l, guard),
                identity,
                reduce,
            )?
        };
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
            min_temp_c: dmin + fs,
            max_temp_c: dmax + fs,
        })
    }
}
