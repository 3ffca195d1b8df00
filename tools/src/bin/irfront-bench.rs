//! `irfront-bench [--sensor PX] [--frames N] [--threads 1,2] [--scenario S] [--opencv]
//! [--json OUT] [--replay] [--replay-only]`: the performance proof — pipeline stages,
//! kernels and (optionally) OpenCV on the same simulator frames, in one table, plus the
//! accuracy of the run; then the whole `irfront replay` end to end beside an OpenCV
//! chain of the same method (on by default when the `irfront` binary is found).
//! Build it with `--release`; see docs/bench.md.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use irfront_tools::bench::e2e::{
    E2eConfig, default_chain_script, format_e2e, irfront_beside_exe, run_e2e,
};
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
    /// Time `irfront replay` end to end beside the OpenCV chain (default: on when the
    /// `irfront` binary is found beside this one or given with `--irfront`).
    #[arg(long, conflicts_with = "no_replay")]
    replay: bool,
    /// Skip the end-to-end part.
    #[arg(long)]
    no_replay: bool,
    /// Only the end-to-end part (skip the pipeline and kernel tables).
    #[arg(long, conflicts_with = "no_replay")]
    replay_only: bool,
    /// The `irfront` binary (default: beside this executable).
    #[arg(long)]
    irfront: Option<PathBuf>,
    /// Replay run lengths SHORT,LONG (frames of the same bundle).
    #[arg(long, value_delimiter = ',', default_value = "24,96")]
    replay_frames: Vec<usize>,
    /// OpenCV chain run lengths SHORT,LONG.
    #[arg(long, value_delimiter = ',', default_value = "4,16")]
    chain_frames: Vec<usize>,
    /// Runs per length and side in the end-to-end part (the fastest is kept).
    #[arg(long, default_value_t = 3)]
    replay_repeats: usize,
    /// Keep (or reuse) the end-to-end bundle in this directory.
    #[arg(long)]
    replay_bundle: Option<PathBuf>,
}

fn pair(v: &[usize], name: &str) -> anyhow::Result<(usize, usize)> {
    match v {
        [a, b] => Ok((*a, *b)),
        _ => anyhow::bail!("--{name} takes SHORT,LONG, got {v:?}"),
    }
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
    let irfront = a.irfront.clone().or_else(irfront_beside_exe);
    let e2e = if a.no_replay || !(a.replay || a.replay_only || irfront.is_some()) {
        None
    } else {
        let Some(irfront) = irfront else {
            anyhow::bail!("--replay: no irfront binary beside this one; pass --irfront PATH");
        };
        Some(E2eConfig {
            sensor_px: cfg.sensor_px,
            seed: cfg.seed,
            replay_frames: pair(&a.replay_frames, "replay-frames")?,
            chain_frames: pair(&a.chain_frames, "chain-frames")?,
            threads: cfg.threads.clone(),
            repeats: a.replay_repeats,
            irfront,
            bundle: a.replay_bundle.clone(),
            opencv: opencv_available(&cfg.python) && !a.no_opencv,
            python: cfg.python.clone(),
            chain_script: default_chain_script(),
        })
    };
    if a.replay_only {
        let e = run_e2e(e2e.as_ref().context("--replay-only")?).context("end-to-end run")?;
        print!("{}", format_e2e(&e));
        if let Some(p) = &a.json {
            let s = serde_json::to_string_pretty(&e).context("serialising the report")?;
            std::fs::write(p, s).with_context(|| format!("writing {}", p.display()))?;
            println!("wrote {}", p.display());
        }
        return Ok(());
    }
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
    let e = match &e2e {
        Some(c) => {
            let e = run_e2e(c).context("end-to-end run")?;
            println!();
            print!("{}", format_e2e(&e));
            println!();
            print!(
                "{}",
                irfront_tools::bench::targets::Targets::from_reports(&r.pipeline, &e).format()
            );
            Some(e)
        }
        None => None,
    };
    if let Some(p) = &a.json {
        let mut v = serde_json::to_value(&r).context("serialising the report")?;
        if let (Some(e), Some(o)) = (&e, v.as_object_mut()) {
            o.insert(
                "e2e".into(),
                serde_json::to_value(e).context("serialising e2e")?,
            );
        }
        let s = serde_json::to_string_pretty(&v).context("serialising the report")?;
        std::fs::write(p, s).with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    Ok(())
}
