//! The truth-rendering simulator (crate `irfront-sim`; the aircraft build leaves it out): renders raw 14-bit IR frames of a heated wing with a
//! known transition front, seen through a known camera in a known (vibrating) pose,
//! plus calibration plates through the same sensor, and reports the truth.
//!
//! Frames are a pure function of `(scenario, options, index)`: each frame's pose
//! jitter and noise are keyed by the seed and the frame index (see [`rng`]), so they
//! render identically in any order.
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod error;
pub mod optics;
pub mod raster;
pub mod render;
pub mod rng;
pub mod rows;
pub mod scenario;
pub mod scene;
pub mod sensor;
pub mod truth;
pub mod write;

use irfront_core::camera::CameraModel;
use irfront_core::grid::Grid;
use irfront_core::radiometry::BadPixel;
use irfront_core::transform::Pose;
use irfront_core::{Image, Rig};
use nalgebra::Vector3;

pub use error::SimError;
pub use scenario::{Scenario, ScenarioKind};
pub use truth::{BurstTruth, FrameTruth, SampleTruth, Truth};
pub use write::write_bundle;

use optics::{RayLattice, Viewer};
use raster::{Bounds, WallRaster};
use render::{FidGeom, FrameRender, dense_pattern, project_corners};
use rng::Stream;
use scene::BurstScene;
use sensor::{CURVE, Sensor};

/// Plate temperatures of the calibration, °C.
pub const PLATE_TEMPS_C: [f64; 3] = [-20.0, 10.0, 40.0];
/// Frames per calibration plate.
pub const PLATE_FRAMES: usize = 10;
/// Frame interval within a burst, s.
pub const FRAME_DT_S: f64 = 0.1;
/// Time between burst starts, s.
pub const BURST_DT_S: f64 = 60.0;

/// Per-frame facts a live simulated camera reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimFrameInfo {
    /// Acquisition time, s.
    pub t_s: f64,
    /// Burst number.
    pub burst: i64,
    /// Freestream temperature, °C.
    pub freestream_c: f64,
}

impl SimFrameInfo {
    /// The pipeline's metadata for this frame, as frame number `index`.
    pub fn meta(&self, index: usize) -> irfront_core::pipeline::FrameMeta {
        irfront_core::pipeline::FrameMeta {
            index: index as u64,
            t_s: self.t_s,
            burst: self.burst,
            freestream_c: self.freestream_c,
        }
    }
}

/// Options of a simulated flight.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// RNG seed.
    pub seed: u64,
    /// Bursts.
    pub bursts: usize,
    /// Frames per burst.
    pub frames_per_burst: usize,
    /// Sensor size override (square), scaling the intrinsics; `None` keeps the scenario's.
    pub sensor_px: Option<usize>,
    /// Fiducial (0, 1 or 2) hidden under a cold painted patch in every frame.
    pub occlude_fiducial: Option<usize>,
    /// True-temperature sample pixels recorded per rendered frame (0: none).
    pub truth_samples: usize,
    /// Heating set for this contrast-to-noise ratio (front step / NETD, the step as
    /// [`BurstScene::contrast_k`] measures it); `None` keeps the scenario's heating.
    pub cnr: Option<f64>,
    /// The wing's nuisances; `None` keeps the scenario's.
    pub nuisance: Option<scenario::Nuisance>,
    /// Vibration jitter sigmas `(rotation °, translation mm)`, each clamped at 2.5 σ;
    /// `None` keeps the scenario's ([`Scenario::jitter_rot_deg`], [`Scenario::jitter_t_mm`]).
    pub jitter: Option<(f64, f64)>,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            bursts: 3,
            frames_per_burst: 20,
            sensor_px: None,
            occlude_fiducial: None,
            truth_samples: 256,
            cnr: None,
            nuisance: None,
            jitter: None,
        }
    }
}

/// A simulated camera: renders raw frames of a scenario on demand.
#[derive(Debug)]
pub struct SimCamera {
    rig: Rig,
    opts: SimOptions,
    scenario: Scenario,
    cam: CameraModel,
    lattice: RayLattice,
    sensor: Sensor,
    scenes: Vec<BurstScene>,
    raster: WallRaster,
    poses: Vec<Pose>,
    dense: Vec<[f64; 2]>,
    ideal: Vec<f32>,
    sample_px: Vec<(usize, usize)>,
    truth: Truth,
    parallel: bool,
}

fn jitter_pose(sc: &Scenario, seed: u64, index: usize) -> Pose {
    let g = |k: u64, sigma: f64| {
        (sigma * rng::normal(seed, Stream::Jitter, index as u64, k))
            .clamp(-2.5 * sigma, 2.5 * sigma)
    };
    let r = sc.jitter_rot_deg.to_radians();
    let jr = Vector3::new(g(0, r), g(1, r), g(2, r));
    let jt = Vector3::new(
        g(3, sc.jitter_t_mm),
        g(4, sc.jitter_t_mm),
        g(5, sc.jitter_t_mm),
    );
    let rj = nalgebra::Rotation3::new(jr).into_inner();
    let n = &sc.nominal;
    Pose::from_rt(&(rj * n.rotation()), rj * n.t + jt)
}

/// The visible part of the model under the nominal pose, padded, and a raster pitch
/// matched to the pixel footprint.
fn raster_layout(sc: &Scenario, cam: &CameraModel, lattice: &RayLattice) -> (Bounds, f64) {
    let v = Viewer {
        centre: sc.nominal.camera_centre(),
        rt: sc.nominal.rotation().transpose(),
    };
    let mut b = [f64::MAX, f64::MIN, f64::MAX, f64::MIN];
    let step = (cam.width / 64).max(1);
    let (w, h) = (cam.width as f64, cam.height as f64);
    let mut js: Vec<usize> = (0..cam.height).step_by(step).collect();
    js.push(cam.height - 1);
    let mut is: Vec<usize> = (0..cam.width).step_by(step).collect();
    is.push(cam.width - 1);
    for &j in &js {
        for &i in &is {
            let (u, vv) = (
                i as f64 - 0.5 + i as f64 / (w - 1.0),
                j as f64 - 0.5 + j as f64 / (h - 1.0),
            );
            if let Some(p) = v.hit(lattice.ray(u, vv), &sc.surface) {
                b = [
                    b[0].min(p[0]),
                    b[1].max(p[0]),
                    b[2].min(p[2]),
                    b[3].max(p[2]),
                ];
            }
        }
    }
    let m = &sc.rig.model;
    let le = [sc.rig.le_x(-sc.half_span_mm), sc.rig.le_x(sc.half_span_mm)];
    let pad = 40.0;
    let bounds = [
        (b[0] - pad).max(le[0].min(le[1]) - pad),
        (b[1] + pad).min(le[0].max(le[1]) + m.chord_mm + pad),
        (b[2] - pad).max(-sc.half_span_mm - pad),
        (b[3] + pad).min(sc.half_span_mm + pad),
    ];
    // Footprint of one pixel at the image centre.
    let (cu, cv) = (cam.cx, cam.cy);
    let p0 = v.hit(lattice.ray(cu, cv), &sc.surface);
    let p1 = v.hit(lattice.ray(cu + 1.0, cv), &sc.surface);
    let mm_px = match (p0, p1) {
        (Some(a), Some(b)) => {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        }
        _ => 1.0,
    };
    (bounds, (mm_px / 2.0).clamp(0.5, 1.6))
}

impl SimCamera {
    /// A camera for scenario `name` (`flight`, `tunnel`, `bugstrike`, `weak-heating`, `ts`).
    pub fn new(name: &str, opts: SimOptions) -> Result<Self, SimError> {
        let kind = ScenarioKind::from_name(name)?;
        if opts.bursts == 0 || opts.frames_per_burst == 0 {
            return Err(SimError::InvalidOption {
                name: "bursts/frames-per-burst",
                reason: "must both be at least 1".into(),
            });
        }
        if let Some(i) = opts.occlude_fiducial
            && i > 2
        {
            return Err(SimError::InvalidOption {
                name: "occlude-fiducial",
                reason: format!("fiducial {i} does not exist (0, 1 or 2)"),
            });
        }
        let mut scenario = Scenario::new(kind, opts.sensor_px)?;
        if let Some(n) = opts.nuisance {
            scenario.nuisance = n;
        }
        if let Some((rot_deg, t_mm)) = opts.jitter {
            if !(rot_deg >= 0.0 && t_mm >= 0.0 && rot_deg.is_finite() && t_mm.is_finite()) {
                return Err(SimError::InvalidOption {
                    name: "jitter",
                    reason: format!("sigmas {rot_deg}° / {t_mm} mm must be finite and >= 0"),
                });
            }
            scenario.jitter_rot_deg = rot_deg;
            scenario.jitter_t_mm = t_mm;
        }
        if let Some(cnr) = opts.cnr {
            scenario.set_cnr(cnr, opts.seed)?;
        }
        let rig = scenario.rig.clone();
        let cam = CameraModel::from(&rig.camera);
        let lattice = RayLattice::new(&cam);
        let sensor = Sensor::new(cam.width, cam.height, opts.seed, scenario.netd_k);
        let grid = Grid::from(&rig.grid);
        check_fiducials_clear_of_grid(&rig)?;
        let scenes: Vec<BurstScene> = (0..opts.bursts)
            .map(|b| BurstScene::new(&scenario, opts.seed, b))
            .collect();
        let n = opts.bursts * opts.frames_per_burst;
        let poses: Vec<Pose> = (0..n)
            .map(|i| jitter_pose(&scenario, opts.seed, i))
            .collect();
        let mut frames = Vec::with_capacity(n);
        for (i, pose) in poses.iter().enumerate() {
            let corners = project_corners(&cam, pose, &scenario);
            if let Some(c) = corners.iter().find(|c| !cam.contains(**c, 2.0)) {
                return Err(SimError::Geometry(format!(
                    "frame {i}: fiducial corner {c:?} is not on the {}x{} sensor",
                    cam.width, cam.height
                )));
            }
            let b = i / opts.frames_per_burst;
            frames.push(FrameTruth {
                index: i,
                burst: b as i64,
                t_s: frame_time(i, opts.frames_per_burst),
                freestream_c: scenes[b].freestream_c,
                rvec: pose.rvec.into(),
                t: pose.t.into(),
                corners_px: corners.to_vec(),
                samples: Vec::with_capacity(opts.truth_samples),
            });
        }
        let m = &rig.model;
        let bursts = scenes
            .iter()
            .map(|s| truth::burst_truth(s, &scenario))
            .collect();
        let bad_pixels = sensor
            .bad()
            .iter()
            .enumerate()
            .filter(|(_, b)| **b != BadPixel::Good)
            .map(|(i, b)| truth::BadPixelTruth {
                u: i % cam.width,
                v: i / cam.width,
                kind: truth::bad_name(*b).into(),
            })
            .collect();
        let mut srng = rng::Rng::new(opts.seed, Stream::Samples, 0);
        let sample_px = (0..opts.truth_samples)
            .map(|_| {
                let u = (srng.uniform() * cam.width as f64) as usize;
                let v = (srng.uniform() * cam.height as f64) as usize;
                (u.min(cam.width - 1), v.min(cam.height - 1))
            })
            .collect();
        let mut visible = [true; 3];
        if let Some(i) = opts.occlude_fiducial {
            visible[i] = false;
        }
        let truth = Truth {
            scenario: kind.name().into(),
            seed: opts.seed,
            width: cam.width,
            height: cam.height,
            chord_mm: m.chord_mm,
            grid_z_mm: (0..grid.height).map(|i| grid.z(i)).collect(),
            fiducial_visible: visible,
            sensor: truth::SensorTruth {
                r: CURVE.r,
                b: CURVE.b,
                f: CURVE.f,
                o: CURVE.o,
                netd_k: scenario.netd_k,
            },
            bursts,
            frames,
            bad_pixels,
        };
        let (bounds, pitch) = raster_layout(&scenario, &cam, &lattice);
        let raster = WallRaster::new(bounds, pitch, scenario.nuisance.conduction_mm);
        Ok(Self {
            rig,
            ideal: vec![0f32; cam.width * cam.height],
            opts,
            scenario,
            cam,
            lattice,
            sensor,
            scenes,
            raster,
            poses,
            dense: dense_pattern(),
            sample_px,
            truth,
            parallel: true,
        })
    }

    /// Renders rows on rayon's pool (`true`, the default) or serially (`false`: no
    /// allocation at all in [`Self::render_frame`] after the first frame of each
    /// burst's raster; the output is bit-identical either way).
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }

    /// The scenario's rig.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The scenario (rig plus scene physics).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The options it was built with.
    pub fn options(&self) -> &SimOptions {
        &self.opts
    }

    /// The simulated sensor (fixed-pattern non-uniformity and bad-pixel map).
    pub fn sensor(&self) -> &Sensor {
        &self.sensor
    }

    /// Everything true about the flight. Frame samples are filled as frames render.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The truth of frame `index`.
    pub fn frame_truth(&self, index: usize) -> Option<&FrameTruth> {
        self.truth.frames.get(index)
    }

    /// The truth of burst `burst`.
    pub fn burst_truth(&self, burst: usize) -> Option<&BurstTruth> {
        self.truth.bursts.get(burst)
    }

    /// The true pose of frame `index` (model → camera).
    pub fn true_pose(&self, index: usize) -> Option<Pose> {
        self.poses.get(index).copied()
    }

    /// The noise-free, array-average counts of the last rendered frame (row-major):
    /// the image before the sensor's non-uniformity, bad pixels and noise.
    pub fn ideal_counts(&self) -> &[f32] {
        &self.ideal
    }

    /// The wall's ideal counts at model (x, z) in the burst last rendered (the field
    /// under the fiducials too; for coverage checks).
    pub fn wall_counts_at(&self, x: f64, z: f64) -> f64 {
        self.raster.counts(x, z)
    }

    /// Where the centre ray of pixel position (u, v) meets the model under the true
    /// pose of frame `index`: model (X, Y, Z), mm.
    pub fn model_point(&self, index: usize, u: f64, v: f64) -> Option<[f64; 3]> {
        let pose = self.poses.get(index)?;
        let viewer = Viewer {
            centre: pose.camera_centre(),
            rt: pose.rotation().transpose(),
        };
        viewer.hit(self.lattice.ray(u, v), &self.scenario.surface)
    }

    /// The last rendered frame's ideal counts as a `u16` image scaled by `scale`
    /// (for previews).
    pub fn ideal_image(&self, scale: f32) -> Image<u16> {
        let (w, h) = (self.cam.width, self.cam.height);
        let data = self
            .ideal
            .iter()
            .map(|v| (v * scale).round().clamp(0.0, 65535.0) as u16)
            .collect();
        Image::from_vec(w, h, data).unwrap_or_else(|_| Image::new(w, h, 0))
    }

    /// Total frames in the flight.
    pub fn n_frames(&self) -> usize {
        self.opts.bursts * self.opts.frames_per_burst
    }

    /// Bytes of memory the camera holds (lattice, raster, sensor maps, scratch).
    pub fn scratch_bytes(&self) -> usize {
        self.lattice.bytes()
            + self.raster.bytes()
            + self.ideal.len() * 4
            + self.cam.width * self.cam.height * 10
    }

    /// Calibration plates rendered through the same sensor: (temp °C, frames).
    pub fn plates(&mut self) -> Vec<(f64, Vec<Image<u16>>)> {
        let (w, h) = (self.cam.width, self.cam.height);
        let parallel = self.parallel;
        PLATE_TEMPS_C
            .iter()
            .enumerate()
            .map(|(p, &t)| {
                self.ideal.fill(CURVE.counts(t + 273.15) as f32);
                let frames = (0..PLATE_FRAMES)
                    .map(|k| {
                        let mut img = Image::new(w, h, 0u16);
                        self.sensor.expose(
                            &self.ideal,
                            Stream::PlateNoise,
                            (p * 1000 + k) as u64,
                            &mut img,
                            parallel,
                        );
                        img
                    })
                    .collect();
                (t, frames)
            })
            .collect()
    }

    /// Renders frame `index` into `dst` (sensor-sized; a wrong-sized `dst` is replaced).
    /// Indices past [`Self::n_frames`] keep flying: the scene cycles through the bursts,
    /// the pose jitter and the noise stay those of the index.
    pub fn render_frame(&mut self, index: usize, dst: &mut Image<u16>) -> SimFrameInfo {
        let (w, h) = (self.cam.width, self.cam.height);
        if dst.size() != (w, h) {
            *dst = Image::new(w, h, 0);
        }
        let fpb = self.opts.frames_per_burst;
        let b = (index / fpb) % self.opts.bursts;
        let scene = &self.scenes[b];
        if self.raster.burst != b {
            self.raster.rebuild(scene, self.parallel);
        }
        let pose = match self.poses.get(index) {
            Some(p) => *p,
            None => jitter_pose(&self.scenario, self.opts.seed, index),
        };
        let corners = project_corners(&self.cam, &pose, &self.scenario);
        let fid = |i: usize| {
            let c = [
                corners[4 * i],
                corners[4 * i + 1],
                corners[4 * i + 2],
                corners[4 * i + 3],
            ];
            FidGeom::new(
                &self.rig.fiducial[i].corners_mm,
                &pose,
                c,
                self.opts.occlude_fiducial == Some(i),
            )
        };
        let fids = [fid(0), fid(1), fid(2)];
        let fr = FrameRender::new(
            &self.lattice,
            &pose,
            &self.scenario,
            &self.raster,
            fids,
            scene.freestream_c,
            &self.dense,
        );
        fr.render(w, &mut self.ideal, self.parallel);
        self.sensor.expose(
            &self.ideal,
            Stream::FrameNoise,
            index as u64,
            dst,
            self.parallel,
        );
        if let Some(ft) = self.truth.frames.get_mut(index) {
            ft.samples.clear();
            for &(u, v) in &self.sample_px {
                let (region, xz, t) = fr.probe(u as f64, v as f64);
                ft.samples.push(SampleTruth {
                    u,
                    v,
                    region,
                    xz_mm: xz,
                    t_center_c: t,
                    t_pixel_c: CURVE.temperature_k(self.ideal[v * w + u] as f64) - 273.15,
                });
            }
        }
        SimFrameInfo {
            t_s: frame_time(index, fpb),
            burst: (index / fpb) as i64,
            freestream_c: scene.freestream_c,
        }
    }
}

/// Acquisition time of frame `index`, s.
pub fn frame_time(index: usize, frames_per_burst: usize) -> f64 {
    let b = index / frames_per_burst;
    let k = index % frames_per_burst;
    100.0 + b as f64 * BURST_DT_S + k as f64 * FRAME_DT_S
}

fn check_fiducials_clear_of_grid(rig: &Rig) -> Result<(), SimError> {
    let g = &rig.grid;
    for (i, f) in rig.fiducial.iter().enumerate() {
        let (mut x0, mut x1, mut z0, mut z1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for c in &f.corners_mm {
            x0 = x0.min(c[0]);
            x1 = x1.max(c[0]);
            z0 = z0.min(c[2]);
            z1 = z1.max(c[2]);
        }
        if x1 > g.x_min_mm && x0 < g.x_max_mm && z1 > g.z_min_mm && z0 < g.z_max_mm {
            return Err(SimError::Geometry(format!(
                "fiducial {i} overlaps the grid"
            )));
        }
    }
    Ok(())
}
