//! Per-frame statistics of one front.

use super::kde::Kde;
use crate::CoreError;
use crate::records::FrontLine;

/// One frame's numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSummary {
    /// Front points used.
    pub n: usize,
    /// Abscissa of the PDF maximum, x/c (NaN without points).
    pub dominant_xc: f64,
    /// Mean x/c.
    pub mean_xc: f64,
    /// Median x/c.
    pub median_xc: f64,
}

/// Per-frame statistics with preallocated storage.
#[derive(Debug, Clone)]
pub struct FrameStats {
    kde: Kde,
    vals: Vec<f32>,
}

/// Median of `v` (reorders it); NaN if empty.
pub(crate) fn median_in_place(v: &mut [f32]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (left, m, _) = v.select_nth_unstable_by(n / 2, f32::total_cmp);
    let m = *m as f64;
    if n % 2 == 1 {
        m
    } else {
        let l = left.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
        0.5 * (l + m)
    }
}

impl FrameStats {
    /// For fronts of `rows` rows with x/c in `[lo, hi]`, KDE bandwidth in x/c.
    pub fn new(rows: usize, lo: f64, hi: f64, bandwidth_xc: f64) -> Result<Self, CoreError> {
        Ok(Self {
            kde: Kde::new(lo, hi, bandwidth_xc)?,
            vals: Vec::with_capacity(rows),
        })
    }

    /// For the rig's grid with the default bandwidth.
    pub fn for_rig(rig: &crate::Rig) -> Result<Self, CoreError> {
        let (lo, hi) = super::xc_range(rig);
        let rows = crate::grid::Grid::from(&rig.grid).height;
        Self::new(rows, lo, hi, super::DEFAULT_BANDWIDTH_XC)
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.kde.scratch_bytes() + self.vals.capacity() * 4
    }

    /// The KDE of the last frame (for plots).
    pub fn kde(&self) -> &Kde {
        &self.kde
    }

    /// Statistics of `front` (allocation-free while the front has at most `rows` rows).
    pub fn compute(&mut self, front: &FrontLine) -> FrameSummary {
        self.kde.clear();
        self.vals.clear();
        let mut sum = 0.0f64;
        for &v in front.xc.iter().filter(|v| v.is_finite()) {
            self.kde.add(v as f64);
            sum += v as f64;
            if self.vals.len() < self.vals.capacity() {
                self.vals.push(v);
            }
        }
        let n = self.vals.len();
        FrameSummary {
            n,
            dominant_xc: self.kde.mode(),
            mean_xc: if n > 0 { sum / n as f64 } else { f64::NAN },
            median_xc: median_in_place(&mut self.vals),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_front() {
        let mut f = FrontLine::new(5);
        f.xc.copy_from_slice(&[0.3, 0.3, f32::NAN, 0.3, 0.3]);
        let mut s = FrameStats::new(5, 0.0, 1.0, 0.005).expect("test");
        let r = s.compute(&f);
        assert_eq!(r.n, 4);
        assert!((r.dominant_xc - 0.3).abs() < 1e-4);
        assert!((r.mean_xc - 0.3).abs() < 1e-6 && (r.median_xc - 0.3).abs() < 1e-6);
        let mut v = [4.0f32, 1.0, 3.0, 2.0];
        assert_eq!(median_in_place(&mut v), 2.5);
    }
}
