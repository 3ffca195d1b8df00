//! Stage tests on synthetic frames: heated and cooled models, bad pixels, the guard.

use super::*;
use crate::image::Image;
use crate::kernels::GaussianBlur;
use crate::rig::ProcessingSpec;

pub(crate) const CURVE: PlanckCurve = PlanckCurve {
    r: 4.2e6,
    b: 1500.0,
    f: 1.0,
    o: -2000.0,
};

/// A calibration with smooth gain/offset non-uniformity and the given bad pixels.
fn calib(w: usize, h: usize, bad: &[(usize, usize, BadPixel)]) -> RadiometricCalibration {
    let n = w * h;
    let mut c = RadiometricCalibration {
        width: w,
        height: h,
        gain: (0..n)
            .map(|i| 1.0 + 0.03 * ((i % 13) as f32 / 13.0 - 0.5))
            .collect(),
        offset: (0..n)
            .map(|i| 20.0 * ((i % 7) as f32 / 7.0 - 0.5))
            .collect(),
        bad: vec![BadPixel::Good; n],
        curve: CURVE,
        plate_residual_k: vec![],
    };
    for &(x, y, b) in bad {
        c.bad[y * w + x] = b;
    }
    c
}

/// Raw counts that the calibration maps to `t_c` (rounded to integers, 14-bit clip).
fn raw_for(c: &RadiometricCalibration, t_c: &Image<f32>) -> Image<u16> {
    let mut raw = Image::new(c.width, c.height, 0u16);
    for (i, r) in raw.as_mut_slice().iter_mut().enumerate() {
        let s = CURVE.counts(t_c.as_slice()[i] as f64 + 273.15);
        *r = ((s - c.offset[i] as f64) / c.gain[i] as f64)
            .round()
            .clamp(0.0, 16383.0) as u16;
    }
    raw
}

/// The model wall: T_fs + ΔT0 · (slow heating variation) · (1 + 0.05·streaks + a front step).
fn truth(w: usize, h: usize, fs: f32, dt0: f32) -> Image<f32> {
    let mut t = Image::new(w, h, 0.0f32);
    for y in 0..h {
        for x in 0..w {
            let slow = 1.0 + 0.3 * (x as f32 / w as f32);
            let front = if x > w / 2 { 0.15 } else { 0.0 };
            let streak = 0.05 * (y as f32 * 0.9).sin();
            t.set(x, y, fs + dt0 * slow * (1.0 + streak + front));
        }
    }
    t
}

struct Outcome {
    truth_c: Image<f32>,
    temp_c: Image<f32>,
    var: Image<f32>,
    truth_var: Image<f32>,
    stats: RadiometryStats,
}

fn run(dt0: f32, bad: &[(usize, usize, BadPixel)]) -> Outcome {
    let (w, h, fs) = (96, 80, -10.0f32);
    let c = calib(w, h, bad);
    let spec = ProcessingSpec {
        lowpass_sigma_px: 8.0,
        ..ProcessingSpec::default()
    };
    let truth_c = truth(w, h, fs, dt0);
    let mut raw = raw_for(&c, &truth_c);
    for &(x, y, b) in bad {
        raw.set(x, y, if b == BadPixel::Dead { 0 } else { 16383 });
    }
    let mut st = Radiometry::new(&c, &spec).unwrap();
    let (mut temp_c, mut var) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
    let stats = st.process(&raw, fs as f64, &mut temp_c, &mut var).unwrap();
    // Truth %-variation: the same low-pass on the true ΔT.
    let mut d = truth_c.clone();
    d.as_mut_slice().iter_mut().for_each(|v| *v -= fs);
    let mut l = Image::new(w, h, 0.0);
    GaussianBlur::new(w, h, 8.0)
        .unwrap()
        .process(&d, &mut l)
        .unwrap();
    let mut truth_var = Image::new(w, h, 0.0);
    for i in 0..w * h {
        truth_var.as_mut_slice()[i] = d.as_slice()[i] / l.as_slice()[i] - 1.0;
    }
    Outcome {
        truth_c,
        temp_c,
        var,
        truth_var,
        stats,
    }
}

fn max_diff(a: &Image<f32>, b: &Image<f32>) -> f32 {
    max_diff_except(a, b, &[])
}

/// Max |a − b| over pixels not in `skip`.
fn max_diff_except(a: &Image<f32>, b: &Image<f32>, skip: &[(usize, usize, BadPixel)]) -> f32 {
    let w = a.width();
    a.as_slice()
        .iter()
        .zip(b.as_slice())
        .enumerate()
        .filter(|(i, _)| !skip.iter().any(|&(x, y, _)| y * w + x == *i))
        .map(|(_, (x, y))| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Heated (ΔT ≈ +5 K) and cooled (ΔT ≈ −5 K) models give the same %-variation image.
/// Tolerance on good pixels: integer raw counts quantise T to ~1.5 mK (≈ 3e-4 of ΔT);
/// 2e-3 leaves room for the f32 table. Rebuilt pixels sit on 0.25 K streaks of period
/// 7 px that a neighbour average cannot follow (≤ 0.1 K, ≤ 0.03 in the variation).
#[test]
fn heated_and_cooled_match_truth() {
    let bad = [
        (10, 10, BadPixel::Dead),
        (11, 10, BadPixel::Stuck),
        (50, 40, BadPixel::Flickering),
    ];
    for dt0 in [5.0f32, -5.0] {
        let o = run(dt0, &bad);
        let et = max_diff_except(&o.temp_c, &o.truth_c, &bad);
        assert!(et < 0.005, "T err {et}");
        assert!(max_diff(&o.temp_c, &o.truth_c) < 0.12);
        let e = max_diff_except(&o.var, &o.truth_var, &bad);
        assert!(e < 2e-3, "ΔT0 {dt0}: var err {e}");
        assert!(max_diff(&o.var, &o.truth_var) < 0.03);
        assert_eq!(o.stats.flagged_pixels, 0);
        assert_eq!(o.stats.rebuilt_pixels, 3);
        assert_eq!(o.stats.nonfinite_temperature, 0);
        assert!(
            (o.stats.mean_delta_t_k - dt0 as f64 * 1.15 * 1.075).abs() < 0.1 * dt0.abs() as f64
        );
    }
    let h = run(5.0, &bad);
    let c = run(-5.0, &bad);
    assert!(max_diff_except(&h.var, &c.var, &bad) < 2e-3);
}

/// Bad pixels never leak: a dead (raw 0) and a stuck (raw 16383) pixel come out at the
/// neighbours' temperature (within the 0.1 K a neighbour average misses on the streaks).
#[test]
fn bad_pixels_rebuilt_from_neighbours() {
    let bad = [
        (30, 30, BadPixel::Dead),
        (31, 30, BadPixel::Stuck),
        (30, 31, BadPixel::Dead),
    ];
    let o = run(5.0, &bad);
    for &(x, y, _) in &bad {
        assert!((o.temp_c.get(x, y) - o.truth_c.get(x, y)).abs() < 0.12);
    }
}

/// With no heating the guard flags every pixel instead of amplifying noise.
#[test]
fn guard_flags_unheated_model() {
    let o = run(0.01, &[]);
    assert_eq!(o.stats.flagged_pixels, 96 * 80);
    assert!(o.var.as_slice().iter().all(|v| v.is_nan()));
}

#[test]
fn rejects_mismatched_sizes() {
    let c = calib(8, 8, &[]);
    let mut st = Radiometry::new(&c, &ProcessingSpec::default()).unwrap();
    let raw = Image::new(8, 7, 0u16);
    let (mut t, mut v) = (Image::new(8, 8, 0.0), Image::new(8, 8, 0.0));
    assert!(st.process(&raw, 0.0, &mut t, &mut v).is_err());
    let mut bad = c.clone();
    bad.gain.pop();
    assert!(Radiometry::new(&bad, &ProcessingSpec::default()).is_err());
}

/// Scratch does not grow after the first frame.
#[test]
fn scratch_is_fixed() {
    let c = calib(32, 32, &[(3, 3, BadPixel::Dead)]);
    let mut st = Radiometry::new(&c, &ProcessingSpec::default()).unwrap();
    let b0 = st.scratch_bytes();
    let raw = Image::new(32, 32, 9000u16);
    let (mut t, mut v) = (Image::new(32, 32, 0.0), Image::new(32, 32, 0.0));
    for _ in 0..3 {
        st.process(&raw, -20.0, &mut t, &mut v).unwrap();
    }
    assert_eq!(st.scratch_bytes(), b0);
}

/// A good pixel whose corrected counts fall below the curve's domain is NaN, counted,
/// and the low-pass ignores it (masked path) so its neighbours stay finite.
#[test]
fn out_of_domain_pixel_is_counted_and_masked() {
    let (w, h) = (40, 30);
    let mut c = calib(w, h, &[]);
    c.offset[15 * w + 20] = -1.0e5;
    let tt = truth(w, h, 0.0, 5.0);
    let raw = raw_for(&calib(w, h, &[]), &tt);
    let mut st = Radiometry::new(&c, &ProcessingSpec::default()).unwrap();
    let (mut t, mut v) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
    let s = st.process(&raw, 0.0, &mut t, &mut v).unwrap();
    assert_eq!(s.nonfinite_temperature, 1);
    assert!(t.get(20, 15).is_nan() && v.get(20, 15).is_nan());
    assert!(v.get(21, 15).is_finite() && v.get(19, 14).is_finite());
    assert_eq!(s.flagged_pixels, 1);
}

/// `process_with_counts` gives the same °C and variation as `process`, and the counts
/// are `gain · raw + offset` on good pixels and rebuilt (finite, near the neighbours')
/// on bad ones, whatever the bad pixel's raw value.
#[test]
fn counts_output_is_corrected_and_rebuilt() {
    let (w, h, fs) = (64, 48, 2.0f32);
    let bad = [(10, 10, BadPixel::Dead), (11, 10, BadPixel::Stuck)];
    let c = calib(w, h, &bad);
    let spec = ProcessingSpec {
        lowpass_sigma_px: 6.0,
        ..ProcessingSpec::default()
    };
    let mut raw = raw_for(&c, &truth(w, h, fs, 4.0));
    raw.set(10, 10, 0);
    raw.set(11, 10, 16383);
    let mut st = Radiometry::new(&c, &spec).unwrap();
    let img = || Image::new(w, h, 0.0f32);
    let (mut t1, mut v1, mut t2, mut v2, mut counts) = (img(), img(), img(), img(), img());
    let s1 = st.process(&raw, fs as f64, &mut t1, &mut v1).unwrap();
    let s2 = st
        .process_with_counts(&raw, fs as f64, &mut t2, &mut v2, &mut counts)
        .unwrap();
    assert_eq!(t1, t2);
    assert_eq!(v1.as_slice().len(), v2.as_slice().len());
    assert!(
        v1.as_slice()
            .iter()
            .zip(v2.as_slice())
            .all(|(a, b)| a == b || (a.is_nan() && b.is_nan()))
    );
    assert_eq!(s1.rebuilt_pixels, s2.rebuilt_pixels);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let got = counts.get(x, y);
            if bad.iter().any(|&(bx, by, _)| (bx, by) == (x, y)) {
                let nb = counts.get(x, y + 1);
                assert!(got.is_finite() && (got - nb).abs() < 0.02 * nb.abs() + 5.0);
            } else {
                assert_eq!(got, c.gain[i] * raw.get(x, y) as f32 + c.offset[i]);
            }
        }
    }
    // Wrong size is an error, not a panic.
    let mut small = Image::new(w - 1, h, 0.0f32);
    assert!(
        st.process_with_counts(&raw, fs as f64, &mut t2, &mut v2, &mut small)
            .is_err()
    );
}

/// The decimated low-pass (the default for σ ≥ 12) gives the variation of the
/// full-resolution one within 0.6 % (of ΔT/L; measured 0.47 %, at the border, on a
/// frame with ±40 % pixel-to-pixel non-uniformity), bad pixels and an out-of-domain
/// pixel included, and the same statistics.
#[test]
fn decimated_lowpass_matches_full_resolution() {
    let (w, h, fs) = (203, 157, 4.0f32);
    let bad = [
        (10, 10, BadPixel::Dead),
        (100, 80, BadPixel::Stuck),
        (0, 0, BadPixel::Dead),
    ];
    let mut c = calib(w, h, &bad);
    c.offset[40 * w + 150] = -1.0e5;
    let raw = raw_for(&calib(w, h, &[]), &truth(w, h, fs, 6.0));
    let spec = ProcessingSpec {
        lowpass_sigma_px: 24.0,
        ..ProcessingSpec::default()
    };
    let mut dec = Radiometry::new(&c, &spec).unwrap();
    let mut full = Radiometry::new_full_resolution(&c, &spec).unwrap();
    assert_eq!((dec.lowpass_factor(), full.lowpass_factor()), (4, 1));
    let (mut td, mut vd) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
    let (mut tf, mut vf) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
    let sd = dec.process(&raw, fs as f64, &mut td, &mut vd).unwrap();
    let sf = full.process(&raw, fs as f64, &mut tf, &mut vf).unwrap();
    let same = |a: &f32, b: &f32| a.to_bits() == b.to_bits();
    assert!(
        td.as_slice()
            .iter()
            .zip(tf.as_slice())
            .all(|(a, b)| same(a, b))
    );
    let mut worst = 0.0f32;
    let mut at = 0;
    for (i, (a, b)) in vd.as_slice().iter().zip(vf.as_slice()).enumerate() {
        assert!(a.is_nan() == b.is_nan(), "NaN in one only");
        if a.is_finite() && (a - b).abs() > worst {
            worst = (a - b).abs();
            at = i;
        }
    }
    eprintln!("worst at ({}, {})", at % w, at / w);
    assert!(at < w * h);
    eprintln!("decimated vs full-resolution variation: max |Δ| {worst:.5}");
    assert!(worst < 6e-3, "{worst}");
    assert_eq!(sd.flagged_pixels, sf.flagged_pixels);
    assert_eq!(sd.nonfinite_temperature, 1);
    assert_eq!(
        (sd.rebuilt_pixels, sd.unrepaired_pixels),
        (sf.rebuilt_pixels, sf.unrepaired_pixels)
    );
    assert!((sd.mean_delta_t_k - sf.mean_delta_t_k).abs() < 1e-4);
}
/// Both low-pass paths against the exact 3σ-truncated Gaussian of ΔT: the variation
/// within 0.4 % (full resolution, measured 0.32 %) and 0.7 % (decimated, measured
/// 0.54 %, at the border) on the same strongly non-uniform frame.
#[test]
fn variation_matches_exact_lowpass() {
    use crate::kernels::gaussian_reference::{gaussian_kernel, gaussian_reference};
    let (w, h, fs) = (203, 157, 4.0f32);
    let c = calib(w, h, &[]);
    let raw = raw_for(&c, &truth(w, h, fs, 6.0));
    let spec = ProcessingSpec {
        lowpass_sigma_px: 24.0,
        ..ProcessingSpec::default()
    };
    let mut dec = Radiometry::new(&c, &spec).unwrap();
    let mut full = Radiometry::new_full_resolution(&c, &spec).unwrap();
    let (mut t, mut vd, mut vf) = (
        Image::new(w, h, 0.0),
        Image::new(w, h, 0.0),
        Image::new(w, h, 0.0),
    );
    dec.process(&raw, fs as f64, &mut t, &mut vd).unwrap();
    full.process(&raw, fs as f64, &mut t, &mut vf).unwrap();
    let mut d = t.clone();
    d.as_mut_slice().iter_mut().for_each(|v| *v -= fs);
    let (mut l, mut tmp) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
    gaussian_reference(&d, &mut l, &mut tmp, &gaussian_kernel(24.0)).unwrap();
    let mut we = [(0.0f32, 0usize); 2];
    for i in 0..w * h {
        let ve = d.as_slice()[i] / l.as_slice()[i] - 1.0;
        for (k, v) in [vd.as_slice()[i], vf.as_slice()[i]].iter().enumerate() {
            if (v - ve).abs() > we[k].0 {
                we[k] = ((v - ve).abs(), i);
            }
        }
    }
    eprintln!("vs exact: decimated {} full {}", we[0].0, we[1].0);
    assert!(we[0].0 < 7e-3 && we[1].0 < 4e-3, "{we:?}");
}
