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
//! grid, by [`SuperResolver`](crate::burst::SuperResolver); sized in `new` like everything else).
//!
//! Each frame runs in two halves (`register`: radiometry → fiducials → pose → map and
//! remap; `detect`: front → statistics), each frame's temperature and grid image in
//! one of two pairs of planes. [`Pipeline::process_frame`] runs both halves of a frame
//! in turn; [`Pipeline::push_frame`] runs the detection half of the frame before
//! alongside the registration half of this one (`rayon::join`), so with two cores the
//! serial parts of either half (fiducial tracking, pose, the front's selection) no
//! longer leave a core idle. Both give the same results bit for bit (tested): the
//! halves share no mutable state, and each half still sees its frames in order.
//!
//! Memory: every buffer is allocated in `new`, except two stages whose filter widths
//! depend on the sensor-pixel footprint on the grid, known only once a frame has a
//! pose: the front detector's low-pass (rebuilt once, at the first posed frame, if the
//! footprint needs a wider one) and the human-image stage (built once, at the first
//! burst with a pose). After that first burst nothing allocates.

use std::time::Duration;

use crate::CoreError;
use crate::burst::HumanImage;
use crate::faults::{BurstFault, BurstFaults};
use crate::grid::Grid;
use crate::image::Image;
use crate::radiometry::{RadiometricCalibration, RadiometryStats};
use crate::records::{BurstSummary, FrontLine, NoPoseReason, PoseEstimate};
use crate::rig::{Rig, ValidRig};
use crate::stats::FrameSummary;

mod detect;
mod register;

use detect::Detection;
use register::{Context, Registered, Registration};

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

/// A frame's two sensor/grid planes.
#[derive(Debug)]
struct FramePlanes {
    /// Temperature, sensor-sized, °C.
    temp: Image<f32>,
    /// % variation on the model grid.
    grid: Image<f32>,
}

/// What [`Pipeline::push_frame`] did.
#[derive(Debug)]
pub struct Pushed<'a> {
    /// The frame pushed before, now finished (`None` if none was held): its output,
    /// or the error of its detection half with its metadata.
    pub previous: Option<Result<FrameOutput<'a>, (FrameMeta, CoreError)>>,
    /// Whether this frame was registered and is now held for the next call (or
    /// [`Pipeline::flush`]), or why it was not (it is then skipped, as
    /// [`Pipeline::process_frame`] would skip it).
    pub registered: Result<(), CoreError>,
}

/// The pipeline with all its stages and buffers.
#[derive(Debug)]
pub struct Pipeline {
    ctx: Context,
    reg: Registration,
    det: Detection,
    /// Two pairs of planes: the newest registered frame's, and the other (the next
    /// frame's; between bursts the burst average is written there).
    planes: [FramePlanes; 2],
    /// Index of the newest registered frame's planes.
    newest: usize,
    /// A registered frame whose detection half has not run ([`Self::push_frame`]).
    held: Option<Registered>,
    human_stage: Option<HumanImage>,
    human: Image<u16>,
    burst_front: FrontLine,
    summary: BurstSummary,
    frames_in_burst: usize,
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
        let ctx = Context::new(rig);
        let grid = ctx.grid;
        let planes = || FramePlanes {
            temp: Image::new(w, h, 0.0),
            grid: Image::new(grid.width, grid.height, f32::NAN),
        };
        Ok(Self {
            reg: Registration::new(&ctx, calib)?,
            det: Detection::new(&ctx)?,
            ctx,
            planes: [planes(), planes()],
            newest: 0,
            held: None,
            human_stage: None,
            human: Image::new(grid.width, grid.height, 0),
            burst_front: FrontLine::new(grid.height),
            summary: BurstSummary::empty(MAX_FRAMES_PER_BURST),
            frames_in_burst: 0,
            faults: BurstFaults::default(),
        })
    }

    /// The output grid.
    pub fn grid(&self) -> Grid {
        self.ctx.grid
    }

    /// The super-resolved average's refined grid, when `[processing] superres_factor`
    /// is on.
    pub fn superres_grid(&self) -> Option<Grid> {
        self.reg.superres.as_ref().map(|(sr, _)| sr.grid())
    }

    /// The rig this pipeline was built for.
    pub fn rig(&self) -> &Rig {
        &self.ctx.rig
    }

    /// How the fiducial stage has searched so far: frames tracked, searched in full, and
    /// fallen back from tracking to the full search, with the pixels each cost
    /// (cumulative since the pipeline was built).
    pub fn fiducial_counts(&self) -> crate::fiducial::TrackCounts {
        self.reg.fiducials.counts()
    }

    /// Frames whose front detection's coarse pass failed (the fine pass then decided
    /// them alone), cumulative since the pipeline was built
    /// ([`FrontDetector::coarse_failures`](crate::front::FrontDetector::coarse_failures)).
    pub fn front_coarse_failures(&self) -> u64 {
        self.det.front_detector.coarse_failures()
    }

    /// The sensor-sized temperature image of the newest registered frame, °C.
    pub fn temperature(&self) -> &Image<f32> {
        &self.planes[self.newest].temp
    }

    /// Whether a frame pushed with [`Self::push_frame`] waits for its detection half.
    pub fn holds_frame(&self) -> bool {
        self.held.is_some()
    }

    /// Runs one raw frame through every stage; the frame joins the open burst (a new
    /// burst opens with the first frame after [`Self::finish_burst`]). Callers close
    /// the open burst before feeding a frame of another burst. A frame still held by
    /// [`Self::push_frame`] is finished first (its output is dropped: call
    /// [`Self::flush`] before switching).
    pub fn process_frame(
        &mut self,
        raw: &Image<u16>,
        meta: FrameMeta,
    ) -> Result<FrameOutput<'_>, CoreError> {
        self.drain();
        self.check_raw(raw)?;
        let slot = self.open_frame();
        let ctx = &self.ctx;
        let p = &mut self.planes[slot];
        let reg = self.reg.run(
            raw,
            meta,
            self.frames_in_burst == 1,
            ctx,
            &mut p.temp,
            &mut p.grid,
        )?;
        self.newest = slot;
        let p = &self.planes[slot];
        let (stats, front_t) = self.det.run(&reg, ctx, &p.temp, &p.grid)?;
        Ok(output(&reg, stats, front_t, &self.det.front, &p.grid))
    }

    /// [`Self::process_frame`] overlapped with the frame before: runs this frame's
    /// registration half alongside the detection half of the frame pushed before
    /// (`rayon::join`), and returns that frame's output; this frame is held until the
    /// next call or [`Self::flush`]. Every frame gives the output
    /// [`Self::process_frame`] would give, one call later. Callers flush before
    /// [`Self::finish_burst`] (which otherwise finishes a held frame and drops its
    /// output). Allocation-free.
    pub fn push_frame(&mut self, raw: &Image<u16>, meta: FrameMeta) -> Pushed<'_> {
        if let Err(e) = self.check_raw(raw) {
            return Pushed {
                previous: self.flush(),
                registered: Err(e),
            };
        }
        let held = self.held.take();
        let prev = self.newest;
        let slot = self.open_frame();
        let opens = self.frames_in_burst == 1;
        let ctx = &self.ctx;
        let [p0, p1] = &mut self.planes;
        let (new, old) = if slot == 0 { (p0, &*p1) } else { (p1, &*p0) };
        let (reg, det) = (&mut self.reg, &mut self.det);
        let (registered, detected) = rayon::join(
            || reg.run(raw, meta, opens, ctx, &mut new.temp, &mut new.grid),
            || held.map(|h| (h, det.run(&h, ctx, &old.temp, &old.grid))),
        );
        let registered = match registered {
            Ok(r) => {
                self.held = Some(r);
                self.newest = slot;
                Ok(())
            }
            Err(e) => Err(e),
        };
        let old = &self.planes[prev];
        Pushed {
            previous: detected.map(|(h, r)| match r {
                Ok((stats, t)) => Ok(output(&h, stats, t, &self.det.front, &old.grid)),
                Err(e) => Err((h.meta, e)),
            }),
            registered,
        }
    }

    /// Runs the detection half of the frame [`Self::push_frame`] holds, if any, and
    /// returns its output (or its error with its metadata).
    pub fn flush(&mut self) -> Option<Result<FrameOutput<'_>, (FrameMeta, CoreError)>> {
        let h = self.held.take()?;
        let ctx = &self.ctx;
        let p = &self.planes[self.newest];
        Some(match self.det.run(&h, ctx, &p.temp, &p.grid) {
            Ok((stats, t)) => Ok(output(&h, stats, t, &self.det.front, &p.grid)),
            Err(e) => Err((h.meta, e)),
        })
    }

    /// Finishes a held frame, dropping its output (its statistics still count).
    fn drain(&mut self) {
        let _ = self.flush();
    }

    fn check_raw(&self, raw: &Image<u16>) -> Result<(), CoreError> {
        let t = &self.planes[0].temp;
        if raw.size() != t.size() {
            return Err(CoreError::SizeMismatch {
                what: "raw frame vs rig camera",
                expected_w: t.width(),
                expected_h: t.height(),
                got_w: raw.width(),
                got_h: raw.height(),
            });
        }
        Ok(())
    }

    /// Counts a new frame into the open burst (opening one if none is) and returns the
    /// planes it goes into.
    fn open_frame(&mut self) -> usize {
        if self.frames_in_burst == 0 {
            self.reg.reset_burst();
        }
        self.frames_in_burst += 1;
        1 - self.newest
    }

    /// Closes the open burst and returns its products (`None` if it had no frames).
    pub fn finish_burst(&mut self) -> Option<BurstProducts<'_>> {
        self.drain();
        if self.frames_in_burst == 0 {
            return None;
        }
        self.frames_in_burst = 0;
        self.faults = BurstFaults::default();
        let det = &mut self.det;
        det.burst_stats.finish(&mut self.summary);
        self.burst_front.clear();
        det.burst_stats.median_front(&mut self.burst_front);
        self.summary.quality = det.quality.finish(&self.burst_front);
        // Both frames' planes are dead between bursts: the average goes into the
        // grid plane the next frame will overwrite.
        let average = &mut self.planes[1 - self.newest].grid;
        if self.human_stage.is_none()
            && let Some(scale) = self.reg.last_scale
        {
            // One-time construction (see the module docs): σ of the normalisation
            // low-pass, in grid pixels.
            let sigma = self.ctx.rig.processing.lowpass_sigma_px * scale;
            // Without a plane of its own: it borrows the front detector's dead one.
            match HumanImage::sharing(self.ctx.grid, sigma) {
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
                std::mem::swap(h.plane_mut(), det.front_detector.dead_plane_mut());
                let r = h.render_burst(
                    &self.reg.averager,
                    &self.burst_front,
                    None,
                    average,
                    &mut self.human,
                );
                std::mem::swap(h.plane_mut(), det.front_detector.dead_plane_mut());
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
            if let Err(e) = self.reg.averager.average(average) {
                self.faults.record(BurstFault::Average, e);
                average.fill(f32::NAN);
            }
        }
        let superres = match self.reg.superres.as_mut() {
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
            average: &*average,
            human: &self.human,
            front: &self.burst_front,
            pdf: det.burst_stats.kde().pdf(),
            superres,
            faults: &self.faults,
        })
    }
}

/// A frame's output from its registration record and its detection half's results.
fn output<'a>(
    reg: &Registered,
    stats: FrameSummary,
    front_time: Duration,
    front: &'a FrontLine,
    grid_image: &'a Image<f32>,
) -> FrameOutput<'a> {
    let mut timings = reg.timings;
    timings.front = front_time;
    FrameOutput {
        meta: reg.meta,
        pose: reg.pose,
        front,
        stats,
        radiometry: reg.radiometry,
        n_candidates: reg.n_candidates,
        grid_image,
        timings,
    }
}
