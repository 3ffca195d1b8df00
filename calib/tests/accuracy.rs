//! End-to-end radiometric accuracy on the simulator's sensor
//! (`irfront_sim::sensor::Sensor`: Planck response, gain/offset non-uniformity,
//! vignetting, dead/stuck/flickering pixels, temporal noise at a NETD, 14-bit clip):
//! fit from plates, then apply with the core stage.
#![allow(clippy::unwrap_used)]

use irfront_calib::radiometric::{PlateStack, fit};
use irfront_core::Image;
use irfront_core::kernels::GaussianBlur;
use irfront_core::radiometry::{BadPixel, Radiometry};
use irfront_core::rig::ProcessingSpec;
use irfront_sim::rng::Stream;
use irfront_sim::sensor::{CURVE, Sensor};

const W: usize = 160;
const H: usize = 128;

/// The simulator's sensor seen through scenes given as a temperature per pixel; every
/// frame draws its own temporal noise (a frame counter keys the noise stream).
struct SimSensor {
    sensor: Sensor,
    width: usize,
    height: usize,
    frames: u64,
}

impl SimSensor {
    fn new(width: usize, height: usize, seed: u64, bad_fraction: f64, netd_k: f64) -> Self {
        Self {
            sensor: Sensor::with_bad_fraction(width, height, seed, netd_k, bad_fraction),
            width,
            height,
            frames: 0,
        }
    }

    /// The injected bad-pixel map (the truth).
    fn bad(&self) -> &[BadPixel] {
        self.sensor.bad()
    }

    fn expose(&mut self, stream: Stream, t_k: impl Fn(usize, usize) -> f64) -> Image<u16> {
        let (w, h) = (self.width, self.height);
        let ideal: Vec<f32> = (0..w * h)
            .map(|i| CURVE.counts(t_k(i % w, i / w)) as f32)
            .collect();
        let mut im = Image::new(w, h, 0u16);
        self.sensor
            .expose(&ideal, stream, self.frames, &mut im, true);
        self.frames += 1;
        im
    }

    /// One raw frame of the scene `t_k(x, y)` (kelvin).
    fn frame(&mut self, t_k: impl Fn(usize, usize) -> f64) -> Image<u16> {
        self.expose(Stream::FrameNoise, t_k)
    }

    /// `frames` frames of a uniform plate at `temp_c`.
    fn plate(&mut self, temp_c: f64, frames: usize) -> PlateStack {
        PlateStack {
            temp_c,
            frames: (0..frames)
                .map(|_| self.expose(Stream::PlateNoise, |_, _| temp_c + 273.15))
                .collect(),
        }
    }
}

fn sensor() -> SimSensor {
    // 0.3 % of each bad kind (≈ 60 per kind) so the detection rate is measurable.
    SimSensor::new(W, H, 42, 0.003, 0.025)
}

fn calibrated(s: &mut SimSensor) -> irfront_core::radiometry::RadiometricCalibration {
    let plates: Vec<_> = [-20.0, 10.0, 40.0].iter().map(|&t| s.plate(t, 8)).collect();
    fit(&plates).unwrap()
}

/// ≥ 99 % of the injected dead/stuck/flickering pixels found, < 0.1 % false alarms.
#[test]
fn bad_pixels_found() {
    let mut s = sensor();
    let c = calibrated(&mut s);
    let injected = s.bad().iter().filter(|&&b| b != BadPixel::Good).count();
    let found = (0..W * H)
        .filter(|&i| s.bad()[i] != BadPixel::Good && c.bad[i] != BadPixel::Good)
        .count();
    let false_alarms = (0..W * H)
        .filter(|&i| s.bad()[i] == BadPixel::Good && c.bad[i] != BadPixel::Good)
        .count();
    eprintln!("injected {injected}, found {found}, false alarms {false_alarms}");
    assert!(found as f64 >= 0.99 * injected as f64);
    assert!((false_alarms as f64) < 0.001 * (W * H) as f64);
    // Reasons: flickering pixels are called flickering; no-response ones dead or stuck.
    for i in 0..W * H {
        match s.bad()[i] {
            BadPixel::Flickering => assert_eq!(c.bad[i], BadPixel::Flickering),
            BadPixel::Dead => assert_eq!(c.bad[i], BadPixel::Dead),
            BadPixel::Stuck => assert_eq!(c.bad[i], BadPixel::Stuck),
            _ => {}
        }
    }
}

/// Recovered temperature within 0.05 K RMS of truth on good pixels over −20 … 40 °C
/// (NETD 25 mK: the frame noise alone is 25 mK RMS).
#[test]
fn temperature_rms_within_50_mk() {
    let mut s = sensor();
    let c = calibrated(&mut s);
    eprintln!(
        "curve {:?}, plate residuals {:?} K",
        c.curve, c.plate_residual_k
    );
    let spec = ProcessingSpec::default();
    let mut st = Radiometry::new(&c, &spec).unwrap();
    let (mut temp, mut var) = (Image::new(W, H, 0.0), Image::new(W, H, 0.0));
    let truth = |x: usize, _y: usize| 253.15 + 60.0 * x as f64 / (W - 1) as f64;
    let raw = s.frame(truth);
    st.process(&raw, 0.0, &mut temp, &mut var).unwrap();
    let (mut ss, mut n, mut worst_bad) = (0.0, 0usize, 0.0f64);
    for y in 0..H {
        for x in 0..W {
            let e = temp.get(x, y) as f64 + 273.15 - truth(x, y);
            if s.bad()[y * W + x] == BadPixel::Good {
                ss += e * e;
                n += 1;
            } else {
                worst_bad = worst_bad.max(e.abs());
            }
        }
    }
    let rms = (ss / n as f64).sqrt();
    eprintln!(
        "temperature RMS error {:.4} K on {n} good pixels; worst rebuilt {worst_bad:.3} K",
        rms
    );
    assert!(rms < 0.05, "rms {rms}");
    // Rebuilt pixels: neighbours' average of a 0.38 K/px ramp plus noise.
    assert!(worst_bad < 0.3, "worst rebuilt {worst_bad}");
}

/// The %-variation image matches the one computed from the true temperature with the
/// same low-pass. Tolerance: ΔT ≈ 5 K and NETD 25 mK give 0.5 % per-pixel noise; RMS
/// difference < 0.007 (0.7 %-points), and the mean difference (bias) < 5e-4.
#[test]
fn variation_matches_truth() {
    let mut s = sensor();
    let c = calibrated(&mut s);
    let spec = ProcessingSpec {
        lowpass_sigma_px: 12.0,
        ..ProcessingSpec::default()
    };
    let mut st = Radiometry::new(&c, &spec).unwrap();
    let fs_c = 5.0;
    let field = |x: usize, y: usize| {
        let slow = 1.0 + 0.4 * y as f64 / H as f64;
        let turbulent = if x as f64 > 0.45 * W as f64 + 0.1 * y as f64 {
            1.25
        } else {
            1.0
        };
        let streak = 1.0 + 0.04 * (x as f64 * 0.3 + y as f64 * 0.05).sin();
        4.0 * slow * turbulent * streak
    };
    let raw = s.frame(|x, y| 273.15 + fs_c + field(x, y));
    let (mut temp, mut var) = (Image::new(W, H, 0.0), Image::new(W, H, 0.0));
    let stats = st.process(&raw, fs_c, &mut temp, &mut var).unwrap();
    let mut d = Image::new(W, H, 0.0f32);
    for y in 0..H {
        for x in 0..W {
            d.set(x, y, field(x, y) as f32);
        }
    }
    let mut l = Image::new(W, H, 0.0);
    GaussianBlur::new(W, H, 12.0)
        .unwrap()
        .process(&d, &mut l)
        .unwrap();
    let (mut ss, mut sum, mut n) = (0.0f64, 0.0f64, 0usize);
    for i in 0..W * H {
        if s.bad()[i] != BadPixel::Good {
            continue;
        }
        let t = d.as_slice()[i] / l.as_slice()[i] - 1.0;
        let e = (var.as_slice()[i] - t) as f64;
        ss += e * e;
        sum += e;
        n += 1;
    }
    let (rms, bias) = ((ss / n as f64).sqrt(), sum / n as f64);
    eprintln!("variation RMS diff {rms:.5}, bias {bias:.6}, stats {stats:?}");
    assert_eq!(stats.flagged_pixels, 0);
    assert!(rms < 0.007, "rms {rms}");
    assert!(bias.abs() < 5e-4, "bias {bias}");
}

/// The cooled case (model colder than the freestream) works the same.
#[test]
fn cooled_model_variation() {
    let mut s = sensor();
    let c = calibrated(&mut s);
    let mut st = Radiometry::new(&c, &ProcessingSpec::default()).unwrap();
    let raw = s.frame(|x, _| 273.15 + 20.0 - if x > W / 2 { 5.0 } else { 4.0 });
    let (mut temp, mut var) = (Image::new(W, H, 0.0), Image::new(W, H, 0.0));
    let stats = st.process(&raw, 20.0, &mut temp, &mut var).unwrap();
    assert!(stats.mean_delta_t_k < -4.0 && stats.mean_delta_t_k > -5.0);
    // Turbulent (more cooled) side shows a positive variation, laminar side negative.
    let (a, b) = (var.get(W / 4, H / 2), var.get(3 * W / 4, H / 2));
    assert!(a < 0.0 && b > 0.0, "{a} {b}");
}

/// Fit time on a full 1024² sensor, 3 plates × 8 frames (run with `--ignored`; the
/// synthesis dominates the test's wall time, only the fit is timed).
#[test]
#[ignore]
fn fit_speed_1024() {
    let mut s = SimSensor::new(1024, 1024, 7, 0.001, 0.025);
    let plates: Vec<_> = [-20.0, 10.0, 40.0].iter().map(|&t| s.plate(t, 8)).collect();
    let t = std::time::Instant::now();
    let c = fit(&plates).unwrap();
    eprintln!(
        "fit 1024² × 24 frames: {:.1} ms, residuals {:?}",
        t.elapsed().as_secs_f64() * 1e3,
        c.plate_residual_k
    );
}
