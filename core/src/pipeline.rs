//! The whole per-frame pipeline, wired from the stages, with every buffer sized once in
//! [`Pipeline::new`]. The aircraft runtime, `irfront replay` and `irfront demo` all run
//! frames through this one type.
//!
//! Per frame ([`Pipeline::process_frame`]): radiometry (counts → °C and the local
//! variation) → fiducial detection on the gain/offset-corrected counts (tracked after
//! the first lock; counts are linear in radiance, so the sensor's radiance averaging at
//! a fiducial edge stays symmetric — on °C, dark fiducials reflecting −40 °C gave 0.10 px
//! corner error against 0.03 px on counts) →
//! identification and PnP → grid map and Lanczos remap of the variation image (each
//! finished grid row is added to the open burst's sums inside the remap, while in L1)
//! → front detection → per-frame statistics.
//! Per burst ([`Pipeline::finish_burst`]): the aggregate statistics, the burst average
//! and the human-readable image; with `[processing] superres_factor` > 0 also the
//! super-resolved average (each posed frame remapped a second time, onto the refined
//! grid, by [`SuperResolver`]; sized in `new` like everything else).
//!
//! Memory: every buffer is allocated in `new`, except two stages whose filter widths
//! depend on the sensor-pixel footprint on the grid, known only once a frame has a
//! pose: the front detector's low-pass (rebuilt once, at the first posed frame, if the
//! footprint needs a wider one) and the human-image stage (built once, at the first
//! burst with a pose). After that first burst nothing allocates.

use std::time::{Duration, Instant};

use heapless::Vec as HVec;

use crate::CoreError;
use crate::burst::{BurstAverager, HumanImage, SuperResolver};
use crate::camera::CameraModel;
use crate::faults::{BurstFault, BurstFaults};
use crate::fiducial::{FiducialDetector, MAX_CANDIDATES};
use crate::front::FrontDetector;
use crate::grid::Grid;
use crate::image::Image;
use crate::pose::PoseSolver;
use crate::quad::Quad;
use crate::radiometry::{RadiometricCalibration, Radiometry, RadiometryStats};
use crate::records::{BurstSummary, FrontLine, NoPoseReason, PoseEstimate};
use crate::resample::{GridMap, Lanczos};
use crate::rig::{Rig, ValidRig};
use crate::stats::{BurstStats, FrameStats, FrameSummary, QualityStats};
use crate::surface::Surface;

/// What the source knows about a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMeta {
    /// Zero-based frame index in acquisition order (the row of frames.csv in replay).
    pub index: u64,
    /// Acquisition time, s.
    pub t_s: f64,
    /// Burst (test point) number.
    pub burst: i64,
    /// Freestream temperature, °C.
    pub freestream_c: f64,
}

/// Wall time spent per stage on one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimings {
    /// Counts → % variation.
    pub radiometry: Duration,
    /// Fiducial detection.
    pub fiducials: Duration,
    /// Identification and PnP.
    pub pose: Duration,
    /// Map build and Lanczos resampling (with the fused burst accumulation).
    pub resample: Duration,
    /// Front detection and per-frame statistics.
    pub front: Duration,
    /// The super-resolver's remap onto the refined grid (zero when it is off).
    pub superres: Duration,
}

/// The result of one frame; borrows the pipeline's buffers until the next call.
#[derive(Debug)]
pub struct FrameOutput<'a> {
    /// The frame's metadata, as given.
    pub meta: FrameMeta,
    /// The pose, or why there is none.
    pub pose: Result<PoseEstimate, NoPoseReason>,
    /// The front on every grid row (all NaN without a pose).
    pub front: &'a FrontLine,
    /// This frame's statistics: dominant x/c, mean, median (NaN and n = 0 without a front).
    pub stats: FrameSummary,
    /// Radiometry figures (flagged pixels, temperatures).
    pub radiometry: RadiometryStats,
    /// Fiducial candidates found.
    pub n_candidates: usize,
    /// The % variation image on the model grid (NaN where masked or without a pose).
    pub grid_image: &'a Image<f32>,
    /// Time per stage.
    pub timings: StageTimings,
}

/// The products of one finished burst; borrows the pipeline's buffers.
#[derive(Debug)]
pub struct BurstProducts<'a> {
    /// The summary numbers.
    pub summary: &'a BurstSummary,
    /// Burst-averaged % variation on the grid (NaN where no frame saw the cell).
    pub average: &'a Image<f32>,
    /// Human-readable 16-bit image (DC added back, histogram-equalised).
    pub human: &'a Image<u16>,
    /// The burst's median front (the one the human image was built from).
    pub front: &'a FrontLine,
    /// The aggregate transition PDF over x/c: `(x/c of bin 0, bin step, densities)`,
    /// integrating to 1 (all zeros when the burst had no front point).
    pub pdf: (f64, f64, &'a [f64]),
    /// The super-resolved average and its (refined) grid, when
    /// `[processing] superres_factor` > 0 (NaN where no frame saw the cell).
    pub superres: Option<(&'a Image<f32>, Grid)>,
    /// The products that fell back (zeros or NaN) because of an error, counted.
    pub faults: &'a BurstFaults,
}

/// The most frames one burst may hold; frames past it still count in `n_frames` but
/// do not enter the statistics.
pub const MAX_FRAMES_PER_BURST: usize = 256;

/// The pipeline with all its stages and buffers.
#[derive(Debug)]
pub struct Pipeline {
    rig: ValidRig,
    grid: Grid,
    camera: CameraModel,
    surface: Surface,
    radiometry: Radiometry,
    fiducials: FiducialDetector,
    pose: PoseSolver,
    map: GridMap,
    lanczos: Lanczos,
    front_detector: FrontDetector,
    /// Whether the front low-pass has been matched to the sensor footprint (done once,
    /// at the first posed frame).
    front_matched: bool,
    frame_stats: FrameStats,
    burst_stats: BurstStats,
    quality: QualityStats,
    averager: BurstAverager,
    human_stage: Option<HumanImage>,
    /// The super-resolver and its average image (`superres_factor` > 0).
    superres: Option<(SuperResolver, Image<f32>)>,
    // Buffers.
    temp: Image<f32>,
    var: Image<f32>,
    counts: Image<f32>,
    quads: HVec<Quad, MAX_CANDIDATES>,
    front: FrontLine,
    grid_image: Image<f32>,
    average: Image<f32>,
    human: Image<u16>,
    burst_front: FrontLine,
    summary: BurstSummary,
    frames_in_burst: usize,
    /// Grid pixels per sensor pixel of the last posed frame (for the human image).
    last_scale: Option<f64>,
    /// The open (last finished) burst's fallbacks.
    faults: BurstFaults,
}

impl Pipeline {
    /// Builds every stage and sizes every buffer for this rig and calibration.
    pub fn new(rig: &ValidRig, calib: &RadiometricCalibration) -> Result<Self, CoreError> {
        let (w, h) = (rig.camera.width, rig.camera.height);
        if (calib.width, calib.height) != (w, h) {
            return Err(CoreError::SizeMismatch {
                what: "calibration vs rig camera",
                expected_w: w,
                expected_h: h,
                got_w: calib.width,
                got_h: calib.height,
            });
        }
        let grid = Grid::from(&rig.grid);
        let lanczos = Lanczos::new(rig.processing.lanczos_a)?;
        Ok(Self {
            rig: rig.clone(),
            grid,
            camera: CameraModel::from(&rig.camera),
            surface: Surface::from_spec(rig.model.surface.as_ref()),
            radiometry: Radiometry::new(calib, &rig.processing)?,
            fiducials: FiducialDetector::new(rig, w, h)?,
            pose: PoseSolver::new(rig)?,
            map: GridMap::new(rig),
            lanczos,
            front_detector: FrontDetector::new(rig)?,
            front_matched: false,
            frame_stats: FrameStats::for_rig(rig)?,
            burst_stats: BurstStats::for_rig(rig)?,
            quality: QualityStats::new(grid, rig.model.chord_mm, MAX_FRAMES_PER_BURST),
            averager: BurstAverager::new(grid.width, grid.height),
            human_stage: None,
            superres: match rig.processing.superres_factor {
                0 => None,
                f => {
                    let sr = SuperResolver::new(rig, f)?;
                    let g = sr.grid();
                    Some((sr, Image::new(g.width, g.height, f32::NAN)))
                }
            },
            temp: Image::new(w, h, 0.0),
            var: Image::new(w, h, 0.0),
            counts: Image::new(w, h, 0.0),
            quads: HVec::new(),
            front: FrontLine::new(grid.height),
            grid_image: Image::new(grid.width, grid.height, f32::NAN),
            average: Image::new(grid.width, grid.height, f32::NAN),
            human: Image::new(grid.width, grid.height, 0),
            burst_front: FrontLine::new(grid.height),
            summary: BurstSummary::empty(MAX_FRAMES_PER_BURST),
            frames_in_burst: 0,
            last_scale: None,
            faults: BurstFaults::default(),
        })
    }

    /// The output grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The super-resolved average's refined grid, when `[processing] superres_factor`
    /// is on.
    pub fn superres_grid(&self) -> Option<Grid> {
        self.superres.as_ref().map(|(sr, _)| sr.grid())
    }

    /// The rig this pipeline was built for.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// How the fiducial stage has searched so far: frames tracked, searched in full, and
    /// fallen back from tracking to the full search, with the pixels each cost
    /// (cumulative since the pipeline was built).
    pub fn fiducial_counts(&self) -> crate::fiducial::TrackCounts {
        self.fiducials.counts()
    }

    /// Frames whose front detection's coarse pass failed (the fine pass then decided
    /// them alone), cumulative since the pipeline was built
    /// ([`FrontDetector::coarse_failures`]).
    pub fn front_coarse_failures(&self) -> u64 {
        self.front_detector.coarse_failures()
    }

    /// The sensor-sized temperature image of the last frame, °C.
    pub fn temperature(&self) -> &Image<f32> {
        &self.temp
    }

    /// Runs one raw frame through every stage; the frame joins the open burst (a new
    /// burst opens with the first frame after [`Self::finish_burst`]). Callers close
    /// the open burst before feeding a frame of another burst.
    pub fn process_frame(
        &mut self,
        raw: &Image<u16>,
        meta: FrameMeta,
    ) -> Result<FrameOutput<'_>, CoreError> {
        if raw.size() != self.temp.size() {
            return Err(CoreError::SizeMismatch {
                what: "raw frame vs rig camera",
                expected_w: self.temp.width(),
                expected_h: self.temp.height(),
                got_w: raw.width(),
                got_h: raw.height(),
            });
        }
        if self.frames_in_burst == 0 {
            self.burst_stats.reset(meta.burst);
            self.quality.reset();
            self.averager.reset();
            if let Some((sr, _)) = self.superres.as_mut() {
                sr.reset();
            }
        }
        self.frames_in_burst += 1;
        let mut timings = StageTimings::default();

        let t = Instant::now();
        let radiometry = self.radiometry.process_with_counts(
            raw,
            meta.freestream_c,
            &mut self.temp,
            &mut self.var,
            &mut self.counts,
        )?;
        timings.radiometry = t.elapsed();

        let t = Instant::now();
        self.quads.clear();
        self.fiducials.detect(&self.counts, &mut self.quads)?;
        timings.fiducials = t.elapsed();

        let t = Instant::now();
        let pose = self.pose.solve(&self.quads);
        timings.pose = t.elapsed();

        let mut stats = FrameSummary {
            n: 0,
            dominant_xc: f64::NAN,
            mean_xc: f64::NAN,
            median_xc: f64::NAN,
        };
        match &pose {
            Ok(est) => {
                // Track the three fiducials the pose actually used.
                let mut used = [Quad::from_corners([[0.0; 2]; 4], 0.0, 0.0); 3];
                for (f, q) in used.iter_mut().enumerate() {
                    let mut c = [[0.0; 2]; 4];
                    c.copy_from_slice(&est.corners_px[4 * f..4 * f + 4]);
                    *q = Quad::from_corners(c, 1.0, 0.0);
                }
                self.fiducials.set_tracks(&used);

                let t = Instant::now();
                self.map.build_interpolated(
                    &self.camera,
                    &est.pose,
                    &self.surface,
                    crate::resample::MAP_TOL_PX,
                );
                // The grid rows enter the burst sums as the remap finishes them.
                self.lanczos.remap_accumulate(
                    &self.var,
                    &self.map,
                    &mut self.grid_image,
                    &mut self.averager,
                )?;
                if let Some(s) = self.map.grid_px_per_sensor_px() {
                    self.last_scale = Some(s);
                    if !self.front_matched {
                        // One-time rebuild (see the module docs): the front low-pass must
                        // also cover the sensor-pixel footprint on the grid.
                        self.front_matched = true;
                        let sigma = FrontDetector::sigma_for_footprint(&self.rig, s);
                        if sigma > self.front_detector.lowpass_sigma_px() as f64 * 1.05 {
                            // In place: a second detector would hold ≈ 60 MiB more
                            // at the peak (docs/memory.md).
                            self.front_detector.set_lowpass_sigma(sigma)?;
                        }
                    }
                }
                timings.resample = t.elapsed();
                if let Some((sr, _)) = self.superres.as_mut() {
                    let t = Instant::now();
                    sr.add_frame(&self.var, &self.camera, &est.pose, &self.surface)?;
                    timings.superres = t.elapsed();
                }

                let t = Instant::now();
                self.front_detector
                    .detect(&self.grid_image, &mut self.front)?;
                stats = self.frame_stats.compute(&self.front);
                if stats.n > 0 {
                    self.quality.add_frame(&self.temp, &self.map, &self.front);
                }
                timings.front = t.elapsed();
                self.burst_stats.add_frame(
                    meta.t_s,
                    Some((&self.front, &stats)),
                    est.mapping_sigma_mm,
                );
            }
            Err(_) => {
                self.fiducials.reset_tracking();
                self.grid_image.fill(f32::NAN);
                self.front.clear();
                self.burst_stats.add_frame(meta.t_s, None, f64::NAN);
            }
        }
        Ok(FrameOutput {
            meta,
            pose,
            front: &self.front,
            stats,
            radiometry,
            n_candidates: self.quads.len(),
            grid_image: &self.grid_image,
            timings,
        })
    }

    /// Closes the open burst and returns its products (`None` if it had no frames).
    pub fn finish_burst(&mut self) -> Option<BurstProducts<'_>> {
        if self.frames_in_burst == 0 {
            return None;
        }
        self.frames_in_burst = 0;
        self.faults = BurstFaults::default();
        self.burst_stats.finish(&mut self.summary);
        self.burst_front.clear();
        self.burst_stats.median_front(&mut self.burst_front);
        self.summary.quality = self.quality.finish(&self.burst_front);
        if self.human_stage.is_none()
            && let Some(scale) = self.last_scale
        {
            // One-time construction (see the module docs): σ of the normalisation
            // low-pass, in grid pixels.
            let sigma = self.rig.processing.lowpass_sigma_px * scale;
            // Without a plane of its own: it borrows the front detector's dead one.
            match HumanImage::sharing(self.grid, sigma) {
                Ok(h) => self.human_stage = Some(h),
                Err(e) => self.faults.record(BurstFault::HumanStage, e),
            }
        }
        // The average is written by the human image's first pass (one pass over the
        // sums); without a human image it is computed alone.
        let rendered = match self.human_stage.as_mut() {
            Some(h) if self.summary.n_used > 0 => {
                // The front's low-pass plane is dead between frames: lent for the
                // render's `average + DC` plane, and taken back.
                std::mem::swap(h.plane_mut(), self.front_detector.dead_plane_mut());
                let r = h.render_burst(
                    &self.averager,
                    &self.burst_front,
                    None,
                    &mut self.average,
                    &mut self.human,
                );
                std::mem::swap(h.plane_mut(), self.front_detector.dead_plane_mut());
                match r {
                    Ok(_) => true,
                    Err(e) => {
                        self.faults.record(BurstFault::HumanRender, e);
                        false
                    }
                }
            }
            _ => false,
        };
        if !rendered {
            self.human.fill(0);
            if let Err(e) = self.averager.average(&mut self.average) {
                self.faults.record(BurstFault::Average, e);
                self.average.fill(f32::NAN);
            }
        }
        let superres = match self.superres.as_mut() {
            Some((sr, img)) => {
                if let Err(e) = sr.average(img) {
                    self.faults.record(BurstFault::SuperresAverage, e);
                    img.fill(f32::NAN);
                }
                Some((&*img, sr.grid()))
            }
            None => None,
        };
        Some(BurstProducts {
            summary: &self.summary,
            average: &self.average,
            human: &self.human,
            front: &self.burst_front,
            pdf: self.burst_stats.kde().pdf(),
            superres,
            faults: &self.faults,
        })
    }
}
