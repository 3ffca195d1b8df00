#![allow(clippy::unwrap_used)]
//! Fiducial tracking under airframe vibration (issue 15), on simulator sequences at the
//! flight sensor size (1024²).
//!
//! **Vibration.** "±0.3° / ±3 mm" is read as the per-frame pose jitter reaching those
//! amplitudes: the simulator's jitter with σ 0.12° (each rotation axis) and σ 1.2 mm
//! (each translation axis), independent from frame to frame and clamped at 2.5 σ =
//! ±0.3° / ±3 mm. On this camera (fx 2800 px at ~3.1 m) that moves the fiducials by up to
//! ~17 px per axis around the nominal pose, and by up to ~35 px from one frame to the
//! next; the tracking windows of issue 15's report (16 px margins around the last place)
//! did not hold that.
//!
//! **What runs.** Each frame goes through the stages `Pipeline::process_frame` runs up
//! to the pose, in its order: radiometry (corrected counts), the detector's own
//! tracking (`FiducialDetector::detect`), the pose, then `set_tracks` with the three
//! quads the pose used (`reset_tracking` when there is none). The resample and the
//! front do not touch tracking and are left out to keep the test cheap.

use heapless::Vec as HVec;
use irfront_core::camera::CameraModel;
use irfront_core::fiducial::{FiducialDetector, MAX_CANDIDATES, SearchMode, TrackCounts};
use irfront_core::pose::PoseSolver;
use irfront_core::quad::Quad;
use irfront_core::radiometry::{RadiometricCalibration, Radiometry};
use irfront_core::records::PoseEstimate;
use irfront_core::transform::Pose;
use irfront_core::{Image, Rig};
use irfront_sim::{SimCamera, SimOptions};

/// Jitter sigmas (rotation °, translation mm); the simulator clamps at 2.5 σ.
const JITTER: (f64, f64) = (0.12, 1.2);

/// The stages up to the pose, with the pipeline's tracking calls.
struct FrontEnd {
    rig: Rig,
    camera: CameraModel,
    radiometry: Radiometry,
    det: FiducialDetector,
    pose: PoseSolver,
    raw: Image<u16>,
    temp: Image<f32>,
    var: Image<f32>,
    counts: Image<f32>,
    quads: HVec<Quad, MAX_CANDIDATES>,
}

impl FrontEnd {
    fn new(rig: &Rig, calib: &RadiometricCalibration) -> Self {
        let (w, h) = (rig.camera.width, rig.camera.height);
        Self {
            rig: rig.clone(),
            camera: CameraModel::from(&rig.camera),
            radiometry: Radiometry::new(calib, &rig.processing).unwrap(),
            det: FiducialDetector::new(rig, w, h).unwrap(),
            pose: PoseSolver::new(&rig.to_valid().unwrap()).unwrap(),
            raw: Image::new(w, h, 0u16),
            temp: Image::new(w, h, 0.0),
            var: Image::new(w, h, 0.0),
            counts: Image::new(w, h, 0.0),
            quads: HVec::new(),
        }
    }

    /// Renders frame `i` of `cam` and runs it: (how it was searched, the pose).
    fn frame(
        &mut self,
        cam: &mut SimCamera,
        i: usize,
    ) -> (irfront_core::fiducial::DetectStats, Option<PoseEstimate>) {
        let info = cam.render_frame(i, &mut self.raw);
        self.radiometry
            .process_with_counts(
                &self.raw,
                info.freestream_c,
                &mut self.temp,
                &mut self.var,
                &mut self.counts,
            )
            .unwrap();
        let stats = self.det.detect(&self.counts, &mut self.quads).unwrap();
        let est = self.pose.solve(&self.quads).ok();
        match &est {
            Some(e) => self.det.track_pose_corners(&e.corners_px),
            None => self.det.reset_tracking(),
        }
        (stats, est)
    }

    /// The pose of a full search of the frame last run (tracking state untouched).
    fn full_search_pose(&mut self) -> Option<PoseEstimate> {
        let mut q = HVec::new();
        self.det.detect_full(&self.counts, &mut q).unwrap();
        self.pose.solve(&q).ok()
    }

    /// Mapping error, px: the grid's corners and centre projected with `est` vs `truth`
    /// (the largest of the five).
    fn mapping_err_px(&self, est: &Pose, truth: &Pose) -> f64 {
        let g = &self.rig.grid;
        let zc = 0.5 * (g.z_min_mm + g.z_max_mm);
        let xc = 0.5 * (g.x_min_mm + g.x_max_mm);
        [
            (g.x_min_mm, g.z_min_mm),
            (g.x_max_mm, g.z_min_mm),
            (g.x_min_mm, g.z_max_mm),
            (g.x_max_mm, g.z_max_mm),
            (xc, zc),
        ]
        .iter()
        .map(|&(x, z)| {
            let p = nalgebra::Vector3::new(x, 0.0, z);
            let a = self.camera.project(est, &p).unwrap();
            let b = self.camera.project(truth, &p).unwrap();
            (a[0] - b[0]).hypot(a[1] - b[1])
        })
        .fold(0.0, f64::max)
    }
}

fn camera(frames: usize, occlude: Option<usize>, jitter: (f64, f64)) -> SimCamera {
    let opts = SimOptions {
        seed: 21,
        bursts: 1,
        frames_per_burst: frames,
        sensor_px: Some(1024),
        occlude_fiducial: occlude,
        truth_samples: 0,
        jitter: Some(jitter),
        ..SimOptions::default()
    };
    SimCamera::new("flight", opts).unwrap()
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// What one sequence did.
#[derive(Debug)]
struct Run {
    counts: TrackCounts,
    /// Frames that fell back to the full search.
    fallbacks: Vec<usize>,
    /// Fallbacks of windows at the last place with the prior reach (stateless
    /// `detect_tracked`: no motion model), on the same frames.
    static_fallbacks: usize,
    /// Largest frame-to-frame motion of a true corner (either axis), px.
    jump_px: f64,
    /// Mapping error vs truth (median, p95), px, on every `compare_every`-th frame:
    /// tracked, and a full search of the same frame.
    tracked_err: (f64, f64),
    full_err: (f64, f64),
}

/// Runs `frames` frames with jitter sigmas `jitter`; every frame must have a pose.
/// Every `compare_every`-th frame is also searched in full for the accuracy comparison;
/// `with_static` also runs the stateless windows on every frame.
fn run(jitter: (f64, f64), frames: usize, compare_every: usize, with_static: bool) -> Run {
    let mut cam = camera(frames, None, jitter);
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    let rig = cam.rig().clone();
    let mut fe = FrontEnd::new(&rig, &calib);
    let (mut tracked_err, mut full_err) = (Vec::new(), Vec::new());
    let mut fallbacks = Vec::new();
    let mut static_fallbacks = 0usize;
    let mut jump_px: f64 = 0.0;
    let mut reach_px = Vec::new();
    for i in 0..frames {
        if i > 0 {
            let (a, b) = (cam.frame_truth(i - 1).unwrap(), cam.frame_truth(i).unwrap());
            for (p, q) in a.corners_px.iter().zip(&b.corners_px) {
                jump_px = jump_px.max((p[0] - q[0]).abs().max((p[1] - q[1]).abs()));
            }
            reach_px.extend(fe.det.predictions().map(|(_, r)| r));
        }
        let prev = fe.quads.clone();
        let (stats, est) = fe.frame(&mut cam, i);
        if stats.mode == SearchMode::TrackedFallback {
            fallbacks.push(i);
        }
        if i > 0 && with_static {
            let mut q = HVec::new();
            let s = fe.det.detect_tracked(&fe.counts, &prev, &mut q).unwrap();
            static_fallbacks += usize::from(s.mode == SearchMode::TrackedFallback);
        }
        let truth = cam.true_pose(i).unwrap();
        let est = est.unwrap_or_else(|| panic!("frame {i}: no pose ({stats:?})"));
        let err = fe.mapping_err_px(&est.pose, &truth);
        assert!(err < 0.1, "frame {i}: mapping error {err} px");
        if i % compare_every == 0 {
            let full = fe.full_search_pose().unwrap();
            tracked_err.push(err);
            full_err.push(fe.mapping_err_px(&full.pose, &truth));
        }
    }
    let counts = fe.det.counts();
    let per_tracked = counts.pixels_tracked as f64 / counts.tracked.max(1) as f64;
    let per_full = counts.pixels_full as f64 / counts.full.max(1) as f64;
    let r = Run {
        counts,
        fallbacks,
        static_fallbacks,
        jump_px,
        tracked_err: (
            quantile(&mut tracked_err, 0.5),
            quantile(&mut tracked_err, 0.95),
        ),
        full_err: (quantile(&mut full_err, 0.5), quantile(&mut full_err, 0.95)),
    };
    eprintln!(
        "jitter σ {jitter:?}: {r:?}; reach min {:.1} median {:.1} px",
        quantile(&mut reach_px, 0.0),
        quantile(&mut reach_px, 0.5)
    );
    eprintln!(
        "pixels searched per frame: tracked {per_tracked:.0}, full {per_full:.0} \
         ({:.1}x fewer)",
        per_full / per_tracked
    );
    assert_eq!(r.counts.frames(), frames as u64);
    assert_eq!(r.counts.full, 1, "only the first frame is searched in full");
    // Same accuracy as a full search of the same frames (and pipeline_sim's bound).
    let ((tm, t95), (fm, f95)) = (r.tracked_err, r.full_err);
    assert!(tm <= 1.1 * fm + 0.005, "median {tm} vs full {fm}");
    assert!(t95 <= 1.1 * f95 + 0.01, "p95 {t95} vs full {f95}");
    assert!(t95 < 0.1, "p95 mapping error {t95} px");
    // Work: a tracked frame pre-filters a small fraction of the sensor.
    assert!(per_tracked * 8.0 < per_full, "{per_tracked} vs {per_full}");
    r
}

/// The vibration (±0.3° / ±3 mm): ≥ 99 % of the frames after the first are
/// found in the tracking windows, every frame has a pose, the tracked poses are as close
/// to the truth as full searches of the same frames; reports the work per frame.
#[test]
fn vibration_is_tracked_with_true_poses() {
    const FRAMES: usize = 101;
    let r = run(JITTER, FRAMES, 4, false);
    assert!(r.jump_px > 15.0, "jitter too weak to test: {r:?}");
    assert!(
        r.counts.tracked as f64 >= 0.99 * (FRAMES - 1) as f64,
        "{r:?}"
    );
}

/// Margin: 5/3 of the amplitude (σ 0.2° / 2 mm, up to ±0.5° / ±5 mm). Windows
/// that stay at the last place lose this sequence again and again; the predicted,
/// motion-sized windows lose it at most once, while they learn the motion.
#[test]
fn stronger_vibration_is_tracked_once_the_motion_is_learned() {
    const FRAMES: usize = 41;
    let r = run((0.2, 2.0), FRAMES, 4, true);
    assert!(r.static_fallbacks >= 5, "{r:?}");
    assert!(r.fallbacks.iter().all(|&i| i <= 2), "{r:?}");
    assert!(r.fallbacks.len() <= 1, "{r:?}");
}

/// A fiducial that disappears (painted over from frame 6 on) is a real loss: the
/// windows do not find it, the detector falls back to the full search, and the frame
/// has no pose rather than a wrong one; when it is back, the lock comes back.
#[test]
fn lost_fiducial_falls_back_and_gives_no_pose() {
    const FRAMES: usize = 12;
    let mut seen = camera(FRAMES, None, JITTER);
    let mut hidden = camera(FRAMES, Some(2), JITTER);
    let calib = irfront_calib::radiometric::fit_rendered(seen.plates()).unwrap();
    let rig = seen.rig().clone();
    let mut fe = FrontEnd::new(&rig, &calib);
    let mut modes = Vec::new();
    for i in 0..FRAMES {
        let occluded = (6..9).contains(&i);
        let cam = if occluded { &mut hidden } else { &mut seen };
        let (stats, est) = fe.frame(cam, i);
        modes.push(stats.mode);
        if occluded {
            assert!(est.is_none(), "frame {i}: a pose with a fiducial hidden");
        } else {
            let est = est.unwrap_or_else(|| panic!("frame {i}: no pose ({stats:?})"));
            let err = fe.mapping_err_px(&est.pose, &seen.true_pose(i).unwrap());
            assert!(err < 0.2, "frame {i}: mapping error {err} px");
        }
    }
    eprintln!("modes: {modes:?}");
    use SearchMode::{Full, Tracked, TrackedFallback};
    assert_eq!(
        modes,
        [
            Full,
            Tracked,
            Tracked,
            Tracked,
            Tracked,
            Tracked,
            TrackedFallback,
            Full,
            Full,
            Full,
            Tracked,
            Tracked
        ]
    );
}
