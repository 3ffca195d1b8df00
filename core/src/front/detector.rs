//! [`FrontDetector`]: the whole §6 chain on one grid image.
//!
//! **Low-pass conversion.** The paper low-passes at "an approximately 2-mm cutoff
//! wavelength". A Gaussian of standard deviation σ has the amplitude response
//! `H(f) = exp(−2π²σ²f²)`; we put the cutoff where `H = ½`, i.e.
//! `σ = √(2 ln 2) / (2π) · λ_c ≈ 0.1874 λ_c`, then divide by the pitch: 2 mm at
//! 0.5 mm pitch gives σ = 0.75 grid px.
//!
//! **Median.** The median window is kept near 1–1.5 mm physically: 3×3 at pitch ≥
//! 0.375 mm, 5×5 below, so results do not depend on the pitch.
//!
//! **Passes per frame** (all row- or chunk-parallel, allocation-free): equalisation
//! writing mid-grey 0.5 at the holes ([`HistEq::process_fill`]: the median is not
//! NaN-aware; no separate fill pass) → median → validity erosion, which also flags the
//! rows holding holes → the one-pass low-pass ([`MaskedBlur::process_filled`]) reads
//! the median output and takes the holes from the grid image itself (no restore pass;
//! plain blur on rows far from holes) → fused Sobel + projection → selection. Two full
//! passes and two image round trips fewer than before; results equal up to f32
//! rounding in the low-pass.

use std::time::{Duration, Instant};

use crate::CoreError;
use crate::grid::Grid;
use crate::image::Image;
use crate::kernels::dispatch::{Detected, Isa};
use crate::kernels::{HistEq, median3_with, median5_with};
use crate::records::FrontLine;
use crate::rig::{Rig, ValidRig};

use super::coarse::{
    COARSE_SIGMA_MM, CONFIDENT_RATIO, FINE_ALONE_RATIO, MIN_ROWS_DECIDED, WINDOW_MM, confidence,
    decimate2, row_means, supported, window_peak,
};
use super::feature::{Directions, eroded_finite_mask, sobel_project};
use super::masked::MaskedBlur;
use super::select::{SelectConfig, SelectOutcome, Selector, span_median};

/// σ = this × cutoff wavelength (half-amplitude cutoff of a Gaussian).
pub const SIGMA_PER_CUTOFF_WAVELENGTH: f64 = 0.187_390_625;

/// Wedge half-angle used for the suppression when no crossflow angle is configured
/// (e.g. T–S with `angles_deg = [90]`), degrees.
pub const DEFAULT_WEDGE_HALF_ANGLE_DEG: f64 = 10.0;

/// Slack on the admissible front slope `1 / tan α` (a real front's segments run along
/// the characteristics, so the band must be a little wider than the wedge).
pub const SLOPE_SLACK: f64 = 1.25;

/// Wall time per step of one [`FrontDetector::detect`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrontTimings {
    /// Histogram equalisation.
    pub equalise: Duration,
    /// Median filter.
    pub median: Duration,
    /// Masked low-pass.
    pub lowpass: Duration,
    /// Sobel, validity erosion and projection.
    pub gradient: Duration,
    /// Candidates, selection and span median.
    pub select: Duration,
    /// The coarse pass and the per-row decision ([`super::coarse`]; not in the others).
    pub coarse: Duration,
}

/// What the detector did on one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrontStats {
    /// Time per step.
    pub timings: FrontTimings,
    /// Rows that have a front point.
    pub rows_with_front: usize,
    /// Rows of the grid.
    pub rows: usize,
    /// Rows with data whose front could not be told from noise (left undecided).
    pub undecided: usize,
    /// Rows decided at the coarse pass's precision (the fine point was not confident).
    pub coarse_rows: usize,
    /// Details of the selection.
    pub selection: SelectOutcome,
}

/// The coarse pass: the same chain on the 2 × 2-decimated grid (module [`super::coarse`]).
#[derive(Debug, Clone)]
struct Coarse {
    det: FrontDetector,
    img: Image<f32>,
    noise: Vec<f32>,
    /// Confident coarse points (coarse columns, NaN = none) before the support test.
    conf: Vec<f32>,
}

/// The front detector: every buffer sized once for the rig's grid.
#[derive(Debug, Clone)]
pub struct FrontDetector {
    grid: Grid,
    /// The model's chord line (x/c of a front point).
    model: crate::rig::ModelSpec,
    wide_median: bool,
    heq: HistEq,
    blur: MaskedBlur,
    dirs: Directions,
    select: Selector,
    /// The compiled copy of the median that runs ([`Isa::detect`] unless set).
    isa: Detected,
    /// The median's output, then the feature image (Sobel projection) of the frame.
    a: Image<f32>,
    /// The equalised image, then the low-passed one. Two planes serve the chain's four
    /// steps: each step's input is dead once it has run (docs/memory.md).
    b: Image<f32>,
    valid: Vec<u8>,
    valid_tmp: Vec<u8>,
    holes: Vec<bool>,
    erode_r: usize,
    coarse: Option<Box<Coarse>>,
    /// Frames whose coarse pass failed (its selection then counts as empty: the fine
    /// pass decides alone). Cumulative since the detector was built.
    coarse_failures: u64,
    noise: Vec<f32>,
    fused: Vec<f32>,
    fused_tmp: Vec<f32>,
    median_half: usize,
}

/// The wedge half-angle α from the configured angles: the smallest |θ| in (0°, 45°),
/// else [`DEFAULT_WEDGE_HALF_ANGLE_DEG`].
pub fn wedge_half_angle_deg(angles_deg: &[f64]) -> f64 {
    let mut alpha = f64::INFINITY;
    for a in angles_deg.iter().map(|a| a.abs()) {
        if a > 0.5 && a < 45.0 {
            alpha = alpha.min(a);
        }
    }
    if alpha.is_finite() {
        alpha
    } else {
        DEFAULT_WEDGE_HALF_ANGLE_DEG
    }
}

/// Erosion radius of the valid mask: the median's and the low-pass's reach.
fn erode_radius(wide_median: bool, sigma: f64) -> usize {
    (if wide_median { 2 } else { 1 }) + 1 + (2.0 * sigma).ceil() as usize
}

/// Minimum front low-pass σ in sensor pixels (see [`FrontDetector::sigma_for_footprint`]).
pub const SIGMA_PER_SENSOR_PIXEL: f64 = 0.6;

impl FrontDetector {
    /// Builds the detector for the rig's grid and `[detection]`/`[processing]` settings.
    pub fn new(rig: &ValidRig) -> Result<Self, CoreError> {
        let grid = Grid::from(&rig.grid);
        let sigma = SIGMA_PER_CUTOFF_WAVELENGTH * rig.processing.front_lowpass_mm / grid.pitch;
        Self::with_lowpass_sigma(rig, sigma)
    }

    /// The low-pass σ (grid pixels) that also suppresses sensor-pixel noise: at least
    /// [`SIGMA_PER_SENSOR_PIXEL`] sensor pixels, given the grid pixels per sensor pixel
    /// of a posed frame. The paper's 2 mm cutoff assumes a sensor pixel of ~0.9 mm on
    /// the model; with coarser pixels the resampled noise is correlated over several
    /// grid cells and a 2 mm low-pass leaves it in (simulator `weak-heating` at 512 px:
    /// rows locked onto turbulent-region noise).
    pub fn sigma_for_footprint(rig: &Rig, grid_px_per_sensor_px: f64) -> f64 {
        let grid = Grid::from(&rig.grid);
        let cutoff = SIGMA_PER_CUTOFF_WAVELENGTH * rig.processing.front_lowpass_mm / grid.pitch;
        cutoff.max(SIGMA_PER_SENSOR_PIXEL * grid_px_per_sensor_px)
    }

    /// Builds the detector with an explicit low-pass σ in grid pixels.
    pub fn with_lowpass_sigma(rig: &ValidRig, sigma: f64) -> Result<Self, CoreError> {
        let mut d = Self::single(rig, sigma)?;
        let g = d.grid;
        let (w2, h2) = (g.width / 2, g.height / 2);
        if w2 >= 16 && h2 >= 4 {
            // The decimated grid: cell (j, i) is the mean of fine cells 2j..2j+1,
            // 2i..2i+1, centred half a fine pitch in.
            let mut r = rig.rig().clone();
            let p2 = 2.0 * g.pitch;
            r.grid.pitch_mm = p2;
            r.grid.x_min_mm = g.x_min + 0.5 * g.pitch;
            r.grid.x_max_mm = r.grid.x_min_mm + (w2 - 1) as f64 * p2;
            r.grid.z_max_mm = g.z_max - 0.5 * g.pitch;
            r.grid.z_min_mm = r.grid.z_max_mm - (h2 - 1) as f64 * p2;
            // The decimated copy of a valid grid, not a rig file: not checked again
            // (its 4..8 rows would fail the rig's 8-row plausibility floor).
            let det = Self::single(&r, COARSE_SIGMA_MM / p2)?;
            d.coarse = Some(Box::new(Coarse {
                det,
                img: Image::new(w2, h2, f32::NAN),
                noise: vec![0.0; h2],
                conf: vec![f32::NAN; h2],
            }));
        }
        Ok(d)
    }

    /// Changes the low-pass σ (grid pixels) in place, with the same result as
    /// [`Self::with_lowpass_sigma`] for that σ: only the blur (its σ-sized scratch)
    /// and the erosion radius change; every grid-sized buffer and the coarse pass are
    /// kept. The old blur's scratch is released before the new one is allocated, so
    /// the change never holds two detectors (≈ 60 MiB at the rig's grid) at once.
    pub fn set_lowpass_sigma(&mut self, sigma: f64) -> Result<(), CoreError> {
        let sigma_f = sigma.max(0.3) as f32;
        let (w, h) = (self.grid.width, self.grid.height);
        // A 1×1 placeholder first, so the old scratch is freed before the new one.
        self.blur = MaskedBlur::new(1, 1, sigma_f)?;
        self.blur = MaskedBlur::new(w, h, sigma_f)?;
        self.erode_r = erode_radius(self.wide_median, sigma);
        Ok(())
    }

    /// One scale of the chain, without the coarse pass (`rig` is valid, or the
    /// decimated copy of a valid one).
    fn single(rig: &Rig, sigma: f64) -> Result<Self, CoreError> {
        let grid = Grid::from(&rig.grid);
        let (w, h) = (grid.width, grid.height);
        let pitch = grid.pitch;
        let alpha = wedge_half_angle_deg(&rig.detection.angles_deg).to_radians();
        let cfg = SelectConfig {
            slope_limit: (SLOPE_SLACK / alpha.tan()) as f32,
            margin_px: (1.0 / pitch) as f32,
            penalty: 0.3,
            floor_fraction: 0.25,
            median_half: ((1.0 / pitch).round() as usize).max(1),
        };
        let wide_median = pitch < 0.375;
        let erode_r = erode_radius(wide_median, sigma);
        Ok(Self {
            grid,
            model: rig.model.clone(),
            wide_median,
            heq: HistEq::new(w, h),
            blur: MaskedBlur::new(w, h, sigma.max(0.3) as f32)?,
            dirs: Directions::for_detection(&rig.detection.angles_deg)?,
            select: Selector::new(h, cfg),
            isa: Isa::detect(),
            a: Image::new(w, h, 0.0),
            b: Image::new(w, h, 0.0),
            valid: vec![0; w * h],
            valid_tmp: vec![0; w * h],
            holes: vec![false; h],
            erode_r,
            coarse: None,
            coarse_failures: 0,
            noise: vec![0.0; h],
            fused: vec![f32::NAN; h],
            fused_tmp: vec![f32::NAN; h],
            median_half: cfg.median_half,
        })
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The low-pass σ in grid pixels.
    pub fn lowpass_sigma_px(&self) -> f32 {
        self.blur.sigma()
    }

    /// The grid-sized low-pass plane, whose content is dead between two
    /// [`Self::detect`] calls (the next one overwrites all of it first): another stage
    /// that runs between frames may swap it out and back in as its own scratch (the
    /// pipeline's human image does, [`crate::burst::HumanImage::sharing`]). A plane of
    /// another size left in makes the next `detect` fail with
    /// [`CoreError::SizeMismatch`].
    pub fn dead_plane_mut(&mut self) -> &mut Image<f32> {
        &mut self.b
    }

    /// The compiled copy of the median that runs.
    pub fn isa(&self) -> Isa {
        self.isa.isa()
    }

    /// Forces the instruction set of the median (tests, benches; the coarse pass's
    /// too); an error if this CPU cannot run it.
    pub fn set_isa(&mut self, isa: Isa) -> Result<(), CoreError> {
        self.isa = isa.require()?;
        if let Some(c) = self.coarse.as_deref_mut() {
            c.det.isa = self.isa;
        }
        Ok(())
    }

    /// Frames whose coarse pass returned an error since the detector was built (the
    /// fine pass then decided those frames alone; [`super::coarse`]).
    pub fn coarse_failures(&self) -> u64 {
        self.coarse_failures
    }

    /// The feature image of the last [`Self::detect`] (per mm; 0 = none).
    pub fn feature(&self) -> &Image<f32> {
        &self.a
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.heq.scratch_bytes()
            + self.blur.scratch_bytes()
            + self.select.scratch_bytes()
            + 2 * self.a.bytes()
            + self.valid.capacity()
            + self.valid_tmp.capacity()
            + self.holes.capacity()
            + 4 * (self.noise.capacity() + self.fused.capacity() + self.fused_tmp.capacity())
            + self.coarse.as_ref().map_or(0, |c| {
                c.det.scratch_bytes() + c.img.bytes() + 4 * (c.noise.capacity() + c.conf.capacity())
            })
    }

    /// Detects the front on `grid_img` (%-variation on the grid, NaN = no data) into
    /// `out` (x in mm and x/c per row, NaN = none). Allocation-free.
    pub fn detect(
        &mut self,
        grid_img: &Image<f32>,
        out: &mut FrontLine,
    ) -> Result<FrontStats, CoreError> {
        let (w, h) = (self.grid.width, self.grid.height);
        if grid_img.size() != (w, h) || out.x_mm.len() != h || out.xc.len() != h {
            return Err(CoreError::SizeMismatch {
                what: "FrontDetector::detect input/front vs grid",
                expected_w: w,
                expected_h: h,
                got_w: grid_img.width(),
                got_h: grid_img.height().min(out.x_mm.len()),
            });
        }
        let (selection, mut timings) = self.chain(grid_img)?;
        let t4 = Instant::now();
        let (undecided, coarse_rows) = self.decide(grid_img);
        timings.coarse = t4.elapsed();
        let mut n = 0;
        for (i, &col) in self.fused.iter().enumerate() {
            if col.is_finite() {
                let x = self.grid.x_min + col as f64 * self.grid.pitch;
                let z = self.grid.z(i);
                out.x_mm[i] = x as f32;
                out.xc[i] = self.model.xc(x, z) as f32;
                n += 1;
            } else {
                out.x_mm[i] = f32::NAN;
                out.xc[i] = f32::NAN;
            }
        }
        Ok(FrontStats {
            timings,
            rows_with_front: n,
            rows: h,
            undecided,
            coarse_rows,
            selection,
        })
    }

    /// One scale of the chain on `grid_img`: equalise → median → low-pass → Sobel
    /// projection into `self.a` → selection. Allocation-free.
    fn chain(&mut self, grid_img: &Image<f32>) -> Result<(SelectOutcome, FrontTimings), CoreError> {
        let t0 = Instant::now();
        // Equalised, with holes mid-grey for the median (which is not NaN-aware); the
        // low-pass puts them back from `grid_img`.
        self.heq.process_fill(grid_img, &mut self.b, 0.5)?;
        let t1 = Instant::now();
        if self.wide_median {
            median5_with(self.isa, &self.b, &mut self.a)?;
        } else {
            median3_with(self.isa, &self.b, &mut self.a)?;
        }
        let t2 = Instant::now();
        // Validity erosion and per-row hole flags (the low-pass reads the flags).
        eroded_finite_mask(
            grid_img,
            self.erode_r,
            &mut self.valid_tmp,
            &mut self.valid,
            &mut self.holes,
        );
        let t2e = Instant::now();
        // The equalised image in `b` is dead: the low-pass overwrites it (every pixel).
        self.blur
            .process_filled(&self.a, grid_img, &self.holes, &mut self.b)?;
        let t3 = Instant::now();
        // The median in `a` is dead: the projection overwrites it (every pixel).
        sobel_project(
            &self.b,
            &self.valid,
            &self.dirs,
            self.grid.pitch,
            &mut self.a,
        )?;
        let t4 = Instant::now();
        let selection = self.select.run(&self.a);
        let t5 = Instant::now();
        Ok((
            selection,
            FrontTimings {
                equalise: t1 - t0,
                median: t2 - t1,
                lowpass: t3 - t2e,
                gradient: (t4 - t3) + (t2e - t2),
                select: t5 - t4,
                coarse: Duration::ZERO,
            },
        ))
    }

    /// The per-row decision of [`super::coarse`] into `self.fused` (fine grid columns,
    /// NaN = undecided): runs the coarse pass, then fuses. Returns (rows with data left
    /// undecided, rows decided at coarse precision).
    fn decide(&mut self, grid_img: &Image<f32>) -> (usize, usize) {
        let h = self.grid.height;
        let fine = self.select.front_columns();
        let Some(c) = self.coarse.as_deref_mut() else {
            // A single-scale detector (a grid too small to decimate): the selection's
            // own front, gated by its confidence.
            row_means(&self.a, &mut self.noise);
            let mut undecided = 0;
            for (i, &f) in fine.iter().enumerate().take(h) {
                let conf = confidence(&self.a, &self.noise, f, i);
                self.fused[i] = if f.is_finite() && conf >= CONFIDENT_RATIO {
                    f
                } else {
                    if self.noise[i] > 0.0 {
                        undecided += 1;
                    }
                    f32::NAN
                };
            }
            return (undecided, 0);
        };
        decimate2(grid_img, &mut c.img);
        // The coarse detector's own chain and selection (its `fused` unused).
        if c.det.chain(&c.img).is_err() {
            self.coarse_failures += 1;
            c.det.select.clear();
        }
        row_means(&c.det.a, &mut c.noise);
        row_means(&self.a, &mut self.noise);
        let h2 = c.img.height();
        let win = (WINDOW_MM / self.grid.pitch) as f32;
        let (cr, fr) = (CONFIDENT_RATIO, FINE_ALONE_RATIO);
        let (mut undecided, mut coarse_rows) = (0, 0);
        let cfront = c.det.select.front_columns();
        for (k, v) in c.conf.iter_mut().enumerate() {
            let cc = cfront[k];
            let r = confidence(&c.det.a, &c.noise, cc, k);
            *v = if cc.is_finite() && r >= cr {
                cc
            } else {
                f32::NAN
            };
        }
        let (slope, margin) = (
            self.select.config().slope_limit,
            self.select.config().margin_px,
        );
        // Fine points confident enough to stand alone (before their support test).
        for (i, &f) in fine.iter().enumerate().take(h) {
            let r = confidence(&self.a, &self.noise, f, i);
            self.fused_tmp[i] = if f.is_finite() && r >= fr {
                f
            } else {
                f32::NAN
            };
        }
        for (i, &f) in fine.iter().enumerate().take(h) {
            // The two coarse rows either side of fine row i (coarse row k sits at fine
            // row 2k + ½), their supported points in fine columns, and the coarse front
            // interpolated at row i. Along a steep tooth edge the two differ by several
            // mm: the fine point is judged against the interval they span.
            let t = (i as f32 - 0.5) * 0.5;
            let k0 = (t.floor().max(0.0) as usize).min(h2 - 1);
            let k1 = (k0 + 1).min(h2 - 1);
            let u = (t - k0 as f32).clamp(0.0, 1.0);
            let at = |k: usize| {
                if supported(&c.conf, k, slope, 1.0) {
                    2.0 * c.conf[k] + 0.5
                } else {
                    f32::NAN
                }
            };
            let (a, b) = (at(k0), at(k1));
            let (lo, hi, cx) = match (a.is_finite(), b.is_finite()) {
                (true, true) => (a.min(b), a.max(b), a + (b - a) * u),
                (true, false) => (a, a, a),
                (false, true) => (b, b, b),
                (false, false) => (f32::NAN, f32::NAN, f32::NAN),
            };
            let fconf = confidence(&self.a, &self.noise, f, i);
            let has_data = self.noise[i] > 0.0;
            let fine_alone = supported(&self.fused_tmp, i, slope, margin);
            self.fused[i] = if fine_alone {
                f
            } else if cx.is_finite() {
                if f.is_finite() && f >= lo - win && f <= hi + win && fconf >= cr {
                    f
                } else {
                    match window_peak(&self.a, i, lo - win, hi + win) {
                        Some((x, _)) if confidence(&self.a, &self.noise, x, i) >= cr => x,
                        _ => {
                            coarse_rows += 1;
                            cx
                        }
                    }
                }
            } else {
                if has_data {
                    undecided += 1;
                }
                f32::NAN
            };
        }
        span_median(&mut self.fused, &mut self.fused_tmp, self.median_half);
        // A frame in which almost no row could be decided shows no front: the few
        // points that passed are not a basis for a location.
        let with_data = self.noise.iter().filter(|&&n| n > 0.0).count();
        let decided = self.fused.iter().filter(|v| v.is_finite()).count();
        if (decided as f64) < MIN_ROWS_DECIDED * with_data as f64 {
            self.fused.fill(f32::NAN);
            return (with_data, 0);
        }
        (undecided, coarse_rows)
    }
}
