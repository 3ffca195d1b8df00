//! The benchmark harness behind `irfront-bench`: one run renders simulator frames,
//! fits the calibration from the simulated plates, then times (median and p90 of
//! `std::time::Instant` wall time per call, after warm-up) at every requested rayon
//! thread count (a dedicated `rayon::ThreadPool` each):
//!
//! - (a) [`pipeline`]: every stage of `Pipeline::process_frame` (its own
//!   `FrameOutput::timings`), the frame end to end, and `finish_burst`;
//! - (b) [`kernels`]: each kernel and stage alone on the same frames;
//! - (c) [`opencv`]: the OpenCV equivalents on the same data, through
//!   `tools/bench/opencv_side_by_side.py`;
//!
//! and reports the accuracy of the same frames against the simulator's truth.
//! [`table`] formats the one comparison table.
//!
//! (d) [`e2e`] times the whole `irfront replay` (reading, pipeline, MCAP writing) and
//! an OpenCV chain of the same method on a vibrating flight bundle, each per frame by
//! [`difference`] of two run lengths, on the [`machine`] it names; [`targets`] reads
//! issue 15's targets off both parts.

pub mod data;
pub mod difference;
pub mod e2e;
pub mod error;
pub mod kernels;
pub mod machine;
pub mod npy;
pub mod opencv;
pub mod pipeline;
pub mod stats;
pub mod table;
pub mod targets;

use std::path::PathBuf;

use serde::Serialize;

pub use data::BenchData;
pub use error::BenchError;
pub use kernels::KernelTiming;
pub use opencv::OpenCvResults;
pub use pipeline::{Accuracy, PipelineTimings};
pub use stats::Timing;

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// Square sensor size, px.
    pub sensor_px: usize,
    /// Timed frames (one burst).
    pub frames: usize,
    /// Untimed frames (and one `finish_burst`) before the timed burst, so that the
    /// pipeline's one-time builds and the fiducial lock are done (capped at `frames`).
    pub warmup_frames: usize,
    /// Rayon thread counts to time at.
    pub threads: Vec<usize>,
    /// Simulator scenario.
    pub scenario: String,
    /// Simulator seed.
    pub seed: u64,
    /// Run the OpenCV side-by-side.
    pub opencv: bool,
    /// Frames handed to the OpenCV side (it cycles over them for `frames` samples).
    pub opencv_frames: usize,
    /// Python interpreter.
    pub python: String,
    /// The OpenCV script.
    pub opencv_script: PathBuf,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            sensor_px: 1024,
            frames: 30,
            warmup_frames: data::WARMUP_FRAMES,
            threads: vec![1, 2],
            scenario: "flight".into(),
            seed: 3,
            opencv: false,
            opencv_frames: 4,
            python: "python3".into(),
            opencv_script: opencv::default_script(),
        }
    }
}

/// Everything one run measured (what `--json` writes).
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Scenario.
    pub scenario: String,
    /// Sensor size, px.
    pub sensor_px: usize,
    /// Grid size (width, height), cells.
    pub grid: (usize, usize),
    /// Timed frames.
    pub frames: usize,
    /// Untimed warm-up frames before the timed burst.
    pub warmup_frames: usize,
    /// Thread counts.
    pub threads: Vec<usize>,
    /// How the times were taken.
    pub clock: &'static str,
    /// `/proc/loadavg` at the start and the end of the run (empty where unavailable).
    pub loadavg: [String; 2],
    /// Logical CPUs.
    pub cpus: usize,
    /// Rendering the frames, ms.
    pub render_ms: f64,
    /// Rendering the plates and fitting the calibration, ms.
    pub calib_fit_ms: f64,
    /// (a) per thread count.
    pub pipeline: Vec<PipelineTimings>,
    /// (b) per kernel and thread count.
    pub kernels: Vec<KernelTiming>,
    /// (c), if run.
    pub opencv: Option<OpenCvResults>,
    /// Why the OpenCV side did not run or failed (if it was asked for).
    pub opencv_error: Option<String>,
    /// Accuracy on the timed frames (first thread count).
    pub accuracy: Accuracy,
    /// Accuracy at every thread count (identical unless a stage is not deterministic
    /// across thread counts).
    pub accuracy_per_threads: Vec<Accuracy>,
}

use machine::loadavg;

/// Runs the whole benchmark.
pub fn run(cfg: &BenchConfig) -> Result<BenchReport, BenchError> {
    if cfg.frames == 0 {
        return Err(BenchError::Option {
            name: "frames",
            value: "0".into(),
            reason: "at least one frame is needed",
        });
    }
    if cfg.threads.is_empty() || cfg.threads.contains(&0) {
        return Err(BenchError::Option {
            name: "threads",
            value: format!("{:?}", cfg.threads),
            reason: "thread counts must be ≥ 1",
        });
    }
    let load0 = loadavg();
    let data = BenchData::render(cfg)?;
    let mut pipeline = Vec::new();
    let mut accuracy = Vec::new();
    let mut kernels = Vec::new();
    let mut exports = Vec::new();
    for (k, &t) in cfg.threads.iter().enumerate() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|source| BenchError::Pool { threads: t, source })?;
        let export = if k == 0 && cfg.opencv {
            cfg.opencv_frames
        } else {
            0
        };
        let (p, a, kt, ex) = pool.install(|| {
            let (p, a) = pipeline::run_pipeline(&data, t, cfg.warmup_frames)?;
            let (kt, ex) = kernels::run_kernels(&data, t, export)?;
            Ok::<_, BenchError>((p, a, kt, ex))
        })?;
        pipeline.push(p);
        accuracy.push(a);
        kernels.extend(kt);
        if k == 0 {
            exports = ex;
        }
    }
    let (mut opencv, mut opencv_error) = (None, None);
    if cfg.opencv {
        if exports.is_empty() {
            opencv_error = Some("no frame had a pose: nothing to hand to OpenCV".into());
        } else {
            match opencv::run_opencv(
                &data,
                &exports,
                &cfg.threads,
                cfg.frames,
                &cfg.python,
                &cfg.opencv_script,
            ) {
                Ok(r) => opencv = Some(r),
                Err(e) => opencv_error = Some(e.to_string()),
            }
        }
    }
    let grid = irfront_core::grid::Grid::from(&data.rig.grid);
    Ok(BenchReport {
        scenario: cfg.scenario.clone(),
        sensor_px: cfg.sensor_px,
        grid: (grid.width, grid.height),
        frames: cfg.frames,
        warmup_frames: cfg.warmup_frames.min(cfg.frames),
        threads: cfg.threads.clone(),
        clock: "std::time::Instant wall time per call; median and nearest-rank p90",
        loadavg: [load0, loadavg()],
        cpus: std::thread::available_parallelism().map_or(0, |n| n.get()),
        render_ms: data.render_ms,
        calib_fit_ms: data.calib_ms,
        pipeline,
        kernels,
        opencv,
        opencv_error,
        accuracy: accuracy[0].clone(),
        accuracy_per_threads: accuracy,
    })
}
