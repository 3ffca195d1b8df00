//! A Gaussian kernel density on a fixed x/c grid (see the module docs of `stats`).

use crate::CoreError;

/// Kernel truncation, bandwidths.
const TRUNCATE: f64 = 4.0;

/// Bins per bandwidth.
const BINS_PER_BANDWIDTH: f64 = 10.0;

/// A preallocated kernel density estimator over a fixed range.
#[derive(Debug, Clone)]
pub struct Kde {
    x0: f64,
    step: f64,
    bandwidth: f64,
    hist: Vec<f64>,
    pdf: Vec<f64>,
    kernel: Vec<f64>,
    n: f64,
}

impl Kde {
    /// Covers `[lo, hi]` (padded by the kernel's reach) with bandwidth `bandwidth`.
    pub fn new(lo: f64, hi: f64, bandwidth: f64) -> Result<Self, CoreError> {
        if !(bandwidth.is_finite() && bandwidth > 0.0) {
            return Err(CoreError::InvalidParameter {
                name: "bandwidth_xc",
                value: bandwidth,
                reason: "must be positive",
            });
        }
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(CoreError::InvalidParameter {
                name: "xc range",
                value: hi - lo,
                reason: "must be a finite, non-empty range",
            });
        }
        let step = bandwidth / BINS_PER_BANDWIDTH;
        let r = (TRUNCATE * BINS_PER_BANDWIDTH).ceil() as usize;
        let x0 = lo - (r + 2) as f64 * step;
        let n = ((hi - lo) / step).ceil() as usize + 2 * r + 5;
        if n > 1_000_000 {
            return Err(CoreError::InvalidParameter {
                name: "xc range / bandwidth",
                value: n as f64,
                reason: "needs more than 1e6 bins",
            });
        }
        let kernel: Vec<f64> = (0..=2 * r)
            .map(|k| {
                let d = (k as f64 - r as f64) / BINS_PER_BANDWIDTH;
                (-0.5 * d * d).exp()
            })
            .collect();
        Ok(Self {
            x0,
            step,
            bandwidth,
            hist: vec![0.0; n],
            pdf: vec![0.0; n],
            kernel,
            n: 0.0,
        })
    }

    /// The bandwidth, x/c.
    pub fn bandwidth(&self) -> f64 {
        self.bandwidth
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        (self.hist.capacity() + self.pdf.capacity() + self.kernel.capacity()) * 8
    }

    /// Forgets all points.
    pub fn clear(&mut self) {
        self.hist.fill(0.0);
        self.n = 0.0;
    }

    /// Adds one point (non-finite or out-of-range points are ignored).
    #[inline]
    pub fn add(&mut self, xc: f64) {
        let p = (xc - self.x0) / self.step;
        if !(p >= 0.0 && p < (self.hist.len() - 1) as f64) {
            return;
        }
        let i = p as usize;
        let f = p - i as f64;
        self.hist[i] += 1.0 - f;
        self.hist[i + 1] += f;
        self.n += 1.0;
    }

    /// Points added.
    pub fn count(&self) -> usize {
        self.n as usize
    }

    /// Computes the PDF and returns the abscissa of its maximum (NaN without points).
    pub fn mode(&mut self) -> f64 {
        if self.n == 0.0 {
            self.pdf.fill(0.0);
            return f64::NAN;
        }
        let r = self.kernel.len() / 2;
        let n = self.hist.len();
        let norm = 1.0 / (self.n * self.bandwidth * (2.0 * std::f64::consts::PI).sqrt());
        self.pdf.fill(0.0);
        // Scatter only the occupied bins: the front's points span a few % of the range.
        for i in 0..n {
            let hv = self.hist[i];
            if hv == 0.0 {
                continue;
            }
            let lo = i.saturating_sub(r);
            let hi = (i + r).min(n - 1);
            for k in lo..=hi {
                self.pdf[k] += hv * self.kernel[k + r - i] * norm;
            }
        }
        let (mut best, mut bk) = (f64::NEG_INFINITY, 0usize);
        for (k, &v) in self.pdf.iter().enumerate() {
            if v > best {
                best = v;
                bk = k;
            }
        }
        let mut x = bk as f64;
        if bk > 0 && bk + 1 < n {
            let (a, b, c) = (self.pdf[bk - 1], self.pdf[bk], self.pdf[bk + 1]);
            let den = a - 2.0 * b + c;
            if den < 0.0 {
                x += (0.5 * (a - c) / den).clamp(-0.5, 0.5);
            }
        }
        self.x0 + x * self.step
    }

    /// The PDF of the last [`Self::mode`] call, with the abscissa of each bin:
    /// `(x/c of bin 0, bin step, values)`, integrating to 1.
    pub fn pdf(&self) -> (f64, f64, &[f64]) {
        (self.x0, self.step, &self.pdf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_of_a_skewed_sample() {
        let mut k = Kde::new(0.0, 1.0, 0.005).expect("test");
        // A peak at 0.35 plus a long forward tail (as a wedge would add).
        for i in 0..400 {
            k.add(0.35 + 0.002 * ((i % 7) as f64 - 3.0));
        }
        for i in 0..150 {
            k.add(0.20 + 0.001 * i as f64);
        }
        let m = k.mode();
        assert!((m - 0.35).abs() < 5e-4, "{m}");
        let (_, step, pdf) = k.pdf();
        let area: f64 = pdf.iter().sum::<f64>() * step;
        assert!((area - 1.0).abs() < 1e-4, "{area}");
    }

    #[test]
    fn empty_is_nan() {
        let mut k = Kde::new(0.0, 1.0, 0.005).expect("test");
        assert!(k.mode().is_nan());
    }
}
