//! One `irfront detect` call: the images are one burst (burst 1). Each image's searched
//! window goes through the project's [`FrontDetector`] and the per-frame and burst
//! statistics ([`FrameStats`], [`BurstStats`]) unchanged; only the x/c of each front
//! point comes from `MAP.csv` instead of the rig's affine chord fraction.

use std::path::PathBuf;

use irfront_core::Image;
use irfront_core::front::FrontDetector;
use irfront_core::pipeline::MAX_FRAMES_PER_BURST;
use irfront_core::records::{BurstSummary, FrontLine};
use irfront_core::stats::{BurstStats, DEFAULT_BANDWIDTH_XC, FrameStats};

use super::rig::{MIN_CELLS, Window, window_rig};
use super::{DetectError, XcMap};

/// The burst number `irfront detect` gives its images (FORMAT.md §3: "burst 1").
pub const DETECT_BURST: i64 = 1;

/// Default front low-pass σ in image pixels (see docs/detect.md). The aircraft's
/// detector low-passes at a 2 mm cutoff wavelength on its 0.5 mm grid (σ 0.75 grid
/// px) and at least 0.6 sensor pixels; a perspective-corrected tunnel image has no
/// millimetre scale, and its pixels are resampled sensor pixels whose noise is
/// correlated over neighbours. σ = 1.5 px keeps the steepest drop of a one-pixel-sharp
/// step where it is (a Gaussian low-pass does not move a symmetric edge) while
/// the 8-bit quantisation steps of the real InfraDet-LTT image no longer win rows.
pub const DEFAULT_LOWPASS_SIGMA_PX: f64 = 1.5;

/// Default characteristic angles when `--angles` is not given (the rig default).
pub const DEFAULT_ANGLES_DEG: [f64; 2] = [10.0, -10.0];

/// Which side of the front is the brighter one in the images.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Laminar {
    /// The laminar region is brighter (warmer), as on a heated model. The default.
    #[default]
    Bright,
    /// The laminar region is darker (colder), as on a cooled model: the grey levels
    /// are negated before the detection.
    Dark,
}

/// What to run.
#[derive(Debug, Clone, Default)]
pub struct DetectOptions {
    /// The images (one burst).
    pub images: Vec<PathBuf>,
    /// `MAP.csv`.
    pub xc_map: PathBuf,
    /// `--rows R0:R1` (rows R0..R1−1); all rows when `None`.
    pub rows: Option<(usize, usize)>,
    /// `--angles`; [`DEFAULT_ANGLES_DEG`] when `None`.
    pub angles_deg: Option<Vec<f64>>,
    /// Front low-pass σ in image pixels; [`DEFAULT_LOWPASS_SIGMA_PX`] when `None`.
    pub lowpass_sigma_px: Option<f64>,
    /// Which side is brighter (`--laminar`).
    pub laminar: Laminar,
    /// `summary.csv` to write.
    pub summary: Option<PathBuf>,
    /// `fronts.csv` to write.
    pub fronts: Option<PathBuf>,
}

/// What came out.
#[derive(Debug, Clone)]
pub struct DetectReport {
    /// The burst's summary (burst 1): dominant x/c and the rest of summary.csv.
    pub summary: BurstSummary,
    /// The searched window of the images.
    pub window: Window,
    /// Per image, per searched row: `x_mm` holds the front's image column (px) and
    /// `xc` its chord fraction through the map (NaN = no front).
    pub fronts: Vec<FrontLine>,
    /// The low-pass σ the detector used, image px.
    pub lowpass_sigma_px: f64,
}

impl DetectReport {
    /// Front points found, over all images.
    pub fn points(&self) -> usize {
        self.fronts.iter().map(FrontLine::n_valid).sum()
    }

    /// One line for the operator: images used, rows with a front, the searched window
    /// and the rest of the summary.
    pub fn describe(&self) -> String {
        let s = &self.summary;
        let w = self.window;
        let rows = w.height() * self.fronts.len();
        format!(
            "irfront detect: {} of {} images used, {} of {} rows with a front (columns {}..={}, rows {}..{}, low-pass {} px); \
             uncertainty_xc {} (sem {}), mean {}, median {}",
            s.n_used,
            s.n_frames,
            self.points(),
            rows,
            w.c0,
            w.c1,
            w.r0,
            w.r1,
            self.lowpass_sigma_px,
            s.uncertainty_xc,
            s.sem_xc,
            s.mean_xc,
            s.median_xc
        )
    }
}

fn core_err(what: &'static str) -> impl FnOnce(irfront_core::CoreError) -> DetectError {
    move |source| DetectError::Core { what, source }
}

/// Checks the number of images (one burst).
fn check_count(paths: &[PathBuf]) -> Result<(), DetectError> {
    if paths.is_empty() {
        return Err(DetectError::option("IMAGE", "at least one image is needed"));
    }
    if paths.len() > MAX_FRAMES_PER_BURST {
        return Err(DetectError::option(
            "IMAGE",
            format!(
                "{} images given; one burst holds at most {MAX_FRAMES_PER_BURST}",
                paths.len()
            ),
        ));
    }
    Ok(())
}

/// Reads image `k`, checking it has the first image's size `first`.
fn read_image(
    paths: &[PathBuf],
    k: usize,
    first: Option<(usize, usize)>,
) -> Result<Image<f32>, DetectError> {
    let img = irfront_bundle::read_model_image(&paths[k])?;
    if let Some((fw, fh)) = first
        && (fw, fh) != img.size()
    {
        return Err(DetectError::SizeMismatch {
            path: paths[k].clone(),
            width: img.width(),
            height: img.height(),
            first: paths[0].clone(),
            first_width: fw,
            first_height: fh,
        });
    }
    Ok(img)
}

/// The searched window: the columns inside the map's knots, the rows of `--rows`.
fn window(
    map: &XcMap,
    rows: Option<(usize, usize)>,
    w: usize,
    h: usize,
) -> Result<Window, DetectError> {
    let (lo, hi) = map.px_range();
    let (c0, c1) = map.columns(w).ok_or_else(|| {
        DetectError::option(
            "--xc-map",
            format!("its knots ({lo}..{hi} px) hold no column of the {w} px wide image"),
        )
    })?;
    let (r0, r1) = rows.unwrap_or((0, h));
    if r0 >= r1 || r1 > h {
        return Err(DetectError::option(
            "--rows",
            format!("{r0}:{r1} is not a non-empty range of the image's rows 0..{h}"),
        ));
    }
    let win = Window { c0, c1, r0, r1 };
    if win.width() < MIN_CELLS {
        return Err(DetectError::option(
            "--xc-map",
            format!(
                "its knots ({lo}..{hi} px) hold {} image columns; the detector needs at least {MIN_CELLS}",
                win.width()
            ),
        ));
    }
    if win.height() < MIN_CELLS {
        return Err(DetectError::option(
            "--rows",
            format!(
                "{r0}:{r1} holds {} rows; the detector needs at least {MIN_CELLS}",
                win.height()
            ),
        ));
    }
    Ok(win)
}

/// Copies the window of `img` into `dst` (window-sized), negated for a dark laminar
/// side (the detector looks for the drop from the laminar to the turbulent side).
fn crop(img: &Image<f32>, win: Window, laminar: Laminar, dst: &mut Image<f32>) {
    for i in 0..win.height() {
        let src = &img.row(win.r0 + i)[win.c0..=win.c1];
        let row = dst.row_mut(i);
        match laminar {
            Laminar::Bright => row.copy_from_slice(src),
            Laminar::Dark => row.iter_mut().zip(src).for_each(|(d, &s)| *d = -s),
        }
    }
}

/// Runs the detection and statistics (no files written; see [`super::run`]).
pub fn detect(opts: &DetectOptions) -> Result<DetectReport, DetectError> {
    let map = XcMap::read(&opts.xc_map)?;
    let angles = opts
        .angles_deg
        .clone()
        .unwrap_or_else(|| DEFAULT_ANGLES_DEG.to_vec());
    if let Some(a) = angles.iter().find(|a| !a.is_finite() || a.abs() > 90.0) {
        return Err(DetectError::option(
            "--angles",
            format!("angles must lie in [-90, 90] degrees, got {a}"),
        ));
    }
    let sigma = opts.lowpass_sigma_px.unwrap_or(DEFAULT_LOWPASS_SIGMA_PX);
    if !(sigma.is_finite() && (0.3..=32.0).contains(&sigma)) {
        return Err(DetectError::option(
            "--lowpass-px",
            format!("σ must lie in 0.3..=32 px, got {sigma}"),
        ));
    }
    check_count(&opts.images)?;
    // One image in memory at a time: the first sets the size and the window.
    let mut img = read_image(&opts.images, 0, None)?;
    let (w, h) = img.size();
    let win = window(&map, opts.rows, w, h)?;
    let rig = window_rig(win, w, h, &angles);
    let rig = rig.into_valid().map_err(core_err("window rig"))?;
    let mut detector =
        FrontDetector::with_lowpass_sigma(&rig, sigma).map_err(core_err("front detector"))?;
    let (lo, hi) = map.xc_range();
    let rows = win.height();
    let mut frame_stats = FrameStats::new(rows, lo, hi, DEFAULT_BANDWIDTH_XC)
        .map_err(core_err("MAP.csv x/c range"))?;
    // Chord 1: the map term of the uncertainty is zero (no pose, mapping σ 0).
    let mut burst = BurstStats::new(rows, lo, hi, DEFAULT_BANDWIDTH_XC, 1.0)
        .map_err(core_err("burst statistics"))?;
    burst.reset(DETECT_BURST);
    let mut grid_img = Image::new(win.width(), rows, 0.0f32);
    let mut fronts = Vec::with_capacity(opts.images.len());
    let mut decided_sum = 0.0;
    for k in 0..opts.images.len() {
        if k > 0 {
            img = read_image(&opts.images, k, Some((w, h)))?;
        }
        crop(&img, win, opts.laminar, &mut grid_img);
        let mut front = FrontLine::new(rows);
        let stats = detector
            .detect(&grid_img, &mut front)
            .map_err(core_err("front detector"))?;
        // x_mm is the image column (grid x = column at pitch 1); x/c from the map.
        for (x, xc) in front.x_mm.iter().zip(front.xc.iter_mut()) {
            *xc = map.xc_at(f64::from(*x)).map_or(f32::NAN, |v| v as f32);
        }
        let fs = frame_stats.compute(&front);
        if fs.n > 0 && fs.dominant_xc.is_finite() {
            decided_sum += stats.rows_with_front as f64 / stats.rows as f64;
        }
        // Images carry no acquisition time: t stays NaN in summary.csv.
        burst.add_frame(f64::NAN, Some((&front, &fs)), 0.0);
        fronts.push(front);
    }
    let mut summary = BurstSummary::empty(MAX_FRAMES_PER_BURST);
    burst.finish(&mut summary);
    if summary.n_used > 0 && summary.quality.rows_decided.is_nan() {
        summary.quality.rows_decided = decided_sum / summary.n_used as f64;
    }
    // Grey levels are not kelvin: no wall-temperature contrast, no NETD.
    summary.quality.contrast_k = f64::NAN;
    summary.quality.cnr = f64::NAN;
    Ok(DetectReport {
        summary,
        window: win,
        fronts,
        lowpass_sigma_px: f64::from(detector.lowpass_sigma_px()),
    })
}
