//! Per-burst statistics: the aggregate PDF of all front points of all frames, the SEM of
//! the per-frame dominants and the combined uncertainty.
//!
//! `uncertainty_xc = √(SEM² + (σ_map / chord)² + (pitch / chord)²)` where SEM = s / √n over the per-frame
//! dominant locations (s with n − 1) and σ_map is the RMS over the used frames of the
//! pose stage's `mapping_sigma_mm`. With fewer than two used frames the SEM, and so
//! the uncertainty, is NaN (it cannot be estimated). The last term is the estimator's
//! resolution: fronts are located on grid rows of one pitch, and the SEM of a burst
//! whose front does not move can be far below that (measured on the simulator: SEM
//! 4e-5 x/c while the dominant's bias was 7e-4); a one-cell term keeps the stated
//! uncertainty honest. `BurstStats::new` leaves it 0; `for_rig` sets it from the grid.

use super::frame::{FrameSummary, median_in_place};
use super::kde::Kde;
use crate::CoreError;
use crate::pipeline::MAX_FRAMES_PER_BURST;
use crate::records::{BurstSummary, FrontLine};

/// Burst accumulator with storage for [`MAX_FRAMES_PER_BURST`] fronts.
#[derive(Debug, Clone)]
pub struct BurstStats {
    rows: usize,
    chord: f64,
    /// Estimator resolution term, x/c (0 unless set by `for_rig`).
    resolution_xc: f64,
    kde: Kde,
    /// `xc[f * rows + i]`, `x[f * rows + i]` of the used frames (NaN = none).
    xc: Vec<f32>,
    x: Vec<f32>,
    all: Vec<f32>,
    dominants: Vec<f64>,
    map_sq: f64,
    n_frames: usize,
    burst: i64,
    t_start: f64,
    t_end: f64,
}

impl BurstStats {
    /// For fronts of `rows` rows, x/c in `[lo, hi]`, KDE bandwidth in x/c, chord in mm.
    pub fn new(
        rows: usize,
        lo: f64,
        hi: f64,
        bandwidth_xc: f64,
        chord_mm: f64,
    ) -> Result<Self, CoreError> {
        let cap = rows * MAX_FRAMES_PER_BURST;
        Ok(Self {
            rows,
            chord: chord_mm,
            resolution_xc: 0.0,
            kde: Kde::new(lo, hi, bandwidth_xc)?,
            xc: vec![f32::NAN; cap],
            x: vec![f32::NAN; cap],
            all: Vec::with_capacity(cap),
            dominants: Vec::with_capacity(MAX_FRAMES_PER_BURST),
            map_sq: 0.0,
            n_frames: 0,
            burst: 0,
            t_start: f64::NAN,
            t_end: f64::NAN,
        })
    }

    /// For the rig's grid and chord with the default bandwidth.
    pub fn for_rig(rig: &crate::Rig) -> Result<Self, CoreError> {
        let (lo, hi) = super::xc_range(rig);
        let rows = crate::grid::Grid::from(&rig.grid).height;
        let mut s = Self::new(
            rows,
            lo,
            hi,
            super::DEFAULT_BANDWIDTH_XC,
            rig.model.chord_mm,
        )?;
        s.resolution_xc = rig.grid.pitch_mm / rig.model.chord_mm;
        Ok(s)
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.kde.scratch_bytes()
            + (self.xc.capacity() + self.x.capacity() + self.all.capacity()) * 4
            + self.dominants.capacity() * 8
    }

    /// Starts a new burst.
    pub fn reset(&mut self, burst: i64) {
        self.burst = burst;
        self.dominants.clear();
        self.map_sq = 0.0;
        self.n_frames = 0;
        self.t_start = f64::NAN;
        self.t_end = f64::NAN;
    }

    /// Frames that produced a front so far.
    pub fn n_used(&self) -> usize {
        self.dominants.len()
    }

    /// Adds one frame. `front` with its per-frame statistics (`None` for a frame without
    /// pose or front); `mapping_sigma_mm` from the frame's `PoseEstimate`. Frames past
    /// [`MAX_FRAMES_PER_BURST`] count in `n_frames` only. Allocation-free.
    pub fn add_frame(
        &mut self,
        t_s: f64,
        front: Option<(&FrontLine, &FrameSummary)>,
        mapping_sigma_mm: f64,
    ) {
        if self.n_frames == 0 {
            self.t_start = t_s;
        }
        self.t_end = t_s;
        self.n_frames += 1;
        let Some((front, fs)) = front else { return };
        let f = self.dominants.len();
        if fs.n == 0
            || !fs.dominant_xc.is_finite()
            || f >= MAX_FRAMES_PER_BURST
            || front.xc.len() != self.rows
        {
            return;
        }
        let r = self.rows;
        self.xc[f * r..(f + 1) * r].copy_from_slice(&front.xc);
        self.x[f * r..(f + 1) * r].copy_from_slice(&front.x_mm);
        self.dominants.push(fs.dominant_xc);
        let m = if mapping_sigma_mm.is_finite() {
            mapping_sigma_mm
        } else {
            0.0
        };
        self.map_sq += m * m;
    }

    /// Per row, the median front x over the used frames (for the human-readable image).
    pub fn median_front(&self, out: &mut FrontLine) {
        let r = self.rows;
        let nf = self.dominants.len();
        let mut win = [0.0f32; MAX_FRAMES_PER_BURST];
        for i in 0..r.min(out.x_mm.len()) {
            let mut n = 0;
            for f in 0..nf {
                let v = self.x[f * r + i];
                if v.is_finite() {
                    win[n] = v;
                    n += 1;
                }
            }
            out.x_mm[i] = median_in_place(&mut win[..n]) as f32;
            let mut n = 0;
            for f in 0..nf {
                let v = self.xc[f * r + i];
                if v.is_finite() {
                    win[n] = v;
                    n += 1;
                }
            }
            out.xc[i] = median_in_place(&mut win[..n]) as f32;
        }
    }

    /// Computes the burst's numbers into `out` (its `frame_dominants_xc` is refilled
    /// within its capacity).
    pub fn finish(&mut self, out: &mut BurstSummary) {
        let nf = self.dominants.len();
        self.kde.clear();
        self.all.clear();
        let mut sum = 0.0;
        for &v in self.xc[..nf * self.rows].iter().filter(|v| v.is_finite()) {
            self.kde.add(v as f64);
            self.all.push(v);
            sum += v as f64;
        }
        let np = self.all.len();
        out.burst = self.burst;
        out.n_frames = self.n_frames;
        out.n_used = nf;
        out.dominant_xc = self.kde.mode();
        out.mean_xc = if np > 0 { sum / np as f64 } else { f64::NAN };
        out.median_xc = median_in_place(&mut self.all);
        out.sem_xc = sem(&self.dominants);
        let map = if nf > 0 {
            (self.map_sq / nf as f64).sqrt() / self.chord
        } else {
            f64::NAN
        };
        let res = self.resolution_xc;
        out.uncertainty_xc = (out.sem_xc * out.sem_xc + map * map + res * res).sqrt();
        out.t_start_s = self.t_start;
        out.t_end_s = self.t_end;
        out.frame_dominants_xc.clear();
        out.frame_dominants_xc.extend_from_slice(&self.dominants);
    }

    /// The aggregate KDE of the last [`Self::finish`] (for plots).
    pub fn kde(&self) -> &Kde {
        &self.kde
    }
}

/// Standard error of the mean, `s / √n` with the n − 1 standard deviation; NaN for n < 2.
pub fn sem(v: &[f64]) -> f64 {
    let n = v.len();
    if n < 2 {
        return f64::NAN;
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    (var / n as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> BurstSummary {
        BurstSummary::empty(MAX_FRAMES_PER_BURST)
    }

    #[test]
    fn sem_and_uncertainty_formula() {
        let rows = 50;
        let mut b = BurstStats::new(rows, 0.0, 1.0, 0.005, 1000.0).expect("test");
        b.reset(7);
        let dom = [0.30, 0.31, 0.29, 0.305, 0.295];
        let mut fs = super::super::FrameStats::new(rows, 0.0, 1.0, 0.005).expect("test");
        for (k, &d) in dom.iter().enumerate() {
            let mut f = FrontLine::new(rows);
            f.xc.fill(d as f32);
            f.x_mm.fill((d * 1000.0) as f32);
            let s = fs.compute(&f);
            assert!((s.dominant_xc - d).abs() < 1e-4);
            b.add_frame(k as f64 * 0.1, Some((&f, &s)), 2.0);
        }
        b.add_frame(0.5, None, f64::NAN);
        let mut out = summary();
        b.finish(&mut out);
        let mean = dom.iter().sum::<f64>() / 5.0;
        let s = (dom.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / 4.0).sqrt();
        let sem_expect = s / 5f64.sqrt();
        assert!(
            (out.sem_xc - sem_expect).abs() < 1e-4,
            "{} {}",
            out.sem_xc,
            sem_expect
        );
        let unc = (out.sem_xc.powi(2) + (2.0f64 / 1000.0).powi(2)).sqrt();
        assert!((out.uncertainty_xc - unc).abs() < 1e-12);
        assert_eq!((out.n_frames, out.n_used, out.burst), (6, 5, 7));
        assert!((out.mean_xc - mean).abs() < 1e-6);
        assert!((out.t_end_s - 0.5).abs() < 1e-12);
        assert_eq!(out.frame_dominants_xc.len(), 5);
        let mut mf = FrontLine::new(rows);
        b.median_front(&mut mf);
        assert!((mf.xc[3] - 0.30).abs() < 1e-6);
    }

    #[test]
    fn single_frame_has_no_sem() {
        assert!(sem(&[0.3]).is_nan());
        assert!((sem(&[1.0, 3.0]) - 1.0).abs() < 1e-12);
    }
}
