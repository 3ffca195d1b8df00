//! (a) The whole pipeline: per-stage times from `FrameOutput::timings`, end-to-end
//! per frame and `finish_burst`, plus the accuracy figures of the same frames.

use std::time::{Duration, Instant};

use irfront_core::camera::CameraModel;
use irfront_core::pipeline::{FrameMeta, Pipeline};
use nalgebra::Vector3;
use serde::Serialize;

use super::data::BenchData;
use super::error::BenchError;
use super::stats::{Timing, median};

/// Pipeline timings at one thread count.
#[derive(Debug, Clone, Serialize)]
pub struct PipelineTimings {
    /// Rayon threads.
    pub threads: usize,
    /// Counts → °C and variation.
    pub radiometry: Timing,
    /// Fiducial detection (tracked after the lock).
    pub fiducials: Timing,
    /// Identification and PnP.
    pub pose: Timing,
    /// Grid map build and Lanczos remap.
    pub resample: Timing,
    /// Front detection and per-frame statistics.
    pub front: Timing,
    /// `process_frame` end to end, measured around the call.
    pub frame_total: Timing,
    /// The interval per frame of the overlapped pipeline (`push_frame`: a frame's
    /// registration alongside the detection of the frame before, as the runtime runs
    /// frames when they wait), measured around each call that finishes a frame: what
    /// a frame costs at a sustained rate. Its latency is one call more.
    pub frame_overlapped: Timing,
    /// `finish_burst` (one sample per run: one burst is timed).
    pub finish_burst: Timing,
}

/// Accuracy of the pipeline on the timed frames, against the simulator's truth.
#[derive(Debug, Clone, Serialize)]
pub struct Accuracy {
    /// Frames timed.
    pub frames: usize,
    /// Frames with a pose.
    pub frames_posed: usize,
    /// RMS of the 12 detected fiducial corners vs their true projections, over all
    /// posed frames, px.
    pub corner_rms_px: f64,
    /// Median over frames and probe points of |projection with the estimated pose −
    /// projection with the true pose| (grid corners and centre), px.
    pub pose_mapping_median_px: f64,
    /// Largest such mapping error, px.
    pub pose_mapping_max_px: f64,
    /// Median over frames of the per-frame median |front x − true x|, mm.
    pub front_median_abs_err_mm: f64,
    /// Largest per-frame median |front x − true x|, mm.
    pub front_worst_frame_err_mm: f64,
    /// Fraction of judged rows where a front was found.
    pub rows_decided: f64,
    /// Burst dominant x/c found.
    pub dominant_xc: f64,
    /// True dominant x/c.
    pub true_dominant_xc: f64,
    /// Found − true dominant x/c.
    pub dominant_xc_err: f64,
}

/// Runs `warmup` untimed frames and `finish_burst`, then the timed burst, in the
/// current rayon pool.
pub fn run_pipeline(
    data: &BenchData,
    threads: usize,
    warmup: usize,
) -> Result<(PipelineTimings, Accuracy), BenchError> {
    let mut pipe = Pipeline::new(&data.rig.to_valid()?, &data.calib)?;
    let meta = |i: usize| {
        let f = data.infos[i];
        FrameMeta {
            index: i as u64,
            t_s: f.t_s,
            burst: f.burst,
            freestream_c: f.freestream_c,
        }
    };
    for i in 0..warmup.min(data.frames.len()) {
        pipe.process_frame(&data.frames[i], meta(i))?;
    }
    pipe.finish_burst();

    let camera = CameraModel::from(&data.rig.camera);
    let grid = pipe.grid();
    let probes = [
        (0, 0),
        (grid.width - 1, 0),
        (grid.width / 2, grid.height / 2),
        (0, grid.height - 1),
        (grid.width - 1, grid.height - 1),
    ];
    let n = data.frames.len();
    let mut st: [Vec<Duration>; 6] = Default::default();
    let (mut corner_sq, mut corner_n, mut posed) = (0.0, 0usize, 0usize);
    let mut map_errs = Vec::new();
    let mut frame_front_errs = Vec::new();
    let (mut decided, mut eligible) = (0usize, 0usize);
    for i in 0..n {
        let t = Instant::now();
        let o = pipe.process_frame(&data.frames[i], meta(i))?;
        let total = t.elapsed();
        let tm = o.timings;
        for (v, d) in st.iter_mut().zip([
            tm.radiometry,
            tm.fiducials,
            tm.pose,
            tm.resample,
            tm.front,
            total,
        ]) {
            v.push(d);
        }
        if let Ok(est) = &o.pose {
            posed += 1;
            for (a, b) in est.corners_px.iter().zip(&data.true_corners[i]) {
                if b[0].is_finite() {
                    corner_sq += (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
                    corner_n += 1;
                }
            }
            if let Some(tp) = &data.true_poses[i] {
                for &(j, r) in &probes {
                    let p = Vector3::new(grid.x(j), 0.0, grid.z(r));
                    if let (Some(a), Some(b)) =
                        (camera.project(&est.pose, &p), camera.project(tp, &p))
                    {
                        map_errs.push(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
                    }
                }
            }
        }
        let mut errs = Vec::new();
        for (x, t) in o.front.x_mm.iter().zip(&data.true_front_x_mm) {
            if let Some(tx) = t {
                eligible += 1;
                if x.is_finite() {
                    decided += 1;
                    errs.push((*x as f64 - tx).abs());
                }
            }
        }
        frame_front_errs.push(median(&errs));
    }
    let t = Instant::now();
    let dominant = pipe
        .finish_burst()
        .map_or(f64::NAN, |p| p.summary.dominant_xc);
    let finish = t.elapsed();

    // The same frames again, overlapped, as a second burst.
    let mut overlapped = Vec::with_capacity(n);
    for i in 0..n {
        let t = Instant::now();
        let p = pipe.push_frame(&data.frames[i], meta(i));
        let d = t.elapsed();
        p.registered?;
        if let Some(prev) = p.previous {
            prev.map_err(|(_, e)| e)?;
            overlapped.push(d);
        }
    }
    if let Some(r) = pipe.flush() {
        r.map_err(|(_, e)| e)?;
    }
    pipe.finish_burst();

    let truth = data.true_dominant_xc.unwrap_or(f64::NAN);
    let acc = Accuracy {
        frames: n,
        frames_posed: posed,
        corner_rms_px: (corner_sq / corner_n.max(1) as f64).sqrt(),
        pose_mapping_median_px: median(&map_errs),
        pose_mapping_max_px: map_errs.iter().copied().fold(f64::NAN, f64::max),
        front_median_abs_err_mm: median(&frame_front_errs),
        front_worst_frame_err_mm: frame_front_errs.iter().copied().fold(f64::NAN, f64::max),
        rows_decided: decided as f64 / eligible.max(1) as f64,
        dominant_xc: dominant,
        true_dominant_xc: truth,
        dominant_xc_err: dominant - truth,
    };
    let timings = PipelineTimings {
        threads,
        radiometry: Timing::from_durations(&st[0]),
        fiducials: Timing::from_durations(&st[1]),
        pose: Timing::from_durations(&st[2]),
        resample: Timing::from_durations(&st[3]),
        front: Timing::from_durations(&st[4]),
        frame_total: Timing::from_durations(&st[5]),
        frame_overlapped: Timing::from_durations(&overlapped),
        finish_burst: Timing::from_durations(&[finish]),
    };
    Ok((timings, acc))
}
