//! A synthetic sensor with the simulator's model, for tests and benches:
//! `S = g·v·R / (exp(B/T) − F) + O + o`, per-pixel gain `g` (σ 2 %) and offset `o`
//! (σ 30 counts) non-uniformity, cos⁴-like vignetting `v` (−6 % in the corners),
//! temporal noise at a given NETD, 14-bit clip, and a fraction of dead (constant low),
//! stuck (constant mid) and flickering (random jumps) pixels at fixed positions.

use irfront_core::Image;
use irfront_core::radiometry::{BadPixel, PlanckCurve};

use crate::radiometric::PlateStack;

/// The sensor constants: 14 bits span about −40 … +60 °C.
pub const SENSOR_CURVE: PlanckCurve = PlanckCurve {
    r: 1.46e6,
    b: 1500.0,
    f: 1.0,
    o: -1336.0,
};

/// xorshift64* with Box–Muller normals.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// Seeded (any seed).
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A synthetic sensor.
#[derive(Debug, Clone)]
pub struct SyntheticSensor {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// The array curve.
    pub curve: PlanckCurve,
    /// Per-pixel gain × vignetting.
    pub gain: Vec<f64>,
    /// Per-pixel offset, counts.
    pub offset: Vec<f64>,
    /// Injected bad pixels (the truth map).
    pub bad: Vec<BadPixel>,
    /// Noise-equivalent temperature difference, kelvin.
    pub netd_k: f64,
    rng: Rng,
}

impl SyntheticSensor {
    /// A sensor with `bad_fraction` of each of dead, stuck and flickering pixels.
    pub fn new(width: usize, height: usize, seed: u64, bad_fraction: f64, netd_k: f64) -> Self {
        let mut rng = Rng::new(seed);
        let n = width * height;
        let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
        let rmax2 = cx * cx + cy * cy;
        let gain = (0..n)
            .map(|i| {
                let (x, y) = ((i % width) as f64 + 0.5 - cx, (i / width) as f64 + 0.5 - cy);
                let vignette = 1.0 - 0.06 * (x * x + y * y) / rmax2;
                (1.0 + 0.02 * rng.normal()) * vignette
            })
            .collect();
        let offset = (0..n).map(|_| 30.0 * rng.normal()).collect();
        let mut bad = vec![BadPixel::Good; n];
        for kind in [BadPixel::Dead, BadPixel::Stuck, BadPixel::Flickering] {
            let k = (bad_fraction * n as f64).round() as usize;
            let mut placed = 0;
            while placed < k {
                let i = (rng.uniform() * n as f64) as usize % n;
                if bad[i] == BadPixel::Good {
                    bad[i] = kind;
                    placed += 1;
                }
            }
        }
        Self {
            width,
            height,
            curve: SENSOR_CURVE,
            gain,
            offset,
            bad,
            netd_k,
            rng,
        }
    }

    /// One raw frame of the scene `t_k(x, y)` (kelvin).
    pub fn frame(&mut self, t_k: impl Fn(usize, usize) -> f64) -> Image<u16> {
        let (w, h) = (self.width, self.height);
        let c = self.curve;
        let mut im = Image::new(w, h, 0u16);
        for (i, px) in im.as_mut_slice().iter_mut().enumerate() {
            let t = t_k(i % w, i / w);
            let phi = c.counts(t) - c.o;
            let dsdt = (c.counts(t + 0.01) - c.counts(t - 0.01)) / 0.02;
            let g = self.gain[i];
            let mut s = g * phi + c.o + self.offset[i] + g * dsdt * self.netd_k * self.rng.normal();
            match self.bad[i] {
                BadPixel::Dead => s = 40.0 + (i % 17) as f64,
                BadPixel::Stuck => s = 8000.0 + (i % 301) as f64,
                BadPixel::Flickering if self.rng.uniform() < 0.5 => {
                    s += 300.0 + 700.0 * self.rng.uniform();
                }
                _ => {}
            }
            *px = s.round().clamp(0.0, 16383.0) as u16;
        }
        im
    }

    /// `frames` frames of a uniform plate at `temp_c`.
    pub fn plate(&mut self, temp_c: f64, frames: usize) -> PlateStack {
        PlateStack {
            temp_c,
            frames: (0..frames)
                .map(|_| self.frame(|_, _| temp_c + 273.15))
                .collect(),
        }
    }
}
