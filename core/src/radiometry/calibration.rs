//! The radiometric calibration the runtime applies (fitted by `irfront-calib`).

/// Why a pixel is excluded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum BadPixel {
    /// A good pixel.
    #[default]
    Good = 0,
    /// No response to the plate temperature.
    Dead = 1,
    /// No response and constant in time.
    Stuck = 2,
    /// Temporal spread far above the array's.
    Flickering = 3,
    /// Gain far outside the array's family.
    OutOfFamily = 4,
}

impl BadPixel {
    /// From its `u8` code (unknown codes are treated as out-of-family).
    pub fn from_code(c: u8) -> Self {
        match c {
            0 => Self::Good,
            1 => Self::Dead,
            2 => Self::Stuck,
            3 => Self::Flickering,
            _ => Self::OutOfFamily,
        }
    }
}

/// Counts → temperature: `S = R / (exp(B / T) − F) + O`, T in kelvin, S in corrected counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanckCurve {
    /// R.
    pub r: f64,
    /// B, kelvin.
    pub b: f64,
    /// F.
    pub f: f64,
    /// O, counts.
    pub o: f64,
}

impl PlanckCurve {
    /// Counts for a temperature in kelvin.
    #[inline]
    pub fn counts(&self, t_k: f64) -> f64 {
        self.r / ((self.b / t_k).exp() - self.f) + self.o
    }

    /// Temperature in kelvin for counts (the inverse; NaN outside its domain).
    #[inline]
    pub fn temperature_k(&self, s: f64) -> f64 {
        self.b / (self.r / (s - self.o) + self.f).ln()
    }
}

/// Everything the runtime needs to turn raw counts into temperature.
#[derive(Debug, Clone, PartialEq)]
pub struct RadiometricCalibration {
    /// Sensor width.
    pub width: usize,
    /// Sensor height.
    pub height: usize,
    /// Per-pixel gain: `corrected = gain · raw + offset`.
    pub gain: Vec<f32>,
    /// Per-pixel offset, counts: `corrected = gain · raw + offset`.
    pub offset: Vec<f32>,
    /// Per-pixel bad-pixel reason.
    pub bad: Vec<BadPixel>,
    /// The array-average counts → temperature curve, applied to corrected counts.
    pub curve: PlanckCurve,
    /// Per-plate residual RMS of the curve fit, kelvin (reported, not applied).
    pub plate_residual_k: Vec<f64>,
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn planck_inverts() {
        let c = PlanckCurve {
            r: 4.0e5,
            b: 1430.0,
            f: 1.0,
            o: 1000.0,
        };
        for t in [250.0, 290.0, 330.0] {
            assert!((c.temperature_k(c.counts(t)) - t).abs() < 1e-9);
        }
    }
}
