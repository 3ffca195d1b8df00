//! The benchmark's input data: simulator frames, the fitted radiometric calibration
//! and the simulator's truth, rendered once and shared by every measurement.

use std::time::Instant;

use irfront_core::radiometry::RadiometricCalibration;
use irfront_core::transform::Pose;
use irfront_core::{Image, Rig};

use super::BenchConfig;
use super::error::BenchError;
use crate::sim::{SimCamera, SimFrameInfo, SimOptions};

/// Default number of frames processed (untimed) before the timed pass so that the pipeline's one-time
/// builds (front low-pass, human-image stage) and the fiducial lock are done.
pub const WARMUP_FRAMES: usize = 3;

/// Everything the measurements run on.
#[derive(Debug)]
pub struct BenchData {
    /// The simulated rig.
    pub rig: Rig,
    /// Calibration fitted from the simulated plates.
    pub calib: RadiometricCalibration,
    /// Raw frames, in acquisition order (one burst).
    pub frames: Vec<Image<u16>>,
    /// What the simulated camera reported per frame.
    pub infos: Vec<SimFrameInfo>,
    /// True fiducial corners per frame (rig order), px.
    pub true_corners: Vec<[[f64; 2]; 12]>,
    /// True pose per frame.
    pub true_poses: Vec<Option<Pose>>,
    /// True front x per grid row (`None`: not judged), mm.
    pub true_front_x_mm: Vec<Option<f64>>,
    /// True dominant x/c of the burst.
    pub true_dominant_xc: Option<f64>,
    /// Wall time of rendering the frames, ms.
    pub render_ms: f64,
    /// Wall time of rendering the plates and fitting the calibration, ms.
    pub calib_ms: f64,
}

impl BenchData {
    /// Renders `cfg.frames` frames of `cfg.scenario` (one burst) and fits the calibration.
    pub fn render(cfg: &BenchConfig) -> Result<Self, BenchError> {
        let opts = SimOptions {
            seed: cfg.seed,
            bursts: 1,
            frames_per_burst: cfg.frames,
            sensor_px: Some(cfg.sensor_px),
            ..SimOptions::default()
        };
        let mut cam = SimCamera::new(&cfg.scenario, opts)?;
        let rig = cam.rig().clone();
        let t = Instant::now();
        let calib = irfront_calib::radiometric::fit_rendered(cam.plates())?;
        let calib_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let n = cam.n_frames();
        let (mut frames, mut infos) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut true_corners, mut true_poses) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            let mut raw = Image::new(rig.camera.width, rig.camera.height, 0u16);
            infos.push(cam.render_frame(i, &mut raw));
            frames.push(raw);
            let mut c = [[f64::NAN; 2]; 12];
            if let Some(ft) = cam.frame_truth(i) {
                for (d, s) in c.iter_mut().zip(&ft.corners_px) {
                    *d = *s;
                }
            }
            true_corners.push(c);
            true_poses.push(cam.true_pose(i));
        }
        let render_ms = t.elapsed().as_secs_f64() * 1e3;
        let bt = infos
            .first()
            .and_then(|f| cam.burst_truth(f.burst as usize));
        Ok(Self {
            true_front_x_mm: bt.map(|b| b.front_x_mm.clone()).unwrap_or_default(),
            true_dominant_xc: bt.and_then(|b| b.dominant_xc),
            rig,
            calib,
            frames,
            infos,
            true_corners,
            true_poses,
            render_ms,
            calib_ms,
        })
    }
}
