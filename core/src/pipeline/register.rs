//! The registration half of a frame: everything that reads the sensor image. Radiometry
//! (counts → °C and the local variation), fiducial detection on the corrected counts,
//! identification and PnP, the grid map and the Lanczos remap onto the model grid (each
//! finished grid row added to the open burst's sums), the super-resolver's remap, and
//! the frame's NETD probe (it needs the frame's own map, which the next frame rebuilds).
//!
//! What the detection half needs of the frame travels in a [`Registered`] and in the
//! frame's two planes (temperature, grid image), which the pipeline double-buffers so
//! the next frame can be registered while this one's front is detected
//! ([`super::Pipeline::push_frame`]).

use std::time::Instant;

use heapless::Vec as HVec;

use crate::CoreError;
use crate::burst::{BurstAverager, SuperResolver};
use crate::camera::CameraModel;
use crate::fiducial::{FiducialDetector, MAX_CANDIDATES};
use crate::front::FrontDetector;
use crate::grid::Grid;
use crate::image::Image;
use crate::pose::PoseSolver;
use crate::quad::Quad;
use crate::radiometry::{RadiometricCalibration, Radiometry, RadiometryStats};
use crate::records::{NoPoseReason, PoseEstimate};
use crate::resample::{GridMap, Lanczos};
use crate::rig::ValidRig;
use crate::stats::NetdProbe;
use crate::surface::Surface;

use super::{FrameMeta, StageTimings};

/// What the registration half of a frame hands to its detection half (besides the
/// frame's temperature and grid-image planes).
#[derive(Debug, Clone, Copy)]
pub(super) struct Registered {
    /// The frame's metadata.
    pub meta: FrameMeta,
    /// The pose, or why there is none.
    pub pose: Result<PoseEstimate, NoPoseReason>,
    /// Radiometry figures.
    pub radiometry: RadiometryStats,
    /// Fiducial candidates found.
    pub n_candidates: usize,
    /// Time per stage so far (`front` is the detection half's).
    pub timings: StageTimings,
    /// The frame's NETD ([`NetdProbe::measure`]; `None` without a pose or samples).
    pub netd: Option<f64>,
    /// Whether this is the first frame of its burst (the detection half then resets
    /// the burst's statistics).
    pub opens_burst: bool,
    /// The front low-pass σ the sensor-pixel footprint asks for, grid px: set once, at
    /// the first posed frame (the detection half widens its low-pass if needed).
    pub footprint_sigma: Option<f64>,
}

/// What both halves read and neither writes: the rig, its grid, camera and surface.
#[derive(Debug)]
pub(super) struct Context {
    /// The rig.
    pub rig: ValidRig,
    /// The output grid.
    pub grid: Grid,
    /// The camera model.
    pub camera: CameraModel,
    /// The model surface.
    pub surface: Surface,
}

impl Context {
    /// The context of `rig`.
    pub(super) fn new(rig: &ValidRig) -> Self {
        Self {
            rig: rig.clone(),
            grid: Grid::from(&rig.grid),
            camera: CameraModel::from(&rig.camera),
            surface: Surface::from_spec(rig.model.surface.as_ref()),
        }
    }
}

/// The stages and buffers of the registration half.
#[derive(Debug)]
pub(super) struct Registration {
    radiometry: Radiometry,
    pub(super) fiducials: FiducialDetector,
    pose: PoseSolver,
    map: GridMap,
    lanczos: Lanczos,
    netd: NetdProbe,
    /// The open burst's sums (the remap adds every grid row as it finishes it).
    pub(super) averager: BurstAverager,
    /// The super-resolver and its average image (`superres_factor` > 0).
    pub(super) superres: Option<(SuperResolver, Image<f32>)>,
    var: Image<f32>,
    counts: Image<f32>,
    quads: HVec<Quad, MAX_CANDIDATES>,
    /// Grid pixels per sensor pixel of the last posed frame (for the human image).
    pub(super) last_scale: Option<f64>,
    /// Whether the footprint σ has been asked for (once, at the first posed frame).
    footprint_asked: bool,
}

impl Registration {
    /// Builds the stages for `rig` and `calib` (sizes checked by the caller).
    pub(super) fn new(ctx: &Context, calib: &RadiometricCalibration) -> Result<Self, CoreError> {
        let (rig, grid) = (&ctx.rig, ctx.grid);
        let (w, h) = (rig.camera.width, rig.camera.height);
        Ok(Self {
            radiometry: Radiometry::new(calib, &rig.processing)?,
            fiducials: FiducialDetector::new(rig, w, h)?,
            pose: PoseSolver::new(rig)?,
            map: GridMap::new(rig),
            lanczos: Lanczos::new(rig.processing.lanczos_a)?,
            netd: NetdProbe::new(grid),
            averager: BurstAverager::new(grid.width, grid.height),
            superres: match rig.processing.superres_factor {
                0 => None,
                f => {
                    let sr = SuperResolver::new(rig, f)?;
                    let g = sr.grid();
                    Some((sr, Image::new(g.width, g.height, f32::NAN)))
                }
            },
            var: Image::new(w, h, 0.0),
            counts: Image::new(w, h, 0.0),
            quads: HVec::new(),
            last_scale: None,
            footprint_asked: false,
        })
    }

    /// Opens a new burst: empties the sums.
    pub(super) fn reset_burst(&mut self) {
        self.averager.reset();
        if let Some((sr, _)) = self.superres.as_mut() {
            sr.reset();
        }
    }

    /// Registers `raw`: its temperature into `temp`, its % variation on the grid into
    /// `grid_img` (all NaN without a pose), the grid rows into the burst's sums.
    /// Allocation-free.
    pub(super) fn run(
        &mut self,
        raw: &Image<u16>,
        meta: FrameMeta,
        opens_burst: bool,
        ctx: &Context,
        temp: &mut Image<f32>,
        grid_img: &mut Image<f32>,
    ) -> Result<Registered, CoreError> {
        let mut timings = StageTimings::default();
        let t = Instant::now();
        let radiometry = self.radiometry.process_with_counts(
            raw,
            meta.freestream_c,
            temp,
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

        let (mut netd, mut footprint_sigma) = (None, None);
        match &pose {
            Ok(est) => {
                // Track the three fiducials the pose actually used.
                self.fiducials.track_pose_corners(&est.corners_px);

                let t = Instant::now();
                self.map.build_interpolated(
                    &ctx.camera,
                    &est.pose,
                    &ctx.surface,
                    crate::resample::MAP_TOL_PX,
                );
                // The grid rows enter the burst sums as the remap finishes them.
                self.lanczos.remap_accumulate(
                    &self.var,
                    &self.map,
                    grid_img,
                    &mut self.averager,
                )?;
                if let Some(s) = self.map.grid_px_per_sensor_px() {
                    self.last_scale = Some(s);
                    if !self.footprint_asked {
                        // Once (see the pipeline's module docs): the front low-pass must
                        // also cover the sensor-pixel footprint on the grid.
                        self.footprint_asked = true;
                        footprint_sigma = Some(FrontDetector::sigma_for_footprint(&ctx.rig, s));
                    }
                }
                netd = self.netd.measure(temp, &self.map);
                timings.resample = t.elapsed();
                if let Some((sr, _)) = self.superres.as_mut() {
                    let t = Instant::now();
                    sr.add_frame(&self.var, &ctx.camera, &est.pose, &ctx.surface)?;
                    timings.superres = t.elapsed();
                }
            }
            Err(_) => {
                self.fiducials.reset_tracking();
                grid_img.fill(f32::NAN);
            }
        }
        Ok(Registered {
            meta,
            pose,
            radiometry,
            n_candidates: self.quads.len(),
            timings,
            netd,
            opens_burst,
            footprint_sigma,
        })
    }
}
