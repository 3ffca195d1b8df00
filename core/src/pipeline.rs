//! The whole per-frame pipeline, wired from the stages, with every buffer sized once in
//! [`Pipeline::new`]. The aircraft runtime, `irfront replay` and `irfront demo` all run
//! frames through this one type.
//!
//! (Skeleton: stages are wired in as they land; until then frames yield no pose.)

use std::time::Duration;

use crate::CoreError;
use crate::grid::Grid;
use crate::image::Image;
use crate::radiometry::RadiometricCalibration;
use crate::records::{BurstSummary, FrontLine, NoPoseReason, PoseEstimate};
use crate::rig::Rig;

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
    /// Map build and Lanczos resampling.
    pub resample: Duration,
    /// Front detection and per-frame statistics.
    pub front: Duration,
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
    /// This frame's dominant x/c (NaN without a front).
    pub dominant_xc: f64,
    /// The % variation image on the model grid (NaN where masked).
    pub grid_image: &'a Image<f32>,
    /// Time per stage.
    pub timings: StageTimings,
}

/// The products of one finished burst; borrows the pipeline's buffers.
#[derive(Debug)]
pub struct BurstProducts<'a> {
    /// The summary numbers.
    pub summary: &'a BurstSummary,
    /// Burst-averaged % variation on the grid.
    pub average: &'a Image<f32>,
    /// Human-readable 16-bit image (DC added back, histogram-equalised).
    pub human: &'a Image<u16>,
}

/// The pipeline with all its buffers.
#[derive(Debug)]
pub struct Pipeline {
    grid: Grid,
    front: FrontLine,
    grid_image: Image<f32>,
    average: Image<f32>,
    human: Image<u16>,
    summary: BurstSummary,
    frames_in_burst: usize,
}

impl Pipeline {
    /// Builds every stage and sizes every buffer for this rig and calibration.
    pub fn new(rig: &Rig, calib: &RadiometricCalibration) -> Result<Self, CoreError> {
        rig.validate()?;
        if (calib.width, calib.height) != (rig.camera.width, rig.camera.height) {
            return Err(CoreError::SizeMismatch {
                what: "calibration vs rig camera",
                expected_w: rig.camera.width,
                expected_h: rig.camera.height,
                got_w: calib.width,
                got_h: calib.height,
            });
        }
        let grid = Grid::from(&rig.grid);
        Ok(Self {
            grid,
            front: FrontLine::new(grid.height),
            grid_image: Image::new(grid.width, grid.height, f32::NAN),
            average: Image::new(grid.width, grid.height, f32::NAN),
            human: Image::new(grid.width, grid.height, 0),
            summary: BurstSummary {
                burst: 0,
                n_frames: 0,
                n_used: 0,
                dominant_xc: f64::NAN,
                uncertainty_xc: f64::NAN,
                sem_xc: f64::NAN,
                mean_xc: f64::NAN,
                median_xc: f64::NAN,
                t_start_s: f64::NAN,
                t_end_s: f64::NAN,
                frame_dominants_xc: Vec::with_capacity(MAX_FRAMES_PER_BURST),
            },
            frames_in_burst: 0,
        })
    }

    /// The output grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Runs one raw frame through every stage.
    pub fn process_frame(
        &mut self,
        raw: &Image<u16>,
        meta: FrameMeta,
    ) -> Result<FrameOutput<'_>, CoreError> {
        let _ = raw;
        if self.frames_in_burst == 0 {
            self.summary.burst = meta.burst;
            self.summary.t_start_s = meta.t_s;
        }
        self.summary.t_end_s = meta.t_s;
        self.frames_in_burst += 1;
        self.front.clear();
        Ok(FrameOutput {
            meta,
            pose: Err(NoPoseReason::FiducialsNotFound),
            front: &self.front,
            dominant_xc: f64::NAN,
            grid_image: &self.grid_image,
            timings: StageTimings::default(),
        })
    }

    /// Closes the current burst and returns its products (`None` if it had no frames).
    pub fn finish_burst(&mut self) -> Option<BurstProducts<'_>> {
        if self.frames_in_burst == 0 {
            return None;
        }
        self.summary.n_frames = self.frames_in_burst;
        self.frames_in_burst = 0;
        Some(BurstProducts {
            summary: &self.summary,
            average: &self.average,
            human: &self.human,
        })
    }
}

/// The most frames one burst may hold; frames past it still count in `n_frames` but
/// do not enter the statistics.
pub const MAX_FRAMES_PER_BURST: usize = 256;
