//! The infrared sensor: Planck-curve response, per-pixel gain/offset non-uniformity,
//! vignetting, dead/stuck/flickering pixels, temporal noise at a NETD, 14-bit clip.
//!
//! `raw = gain_p · vignetting_p · S(T) + offset_p + noise`, with
//! `S(T) = R / (exp(B / T) − F) + O` (T in kelvin) and the noise's standard deviation
//! `NETD · dS/dT` at the pixel's apparent temperature.

use irfront_core::Image;
use irfront_core::radiometry::{BadPixel, PlanckCurve};

use super::rng::{self, Stream};
use super::rows::for_rows;

/// Largest raw count (14-bit).
pub const MAX_COUNT: f64 = 16383.0;

/// The array-average response: 14 bits span about −40 … +60 °C.
pub const CURVE: PlanckCurve = PlanckCurve {
    r: 1.3e6,
    b: 1430.0,
    f: 1.0,
    o: -2350.0,
};

/// The simulator's fraction of each bad-pixel kind (dead, stuck, flickering): 0.04 %
/// each, 0.12 % in all. [`Sensor::with_bad_fraction`] sets another density.
pub const BAD_FRACTION: f64 = 0.0004;
/// Probability that a flickering pixel jumps in a given frame.
const FLICKER_PROB: f64 = 0.3;

/// Counts slope dS/dT of the array-average curve at `t_k`.
#[inline]
pub fn slope(t_k: f64) -> f64 {
    let e = (CURVE.b / t_k).exp();
    CURVE.r * CURVE.b / (t_k * t_k) * e / ((e - CURVE.f) * (e - CURVE.f))
}

/// A sensor with its fixed-pattern properties drawn from a seed.
#[derive(Debug, Clone)]
pub struct Sensor {
    width: usize,
    height: usize,
    seed: u64,
    gain: Vec<f32>,
    offset: Vec<f32>,
    bad: Vec<BadPixel>,
    /// Constant values of dead and stuck pixels.
    fixed: Vec<u16>,
    netd_k: f64,
}

impl Sensor {
    /// A `width × height` sensor; fixed-pattern effects are a function of `seed`, with
    /// [`BAD_FRACTION`] of each bad-pixel kind.
    pub fn new(width: usize, height: usize, seed: u64, netd_k: f64) -> Self {
        Self::with_bad_fraction(width, height, seed, netd_k, BAD_FRACTION)
    }

    /// As [`Self::new`] with `bad_fraction` of each of dead, stuck and flickering pixels
    /// (each pixel draws its kind independently, so the counts are binomial around
    /// `bad_fraction · width · height`). Clamped to `0 ..= 1/3`. The pixels bad at a
    /// lower density stay bad at a higher one.
    pub fn with_bad_fraction(
        width: usize,
        height: usize,
        seed: u64,
        netd_k: f64,
        bad_fraction: f64,
    ) -> Self {
        let f = if bad_fraction.is_finite() {
            bad_fraction.clamp(0.0, 1.0 / 3.0)
        } else {
            0.0
        };
        let n = width * height;
        let mut gain = vec![1f32; n];
        let mut offset = vec![0f32; n];
        let mut bad = vec![BadPixel::Good; n];
        let mut fixed = vec![0u16; n];
        let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
        let r2max = cx * cx + cy * cy;
        for i in 0..n {
            let (u, v) = ((i % width) as f64, (i / width) as f64);
            // cos⁴-like fall-off, 4 % at the corners.
            let r2 = ((u - cx).powi(2) + (v - cy).powi(2)) / r2max;
            let vig = 1.0 - 0.04 * r2;
            let g =
                1.0 + (0.03 * rng::normal(seed, Stream::Sensor, i as u64, 1)).clamp(-0.09, 0.09);
            gain[i] = (g * vig) as f32;
            offset[i] = (120.0 * rng::normal(seed, Stream::Sensor, i as u64, 2)) as f32;
            let kind = rng::unit(rng::hash(seed, Stream::Sensor, i as u64, 3));
            let h = rng::hash(seed, Stream::Sensor, i as u64, 4);
            if kind < f {
                bad[i] = BadPixel::Dead;
                fixed[i] = 10 + (h % 40) as u16;
            } else if kind < 2.0 * f {
                bad[i] = BadPixel::Stuck;
                fixed[i] = 6000 + (h % 4000) as u16;
            } else if kind < 3.0 * f {
                bad[i] = BadPixel::Flickering;
            }
        }
        Self {
            width,
            height,
            seed,
            gain,
            offset,
            bad,
            fixed,
            netd_k,
        }
    }

    /// The injected bad-pixel map (row-major).
    pub fn bad(&self) -> &[BadPixel] {
        &self.bad
    }

    /// Per-pixel effective gain (non-uniformity × vignetting).
    pub fn gain(&self) -> &[f32] {
        &self.gain
    }

    /// Per-pixel offset, counts.
    pub fn offset(&self) -> &[f32] {
        &self.offset
    }

    /// NETD, K.
    pub fn netd_k(&self) -> f64 {
        self.netd_k
    }

    /// Turns ideal array-average counts (one per pixel) into raw counts in `dst`;
    /// temporal noise is keyed by `(stream, key)` so each frame's noise is its own.
    pub fn expose(
        &self,
        ideal: &[f32],
        stream: Stream,
        key: u64,
        dst: &mut Image<u16>,
        parallel: bool,
    ) {
        let w = self.width;
        debug_assert_eq!(dst.size(), (self.width, self.height));
        for_rows(dst.as_mut_slice(), w, parallel, |v, row| {
            for (u, out) in row.iter_mut().enumerate() {
                let i = v * w + u;
                let s = ideal[i] as f64;
                let val = match self.bad[i] {
                    BadPixel::Dead | BadPixel::Stuck => self.fixed[i] as f64,
                    b => {
                        let t = CURVE.temperature_k(s);
                        let sigma = if t.is_finite() {
                            self.netd_k * slope(t)
                        } else {
                            1.0
                        };
                        let n = rng::normal(self.seed, stream, key, i as u64);
                        let mut raw = self.gain[i] as f64 * (s + sigma * n) + self.offset[i] as f64;
                        if b == BadPixel::Flickering {
                            let h = rng::hash(
                                self.seed,
                                Stream::Flicker,
                                key ^ (stream as u64) << 56,
                                i as u64,
                            );
                            if rng::unit(h) < FLICKER_PROB {
                                let m = 500.0 + 1500.0 * rng::unit(h.rotate_left(17));
                                raw += if h & 1 == 0 { m } else { -m };
                            }
                        }
                        raw
                    }
                };
                *out = val.round().clamp(0.0, MAX_COUNT) as u16;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_and_netd() {
        assert!(CURVE.counts(233.15) > 300.0 && CURVE.counts(233.15) < 1200.0);
        assert!(CURVE.counts(333.15) > 14500.0 && CURVE.counts(333.15) < MAX_COUNT);
        let s = Sensor::new(64, 64, 5, 0.025);
        let t = 293.15;
        let ideal = vec![CURVE.counts(t) as f32; 64 * 64];
        let mut a = Image::new(64, 64, 0u16);
        let mut b = Image::new(64, 64, 0u16);
        s.expose(&ideal, Stream::FrameNoise, 0, &mut a, true);
        s.expose(&ideal, Stream::FrameNoise, 1, &mut b, false);
        // Temporal difference of good pixels ≈ √2 · NETD · slope · gain.
        let mut acc = 0.0;
        let mut n = 0.0;
        for i in 0..64 * 64 {
            if s.bad()[i] == BadPixel::Good {
                let d = a.as_slice()[i] as f64 - b.as_slice()[i] as f64;
                acc += d * d / (s.gain()[i] as f64).powi(2);
                n += 1.0;
            }
        }
        let netd = (acc / n / 2.0).sqrt() / slope(t);
        assert!((netd - 0.025).abs() < 0.004, "{netd}");
    }

    #[test]
    fn bad_fraction_knob() {
        let count = |s: &Sensor, kind: BadPixel| s.bad().iter().filter(|&&b| b == kind).count();
        // The default density is the knob at BAD_FRACTION: the same sensor.
        let a = Sensor::new(200, 150, 9, 0.025);
        let b = Sensor::with_bad_fraction(200, 150, 9, 0.025, BAD_FRACTION);
        assert_eq!(a.bad(), b.bad());
        assert_eq!(a.offset(), b.offset());
        // 0.3 % of 30 000 pixels: 90 of each kind expected (binomial σ ≈ 9.5).
        let d = Sensor::with_bad_fraction(200, 150, 9, 0.025, 0.003);
        for kind in [BadPixel::Dead, BadPixel::Stuck, BadPixel::Flickering] {
            let k = count(&d, kind);
            assert!((60..=120).contains(&k), "{kind:?}: {k}");
        }
        // Denser keeps every pixel that was bad; zero density has none.
        assert!(
            (0..a.bad().len())
                .all(|i| a.bad()[i] == BadPixel::Good || d.bad()[i] != BadPixel::Good)
        );
        let none = Sensor::with_bad_fraction(200, 150, 9, 0.025, 0.0);
        assert!(none.bad().iter().all(|&b| b == BadPixel::Good));
    }
}
