//! The radiometric front-end stage (paper §4).
//!
//! Per frame, on caller-owned buffers, allocation-free:
//! 1. `corrected = gain · raw + offset` (two-point correction to the array's median
//!    pixel), then kelvin through the Planck curve by table ([`PlanckLut`]);
//! 2. bad pixels rebuilt from their precomputed good neighbours ([`BadFix`]);
//! 3. `temp_out` = temperature in °C; `ΔT = T − T_freestream`;
//! 4. `L = Gaussian(ΔT, lowpass_sigma_px)`, normalised so non-finite ΔT do not count;
//! 5. `var_out = ΔT / L − 1`, the local fractional variation of heat transfer, hence of
//!    shear stress (×100 gives percent). Where `|L| < min_heating_k` (or L is NaN, or
//!    ΔT is not finite) the pixel is NaN and counted as flagged.
//!
//! Dividing by the low-pass makes it agnostic of heating (ΔT > 0) or cooling (ΔT < 0).
//!
//! **Passes, large σ** (σ ≥ 12 px, the default 24 px: [`DecimatedGaussian`]): pass A
//! runs 1 + 3 over bands of `f` rows (rayon) and, while the band is in cache, sums ΔT
//! over its `f × f` boxes; 2 touches only the listed bad pixels and swaps their box
//! contributions; 4 blurs the `1/f²`-sized box grid; pass B computes 5 row by row,
//! upsampling L on the fly. The image is read twice and written twice (plus the
//! counts with [`Radiometry::process_with_counts`]); no ΔT or full-size L image exists.
//! L's error against the exact Gaussian is the decimated kernel's (module doc there;
//! test `variation_matches_exact_lowpass`: 0.54 % of ΔT/L at the border of a frame
//! with ±40 % pixel non-uniformity, 0.32 % for the full-resolution path).
//!
//! **Passes, small σ**: 1 + 3 are one rayon pass over row chunks (counts, table, ΔT);
//! 2 as above; 4 is the full-resolution [`GaussianBlur`] (masked when any ΔT is NaN)
//! and its last (horizontal) pass runs 5 on each row group while it is in cache
//! ([`GaussianBlur::process_then`]).
//!
//! With [`Radiometry::process_with_counts`] pass 1 also stores the corrected counts,
//! the radiance-linear image for fiducial detection.

use rayon::prelude::*;

use super::badfix::{BadFix, build_fixes};
use super::calibration::{BadPixel, RadiometricCalibration};
use super::lut::{PlanckLut, RAW_MAX_14BIT};
use crate::CoreError;
use crate::image::{Image, check_same_size};
use crate::kernels::GaussianBlur;
use crate::kernels::decimated::{DecimatedGaussian, factor_for_sigma};
use crate::rig::ProcessingSpec;

/// Kelvin at 0 °C.
pub const ZERO_C_K: f32 = 273.15;
/// Rows per rayon task in the element-wise passes (4 rows = 16 KiB of f32 at 1024 wide).
const ROWS_PER_TASK: usize = 4;

/// Lanes of the vectorised element-wise loops.
const LANES: usize = 8;

use crate::kernels::finite::finite;

/// Corrected counts in `t` → °C in place; returns how many are not finite.
#[inline]
fn to_celsius(lut: &PlanckLut, t: &mut [f32]) -> usize {
    let mut nf = [0u32; LANES];
    let mut chunks = t.chunks_exact_mut(LANES);
    for tc in &mut chunks {
        let Ok(tc) = <&mut [f32; LANES]>::try_from(tc) else {
            continue; // never: `chunks_exact_mut(LANES)`
        };
        lut.kelvin_lanes(tc);
        for l in 0..LANES {
            tc[l] -= ZERO_C_K;
            nf[l] += u32::from(!finite(tc[l]));
        }
    }
    let mut out: usize = nf.iter().map(|&c| c as usize).sum();
    for v in chunks.into_remainder() {
        *v = lut.kelvin(*v) - ZERO_C_K;
        out += usize::from(!finite(*v));
    }
    out
}

/// One band of pass 1: raw → corrected counts (into `c` if given) → °C in `t`;
/// returns how many are not finite.
#[inline]
fn counts_to_celsius(
    lut: &PlanckLut,
    t: &mut [f32],
    c: Option<&mut [f32]>,
    r: &[u16],
    g: &[f32],
    o: &[f32],
) -> usize {
    match c {
        Some(c) => {
            for i in 0..t.len() {
                let s = g[i] * r[i] as f32 + o[i];
                c[i] = s;
                t[i] = s;
            }
        }
        None => {
            for i in 0..t.len() {
                t[i] = g[i] * r[i] as f32 + o[i];
            }
        }
    }
    to_celsius(lut, t)
}

/// Per-chunk results of the last pass: flagged, finite count, ΣΔT, min ΔT, max ΔT.
type VarStats = (usize, usize, f64, f32, f32);

const VAR_IDENTITY: VarStats = (0, 0, 0.0, f32::INFINITY, f32::NEG_INFINITY);

fn var_reduce(a: VarStats, b: VarStats) -> VarStats {
    (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3.min(b.3), a.4.max(b.4))
}

/// `v = ΔT / L − 1` with `ΔT = t − fs` and `L = la + lt·(lb − la)` (a row of the
/// decimated low-pass; `la == lb`, `lt = 0` for a full-resolution one) where ΔT is
/// finite and `|L| ≥ guard`, else NaN (counted as flagged); with the ΔT statistics.
fn variation(
    v: &mut [f32],
    t: &[f32],
    fs: f32,
    (la, lb, lt): (&[f32], &[f32], f32),
    guard: f32,
) -> VarStats {
    let mut fl = [0u32; LANES];
    let mut nok = [0u32; LANES];
    let mut sum = [0.0f32; LANES];
    let mut lo = [f32::INFINITY; LANES];
    let mut hi = [f32::NEG_INFINITY; LANES];
    let n = v.len().min(t.len()).min(la.len()).min(lb.len());
    let body = n / LANES * LANES;
    // Written as whole-lane array steps with select-style conditionals so LLVM emits
    // packed SSE/NEON code (a per-element `if` on the statistics kept it scalar:
    // ~30 instructions per pixel under callgrind).
    let lanes = v[..body]
        .chunks_exact_mut(LANES)
        .zip(t[..body].chunks_exact(LANES))
        .zip(la[..body].chunks_exact(LANES))
        .zip(lb[..body].chunks_exact(LANES));
    for (((v, t), la), lb) in lanes {
        let mut dv = [0.0f32; LANES];
        let mut lv = [0.0f32; LANES];
        for j in 0..LANES {
            dv[j] = t[j] - fs;
            lv[j] = la[j] + lt * (lb[j] - la[j]);
        }
        for j in 0..LANES {
            let f = finite(dv[j]);
            let ok = f & (lv[j].abs() >= guard); // false for NaN
            v[j] = if ok { dv[j] / lv[j] - 1.0 } else { f32::NAN };
            fl[j] += u32::from(!ok);
            nok[j] += u32::from(f);
            let (d0, dlo, dhi) = if f {
                (dv[j], dv[j], dv[j])
            } else {
                (0.0, f32::INFINITY, f32::NEG_INFINITY)
            };
            sum[j] += d0;
            lo[j] = if dlo < lo[j] { dlo } else { lo[j] };
            hi[j] = if dhi > hi[j] { dhi } else { hi[j] };
        }
    }
    let mut out = VAR_IDENTITY;
    for j in 0..LANES {
        out = var_reduce(
            out,
            (fl[j] as usize, nok[j] as usize, sum[j] as f64, lo[j], hi[j]),
        );
    }
    for i in body..n {
        let dv = t[i] - fs;
        let lv = la[i] + lt * (lb[i] - la[i]);
        let ok = finite(dv) && lv.abs() >= guard;
        v[i] = if ok { dv / lv - 1.0 } else { f32::NAN };
        out.0 += usize::from(!ok);
        if finite(dv) {
            out = var_reduce(out, (0, 1, dv as f64, dv, dv));
        }
    }
    out
}

/// How the low-pass `L` is computed.
// One per stage, built once: the variants' size difference costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
enum LowPass {
    /// σ below the decimation threshold: a full-resolution blur of the ΔT image.
    Full {
        blur: GaussianBlur,
        delta: Image<f32>,
        low: Image<f32>,
    },
    /// Large σ: box sums of ΔT fused into pass 1, blurred on the decimated grid,
    /// upsampled in the last pass ([`DecimatedGaussian`]).
    Decimated(DecimatedGaussian),
}

/// What one frame's radiometry did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RadiometryStats {
    /// Pixels of `var_out` that are NaN: the heating guard (|L| < min_heating_k or L
    /// NaN) or no temperature (ΔT not finite: out of the curve's domain, unrepaired).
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
    lowpass: LowPass,
    min_heating_k: f32,
}

impl Radiometry {
    /// Builds the stage: checks the calibration, precomputes the table and the
    /// bad-pixel recipes, sizes every buffer.
    pub fn new(
        calib: &RadiometricCalibration,
        processing: &ProcessingSpec,
    ) -> Result<Self, CoreError> {
        Self::build(calib, processing, true)
    }

    /// [`Radiometry::new`] with the low-pass always at full resolution (the reference
    /// the decimated one is tested against).
    pub fn new_full_resolution(
        calib: &RadiometricCalibration,
        processing: &ProcessingSpec,
    ) -> Result<Self, CoreError> {
        Self::build(calib, processing, false)
    }

    fn build(
        calib: &RadiometricCalibration,
        processing: &ProcessingSpec,
        decimate: bool,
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
        let sigma = processing.lowpass_sigma_px as f32;
        let lowpass = if decimate && factor_for_sigma(sigma) > 1 {
            LowPass::Decimated(DecimatedGaussian::new(w, h, sigma)?)
        } else {
            LowPass::Full {
                blur: GaussianBlur::new(w, h, sigma)?,
                delta: Image::new(w, h, 0.0),
                low: Image::new(w, h, 0.0),
            }
        };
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
            lowpass,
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
            + match &self.lowpass {
                LowPass::Full { blur, delta, low } => {
                    blur.scratch_bytes() + delta.bytes() + low.bytes()
                }
                LowPass::Decimated(d) => d.scratch_bytes(),
            }
    }

    /// The decimation factor of the low-pass (1: computed at full resolution; see
    /// [`DecimatedGaussian`]).
    pub fn lowpass_factor(&self) -> usize {
        match &self.lowpass {
            LowPass::Full { .. } => 1,
            LowPass::Decimated(d) => d.factor(),
        }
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
        check_same_size("Radiometry counts_out", temp_out, counts_out)?;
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
        let size_err = |what, got: (usize, usize)| CoreError::SizeMismatch {
            what,
            expected_w: self.width,
            expected_h: self.height,
            got_w: got.0,
            got_h: got.1,
        };
        let size = (self.width, self.height);
        for (what, got) in [
            ("Radiometry raw", raw.size()),
            ("Radiometry temp_out", temp_out.size()),
            ("Radiometry var_out", var_out.size()),
        ] {
            if got != size {
                return Err(size_err(what, got));
            }
        }
        if !freestream_c.is_finite() {
            return Err(CoreError::InvalidParameter {
                name: "freestream_c",
                value: freestream_c,
                reason: "must be finite",
            });
        }
        let fs = freestream_c as f32;
        let w = self.width;
        let lut = &self.lut;
        let guard = self.min_heating_k;
        let (gain, offset, fixes) = (&self.gain, &self.offset, &self.fixes);
        let (flagged, finite, sum, dmin, dmax, nonfinite, unrepaired) = match &mut self.lowpass {
            LowPass::Decimated(dec) => {
                let f = dec.factor();
                let (sw, band) = (dec.small_size().0, w * f);
                // 1 + 3, one pass over bands of f rows: corrected counts → °C, and the
                // low-pass's box sums of ΔT while the band is in cache.
                let (sums, cnts) = dec.sums_mut();
                let small = sums.par_chunks_mut(sw).zip(cnts.par_chunks_mut(sw));
                let inputs = raw
                    .as_slice()
                    .par_chunks(band)
                    .zip(gain.par_chunks(band))
                    .zip(offset.par_chunks(band));
                let temp = temp_out.as_mut_slice().par_chunks_mut(band);
                let band_pass = |t: &mut [f32], c, r, g, o, s: &mut [f32], n: &mut [f32]| {
                    let nf = counts_to_celsius(lut, t, c, r, g, o);
                    DecimatedGaussian::box_sums_band(t, w, f, fs, s, n);
                    nf
                };
                let nonfinite_all: usize = match counts_out.as_deref_mut() {
                    Some(c) => temp
                        .zip(c.as_mut_slice().par_chunks_mut(band))
                        .zip(inputs)
                        .zip(small)
                        .map(|(((t, c), ((r, g), o)), (s, n))| band_pass(t, Some(c), r, g, o, s, n))
                        .sum(),
                    None => temp
                        .zip(inputs)
                        .zip(small)
                        .map(|((t, ((r, g), o)), (s, n))| band_pass(t, None, r, g, o, s, n))
                        .sum(),
                };
                // 2: bad pixels from good neighbours; their box sums follow.
                let temp = temp_out.as_mut_slice();
                let (mut unrepaired, mut bad_nonfinite) = (0, 0);
                for fx in fixes {
                    let i = fx.idx as usize;
                    let (old, v) = (temp[i], fx.value(temp));
                    unrepaired += usize::from(fx.n == 0);
                    bad_nonfinite += usize::from(!old.is_finite());
                    temp[i] = v;
                    dec.correct(i % w, i / w, old - fs, v - fs);
                }
                if let Some(c) = counts_out {
                    let c = c.as_mut_slice();
                    for fx in fixes {
                        c[fx.idx as usize] = fx.value(c);
                    }
                }
                // 4: the low-pass on the small grid; 5: the variation, upsampling L
                // row by row.
                dec.smooth(temp, fs)?;
                let dec = &*dec;
                let (fl, nok, sum, lo, hi) = var_out
                    .as_mut_slice()
                    .par_chunks_mut(w)
                    .zip(temp_out.as_slice().par_chunks(w))
                    .enumerate()
                    .with_min_len(ROWS_PER_TASK)
                    .map(|(y, (v, t))| variation(v, t, fs, dec.row(y), guard))
                    .reduce(|| VAR_IDENTITY, var_reduce);
                (
                    fl,
                    nok,
                    sum,
                    lo,
                    hi,
                    nonfinite_all - bad_nonfinite,
                    unrepaired,
                )
            }
            LowPass::Full { blur, delta, low } => {
                let chunk = w * ROWS_PER_TASK;
                let inputs = raw
                    .as_slice()
                    .par_chunks(chunk)
                    .zip(gain.par_chunks(chunk))
                    .zip(offset.par_chunks(chunk));
                let temp_delta = temp_out
                    .as_mut_slice()
                    .par_chunks_mut(chunk)
                    .zip(delta.as_mut_slice().par_chunks_mut(chunk));
                let chunk_pass = |t: &mut [f32], d: &mut [f32], c, r, g, o| {
                    let nf = counts_to_celsius(lut, t, c, r, g, o);
                    for (d, &t) in d.iter_mut().zip(t.iter()) {
                        *d = t - fs;
                    }
                    nf
                };
                // 1 + 3, one pass over row chunks: corrected counts → °C → ΔT.
                let nonfinite_all: usize = match counts_out.as_deref_mut() {
                    Some(c) => temp_delta
                        .zip(c.as_mut_slice().par_chunks_mut(chunk))
                        .zip(inputs)
                        .map(|(((t, d), c), ((r, g), o))| chunk_pass(t, d, Some(c), r, g, o))
                        .sum(),
                    None => temp_delta
                        .zip(inputs)
                        .map(|((t, d), ((r, g), o))| chunk_pass(t, d, None, r, g, o))
                        .sum(),
                };
                // 2: bad pixels from good neighbours only (only the listed pixels).
                let (temp, dl) = (temp_out.as_mut_slice(), delta.as_mut_slice());
                let (mut unrepaired, mut bad_nonfinite) = (0, 0);
                for fx in fixes {
                    let v = fx.value(temp);
                    unrepaired += usize::from(fx.n == 0);
                    bad_nonfinite += usize::from(!temp[fx.idx as usize].is_finite());
                    temp[fx.idx as usize] = v;
                    dl[fx.idx as usize] = v - fs;
                }
                if let Some(c) = counts_out {
                    let c = c.as_mut_slice();
                    for fx in fixes {
                        c[fx.idx as usize] = fx.value(c);
                    }
                }
                // Bad pixels' own (overwritten) values do not count.
                let nonfinite = nonfinite_all - bad_nonfinite;
                let any_nan = nonfinite > 0 || unrepaired > 0;
                // 4 + 5: low-pass, and the fractional variation with the heating guard.
                let temp = temp_out.as_slice();
                let (fl, nok, sum, lo, hi) = if any_nan {
                    blur.process_masked(delta, low)?;
                    var_out
                        .as_mut_slice()
                        .par_chunks_mut(chunk)
                        .zip(temp.par_chunks(chunk))
                        .zip(low.as_slice().par_chunks(chunk))
                        .map(|((v, t), l)| variation(v, t, fs, (l, l, 0.0), guard))
                        .reduce(|| VAR_IDENTITY, var_reduce)
                } else {
                    // Fused: each row group is divided while the low-pass rows are in cache.
                    blur.process_then(
                        delta,
                        low,
                        var_out,
                        |y0, l, v| variation(v, &temp[y0 * w..], fs, (l, l, 0.0), guard),
                        || VAR_IDENTITY,
                        var_reduce,
                    )?
                };
                (fl, nok, sum, lo, hi, nonfinite, unrepaired)
            }
        };
        Ok(RadiometryStats {
            flagged_pixels: flagged,
            nonfinite_temperature: nonfinite,
            rebuilt_pixels: fixes.len() - unrepaired,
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
