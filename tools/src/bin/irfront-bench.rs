//! `irfront-bench [--sensor PX] [--frames N] [--threads 1,2] [--scenario S] [--opencv]
//! [--json OUT]`: the performance proof — pipeline stages, kernels and (optionally)
//! OpenCV on the same simulator frames, in one table, plus the accuracy of the run.
//! Build it with `--release`; see docs/bench.md.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use irfront_tools::bench::opencv::{default_script, opencv_available};
use irfront_tools::bench::table::{format_accuracy, format_table};
use irfront_tools::bench::{BenchConfig, run};

/// Times the irfront pipeline and its kernels against OpenCV on simulator frames.
#[derive(Debug, Parser)]
#[command(
    name = "irfront-bench",
    version,
    about = "Times the irfront pipeline, its kernels and OpenCV on the same simulator frames"
)]
struct Args {
    /// Square sensor size, px.
    #[arg(long, default_value_t = 1024)]
    sensor: usize,
    /// Timed frames (after the warm-up).
    #[arg(long, default_value_t = 30)]
    frames: usize,
    /// Untimed warm-up frames before the timed burst.
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// Rayon thread counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Scenario: flight, tunnel, bugstrike, weak-heating or ts.
    #[arg(long, default_value = "flight")]
    scenario: String,
    /// Simulator seed.
    #[arg(long, default_value_t = 3)]
    seed: u64,
    /// Run the OpenCV side-by-side (default: on when `python3 -c 'import cv2'` works).
    #[arg(long, conflicts_with = "no_opencv")]
    opencv: bool,
    /// Skip the OpenCV side-by-side.
    #[arg(long)]
    no_opencv: bool,
    /// Frames handed to OpenCV (it cycles over them for N samples).
    #[arg(long, default_value_t = 4)]
    opencv_frames: usize,
    /// Python interpreter for the OpenCV side.
    #[arg(long, default_value = "python3")]
    python: String,
    /// The OpenCV script (default: tools/bench/opencv_side_by_side.py of this source tree).
    #[arg(long)]
    opencv_script: Option<PathBuf>,
    /// Write every number as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    if cfg!(debug_assertions) {
        eprintln!("warning: irfront-bench built without --release; times are not representative");
    }
    let opencv = if a.no_opencv {
        false
    } else {
        a.opencv || opencv_available(&a.python)
    };
    let cfg = BenchConfig {
        sensor_px: a.sensor,
        frames: a.frames,
        warmup_frames: a.warmup,
        threads: a.threads,
        scenario: a.scenario,
        seed: a.seed,
        opencv,
        opencv_frames: a.opencv_frames,
        python: a.python,
        opencv_script: a.opencv_script.unwrap_or_else(default_script),
    };
    let r = run(&cfg).context("benchmark run")?;
    println!(
        "irfront-bench: scenario {} sensor {}² grid {}×{}, {} timed frames after {} warm-up, threads {:?}, {} CPUs",
        r.scenario, r.sensor_px, r.grid.0, r.grid.1, r.frames, r.warmup_frames, r.threads, r.cpus
    );
    println!(
        "clock: {}; loadavg start [{}] end [{}]; render {:.0} ms, plates+fit {:.0} ms",
        r.clock, r.loadavg[0], r.loadavg[1], r.render_ms, r.calib_fit_ms
    );
    match (&r.opencv, &r.opencv_error) {
        (Some(cv), _) => println!("OpenCV {} (cv2.setNumThreads per column)", cv.version),
        (None, Some(e)) => println!("OpenCV side-by-side failed: {e}"),
        (None, None) => println!("OpenCV side-by-side not run"),
    }
    println!();
    print!("{}", format_table(&r));
    println!();
    print!("{}", format_accuracy(&r));
    if let Some(cv) = &r.opencv
        && let Some(notes) = cv.notes.as_object()
    {
        println!("notes:");
        for (k, v) in notes {
            println!("  {k}: {}", v.as_str().unwrap_or_default());
        }
    }
    if let Some(p) = &a.json {
        let s = serde_json::to_string_pretty(&r).context("serialising the report")?;
        std::fs::write(p, s).with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    Ok(())
}
