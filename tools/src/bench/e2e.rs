//! (d) The whole replay end to end: renders a flight-like bundle (the flight scenario
//! with airframe vibration), times `irfront replay` on two run lengths of it (frame
//! subsets of the same bundle) at each core count, and the same chain built from
//! OpenCV primitives (`tools/bench/opencv_chain.py`) on the same frames; the cost per
//! frame of each is the [`difference`](super::difference) of its two runs.
//!
//! `irfront` is a separate binary (it depends on this crate, not the other way), so it
//! runs as a subprocess. "T threads" for the replay means the process is confined to T
//! CPUs with `taskset` (the runtime sizes its pool from the CPUs it may run on, and the
//! acquisition and writer threads share those CPUs too): the whole process, not only
//! the pipeline's pool, gets T cores. For OpenCV it is `cv2.setNumThreads(T)`.
//!
//! Beside the 1- and 2-CPU replays, each repeat also runs two 1-CPU replays at once
//! (`taskset -c 0` and `taskset -c 1`): the machine's own two-CPU [`Ceiling`] on this
//! workload, `2 × (1-CPU cost per frame) / (cost per frame of each copy while the other
//! runs)`. A VM's second vCPU may be worth less than a CPU; the replay's scaling over
//! the ceiling is the threading's own efficiency.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::Instant;

use serde::Serialize;

use super::difference::{RunLength, per_frame_ms};
use super::error::BenchError;
use super::machine::{Machine, loadavg};
use crate::sim::{SimOptions, write::write_bundle};

/// Vibration of the bench scenario: rotation σ 0.3°, translation σ 3 mm (issue 15).
pub const JITTER: (f64, f64) = (0.3, 3.0);

/// Environment variable that makes `irfront replay` print its peak resident set.
pub const RSS_ENV: &str = "IRFRONT_REPORT_RSS";

/// Environment variable that makes `irfront replay` print its threads' CPU time
/// (`irfront::threads::THREADS_ENV`).
pub const THREADS_ENV: &str = "IRFRONT_REPORT_THREADS";

/// CPU time of one replay by thread, ms (the `irfront: cpu ms: …` line), or per frame
/// by difference of two runs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct CpuSplit {
    /// Acquisition thread (reading and decoding the frames).
    pub acquisition: f64,
    /// Processing thread (the pipeline and its share of the parallel loops).
    pub processing: f64,
    /// Writer thread (MCAP: JSON, zstd, PNG).
    pub writer: f64,
    /// Everything else: the pool's other workers (parallel loops), start-up.
    pub rest: f64,
    /// The whole process.
    pub process: f64,
}

impl CpuSplit {
    /// `(long − short) / frames`, field by field.
    pub fn per_frame(short: &Self, long: &Self, frames: usize) -> Self {
        let n = frames.max(1) as f64;
        let d = |a: f64, b: f64| (b - a) / n;
        Self {
            acquisition: d(short.acquisition, long.acquisition),
            processing: d(short.processing, long.processing),
            writer: d(short.writer, long.writer),
            rest: d(short.rest, long.rest),
            process: d(short.process, long.process),
        }
    }
}

/// Parses `irfront: cpu ms: acquisition A, processing P, writer W, rest R, process T`.
pub fn parse_cpu_split(stderr: &str) -> Option<CpuSplit> {
    let line = stderr
        .lines()
        .find_map(|l| l.strip_prefix("irfront: cpu ms: "))?;
    let mut c = CpuSplit::default();
    for part in line.split(", ") {
        let (k, v) = part.rsplit_once(' ')?;
        let v: f64 = v.parse().ok()?;
        match k {
            "acquisition" => c.acquisition = v,
            "processing" => c.processing = v,
            "writer" => c.writer = v,
            "rest" => c.rest = v,
            "process" => c.process = v,
            _ => {}
        }
    }
    Some(c)
}

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct E2eConfig {
    /// Square sensor, px.
    pub sensor_px: usize,
    /// Simulator seed.
    pub seed: u64,
    /// Replay run lengths (short, long), frames.
    pub replay_frames: (usize, usize),
    /// OpenCV chain run lengths (short, long), frames.
    pub chain_frames: (usize, usize),
    /// Thread (core) counts.
    pub threads: Vec<usize>,
    /// Runs per length and side; the fastest is kept (the least disturbed by other
    /// load on a shared machine).
    pub repeats: usize,
    /// The `irfront` binary.
    pub irfront: PathBuf,
    /// Reuse (or create, if absent) the bundle here instead of a temporary one.
    pub bundle: Option<PathBuf>,
    /// Run the OpenCV chain.
    pub opencv: bool,
    /// Python interpreter.
    pub python: String,
    /// The chain script.
    pub chain_script: PathBuf,
}

/// The chain script shipped beside this crate.
pub fn default_chain_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/opencv_chain.py")
}

/// `irfront` beside the running executable (the same target directory), if built.
pub fn irfront_beside_exe() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    // Test binaries live one level down, in deps/.
    [dir.join("irfront"), dir.join("../irfront")]
        .into_iter()
        .find(|p| p.is_file())
}

/// One side's runs at one thread count.
#[derive(Debug, Clone, Serialize)]
pub struct SideRuns {
    /// Threads (cores).
    pub threads: usize,
    /// The short run.
    pub short: RunLength,
    /// The long run.
    pub long: RunLength,
    /// Cost per frame by difference, ms.
    pub per_frame_ms: Option<f64>,
    /// Peak resident set of the long runs (the largest), KiB (replay only; `VmHWM`).
    pub peak_rss_kib: Option<u64>,
    /// CPU time per frame by thread, ms, by difference of the fastest short and long
    /// runs (replay only). Less disturbed by other load than wall time: it tells where
    /// the work is even when the wall times cannot be read.
    pub cpu_per_frame_ms: Option<CpuSplit>,
}

impl SideRuns {
    /// Runs of `(frames, wall ms)` short and long at `threads`, the cost per frame by
    /// their difference; no RSS or CPU split (the OpenCV chain's rows).
    pub fn timed(threads: usize, short: (usize, f64), long: (usize, f64)) -> Self {
        let short = RunLength {
            frames: short.0,
            wall_ms: short.1,
        };
        let long = RunLength {
            frames: long.0,
            wall_ms: long.1,
        };
        Self {
            threads,
            short,
            long,
            per_frame_ms: per_frame_ms(short, long),
            peak_rss_kib: None,
            cpu_per_frame_ms: None,
        }
    }
}

/// Everything the end-to-end part measured.
#[derive(Debug, Clone, Serialize)]
pub struct E2eReport {
    /// The machine.
    pub machine: Machine,
    /// `/proc/loadavg` at the start and the end.
    pub loadavg: [String; 2],
    /// Sensor, px.
    pub sensor_px: usize,
    /// Vibration (rotation σ °, translation σ mm).
    pub jitter: (f64, f64),
    /// Rendering the bundle, ms (0 when reused).
    pub render_ms: f64,
    /// `irfront replay` per thread count.
    pub replay: Vec<SideRuns>,
    /// The OpenCV chain per thread count (empty if not run).
    pub opencv: Vec<SideRuns>,
    /// `cv2.__version__`.
    pub opencv_version: Option<String>,
    /// What the chain reported besides times (posed fraction, fronts decided, …).
    pub opencv_quality: Option<serde_json::Value>,
    /// Why the chain did not run (if asked for).
    pub opencv_error: Option<String>,
    /// Whether the 1-thread replay could be confined to one CPU (`taskset`).
    pub confined: bool,
    /// Runs per length and side (fastest kept).
    pub repeats: usize,
    /// The machine's two-CPU ceiling on the replay (two 1-CPU copies at once), when
    /// measured.
    pub ceiling: Option<Ceiling>,
    /// Why the ceiling was not measured ([`ceiling_skip_reason`]).
    pub ceiling_skipped: Option<String>,
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> BenchError {
    let what = what.into();
    move |source| BenchError::Io { what, source }
}

/// Renders the bench bundle (flight, [`JITTER`], 20-frame bursts, at least `frames`
/// frames) into `dir` unless `dir/frames.csv` exists; returns the render time, ms.
pub fn ensure_bundle(
    dir: &Path,
    sensor_px: usize,
    seed: u64,
    frames: usize,
) -> Result<f64, BenchError> {
    if dir.join("frames.csv").is_file() {
        return Ok(0.0);
    }
    let fpb = 20;
    let opts = SimOptions {
        seed,
        bursts: frames.div_ceil(fpb),
        frames_per_burst: fpb,
        sensor_px: Some(sensor_px),
        truth_samples: 0,
        jitter: Some(JITTER),
        ..SimOptions::default()
    };
    let t = Instant::now();
    write_bundle("flight", &opts, dir)?;
    Ok(t.elapsed().as_secs_f64() * 1e3)
}

/// Writes `sub/` as a bundle of the first `n` frames of `full/`: its own frames.csv,
/// every other entry a symlink (nothing is copied).
pub fn subset_bundle(full: &Path, sub: &Path, n: usize) -> Result<(), BenchError> {
    std::fs::create_dir_all(sub).map_err(io(format!("creating {}", sub.display())))?;
    let csv = std::fs::read_to_string(full.join("frames.csv"))
        .map_err(io(format!("reading {}/frames.csv", full.display())))?;
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().into_iter().chain(lines.take(n)).collect();
    if head.len() < n + 1 {
        return Err(BenchError::Option {
            name: "replay frames",
            value: n.to_string(),
            reason: "more frames than the bundle has",
        });
    }
    std::fs::write(sub.join("frames.csv"), head.join("\n") + "\n")
        .map_err(io(format!("writing {}/frames.csv", sub.display())))?;
    let full = full
        .canonicalize()
        .map_err(io(format!("resolving {}", full.display())))?;
    for entry in ["rig.toml", "frames", "calibration", "truth.json"] {
        let (src, dst) = (full.join(entry), sub.join(entry));
        if src.exists() && !dst.exists() {
            std::os::unix::fs::symlink(&src, &dst)
                .map_err(io(format!("linking {}", dst.display())))?;
        }
    }
    Ok(())
}

/// Whether `taskset` is there to confine a run to fewer CPUs.
pub fn taskset_available() -> bool {
    Command::new("taskset")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Parses `irfront: peak RSS N KiB` from the replay's stderr.
pub fn parse_peak_rss_kib(stderr: &str) -> Option<u64> {
    stderr.lines().find_map(|l| {
        l.strip_prefix("irfront: peak RSS ")?
            .split_whitespace()
            .next()?
            .parse()
            .ok()
    })
}

/// One replay run: wall time, peak RSS, CPU by thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayRun {
    /// Wall time of the process, ms.
    pub wall_ms: f64,
    /// Peak resident set, KiB.
    pub peak_rss_kib: Option<u64>,
    /// CPU time by thread, ms.
    pub cpu: Option<CpuSplit>,
}

/// The `irfront replay bundle --output out` command, under `taskset -c cpus` when
/// `cpus` is given, asking for the peak RSS and the CPU-by-thread lines; stdin closed,
/// stdout and stderr piped (so [`Command::output`] and [`Command::spawn`] behave alike).
pub fn replay_command(irfront: &Path, bundle: &Path, out: &Path, cpus: Option<&str>) -> Command {
    let mut cmd = match cpus {
        Some(list) => {
            let mut c = Command::new("taskset");
            c.arg("-c").arg(list).arg(irfront);
            c
        }
        None => Command::new(irfront),
    };
    cmd.arg("replay")
        .arg(bundle)
        .arg("--output")
        .arg(out)
        .env(RSS_ENV, "1")
        .env(THREADS_ENV, "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

/// A finished replay's output and wall time (ms) as a [`ReplayRun`], or
/// [`BenchError::Replay`] if it failed.
fn finish_replay(
    irfront: &Path,
    bundle: &Path,
    o: &Output,
    wall_ms: f64,
) -> Result<ReplayRun, BenchError> {
    let stderr = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() {
        return Err(BenchError::Replay(format!(
            "{} replay {} exited with {}: {}",
            irfront.display(),
            bundle.display(),
            o.status,
            stderr.trim()
        )));
    }
    Ok(ReplayRun {
        wall_ms,
        peak_rss_kib: parse_peak_rss_kib(&stderr),
        cpu: parse_cpu_split(&stderr),
    })
}

/// Runs `irfront replay bundle` once (into `out`), confined to the first `threads`
/// CPUs when `confine`.
pub fn replay_once(
    irfront: &Path,
    bundle: &Path,
    out: &Path,
    threads: usize,
    confine: bool,
) -> Result<ReplayRun, BenchError> {
    let cpus = confine.then(|| format!("0-{}", threads - 1));
    let mut cmd = replay_command(irfront, bundle, out, cpus.as_deref());
    let t = Instant::now();
    let o = cmd
        .output()
        .map_err(io(format!("running {} replay", irfront.display())))?;
    finish_replay(irfront, bundle, &o, t.elapsed().as_secs_f64() * 1e3)
}

/// The CPUs (`taskset -c`) of the two concurrent 1-CPU copies of the ceiling run.
pub const PAIR_CPUS: [&str; 2] = ["0", "1"];

/// Two 1-CPU replays of one run length run at once, one per CPU of [`PAIR_CPUS`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairRun {
    /// Frames each copy replayed.
    pub frames: usize,
    /// Wall time of the pair, ms: from spawning both to the later one's exit.
    pub wall_ms: f64,
    /// Each copy's own wall time (from the same start to its exit), ms, in the order
    /// of [`PAIR_CPUS`].
    pub each_ms: [f64; 2],
}

impl PairRun {
    /// The pair as one run of `frames` frames taking the later copy's time.
    pub fn run_length(&self) -> RunLength {
        RunLength {
            frames: self.frames,
            wall_ms: self.wall_ms,
        }
    }

    /// Copy `i` (index into [`PAIR_CPUS`]) as a run of its own.
    pub fn copy(&self, i: usize) -> RunLength {
        RunLength {
            frames: self.frames,
            wall_ms: self.each_ms.get(i).copied().unwrap_or(f64::NAN),
        }
    }
}

/// Runs two 1-CPU replays of `bundle` at once (`taskset -c 0` into `outs[0]`,
/// `taskset -c 1` into `outs[1]`): both are spawned before either is waited on, and
/// each is waited on by its own thread so that its exit time is its own.
pub fn replay_pair(
    irfront: &Path,
    bundle: &Path,
    frames: usize,
    outs: [&Path; 2],
) -> Result<PairRun, BenchError> {
    let spawn = |i: usize| {
        replay_command(irfront, bundle, outs[i], Some(PAIR_CPUS[i]))
            .spawn()
            .map_err(io(format!(
                "running {} replay on CPU {}",
                irfront.display(),
                PAIR_CPUS[i]
            )))
    };
    let t = Instant::now();
    let first = spawn(0)?;
    let second = match spawn(1) {
        Ok(c) => c,
        Err(e) => {
            reap(first);
            return Err(e);
        }
    };
    let waited = std::thread::scope(|s| {
        let handles = [first, second].map(|c| {
            s.spawn(move || {
                let o = c.wait_with_output();
                (o, t.elapsed().as_secs_f64() * 1e3)
            })
        });
        handles.map(|h| h.join())
    });
    let mut each_ms = [f64::NAN; 2];
    for (i, w) in waited.into_iter().enumerate() {
        let (o, ms) = w.map_err(|_| {
            BenchError::Replay(format!(
                "the thread waiting on CPU {} panicked",
                PAIR_CPUS[i]
            ))
        })?;
        let o = o.map_err(io(format!(
            "waiting on {} replay on CPU {}",
            irfront.display(),
            PAIR_CPUS[i]
        )))?;
        each_ms[i] = finish_replay(irfront, bundle, &o, ms)?.wall_ms;
    }
    Ok(PairRun {
        frames,
        wall_ms: each_ms[0].max(each_ms[1]),
        each_ms,
    })
}

/// Stops and waits on a child whose partner could not be started.
fn reap(mut child: Child) {
    let _ = child.kill();
    let _ = child.wait();
}

/// `2 × single / concurrent`: the throughput of two independent 1-CPU copies on two
/// CPUs relative to one copy alone, from the 1-CPU replay's cost per frame and each
/// copy's cost per frame while the other runs (ms). `None` unless both are finite and
/// positive.
pub fn ceiling_ratio(single_ms: f64, concurrent_ms: f64) -> Option<f64> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    (ok(single_ms) && ok(concurrent_ms)).then(|| 2.0 * single_ms / concurrent_ms)
}

/// The machine's own two-CPU ceiling on this workload: two 1-CPU replays at once (one
/// per CPU) against one alone. No threading of one replay can scale past it here, so
/// the replay's scaling over it is the threading's own efficiency, whatever the
/// second (v)CPU is worth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ceiling {
    /// The short run length's fastest pair.
    pub short: PairRun,
    /// The long run length's fastest pair.
    pub long: PairRun,
    /// Cost per frame of each copy while the other runs, ms, by difference of the
    /// pairs' wall times (the later copy's).
    pub per_frame_ms: Option<f64>,
    /// Each copy's own cost per frame by difference, ms, in the order of [`PAIR_CPUS`].
    pub each_per_frame_ms: [Option<f64>; 2],
    /// The 1-CPU replay's cost per frame (its row), ms.
    pub single_per_frame_ms: Option<f64>,
    /// [`ceiling_ratio`] of `single_per_frame_ms` and `per_frame_ms`: the most any
    /// threading of one replay could scale from 1 to 2 CPUs on this machine.
    pub ratio: Option<f64>,
    /// The replay's own scaling 1T→2T (1-CPU / 2-CPU cost per frame).
    pub replay_scaling: Option<f64>,
    /// `replay_scaling / ratio`: the threading's own efficiency.
    pub efficiency: Option<f64>,
}

impl Ceiling {
    /// The ceiling from the fastest pairs of the two run lengths and the replay's 1-
    /// and 2-CPU costs per frame (ms).
    pub fn new(short: PairRun, long: PairRun, single_ms: Option<f64>, two_ms: Option<f64>) -> Self {
        let per_frame = per_frame_ms(short.run_length(), long.run_length());
        let ratio = single_ms
            .zip(per_frame)
            .and_then(|(a, c)| ceiling_ratio(a, c));
        let replay_scaling = single_ms
            .zip(two_ms)
            .and_then(|(a, b)| (b.is_finite() && b > 0.0).then(|| a / b));
        let efficiency = replay_scaling
            .zip(ratio)
            .and_then(|(s, c)| (c > 0.0).then(|| s / c));
        Self {
            short,
            long,
            per_frame_ms: per_frame,
            each_per_frame_ms: [0, 1].map(|i| per_frame_ms(short.copy(i), long.copy(i))),
            single_per_frame_ms: single_ms,
            ratio,
            replay_scaling,
            efficiency,
        }
    }
}

/// Why the ceiling cannot be measured on a machine with `cores` CPUs, `taskset`
/// present or not, at thread counts `threads`; `None` when it can.
pub fn ceiling_skip_reason(cores: usize, taskset: bool, threads: &[usize]) -> Option<String> {
    if cores < 2 {
        Some(format!(
            "{cores} CPU: no second CPU to run a second copy on"
        ))
    } else if !taskset {
        Some("taskset missing: the two copies cannot be put on CPU 0 and CPU 1".into())
    } else if !(threads.contains(&1) && threads.contains(&2)) {
        Some(format!("thread counts {threads:?} do not include 1 and 2"))
    } else {
        None
    }
}

fn faster_pair(a: Option<PairRun>, b: PairRun) -> Option<PairRun> {
    match a {
        Some(a) if a.wall_ms <= b.wall_ms => Some(a),
        _ => Some(b),
    }
}

/// A temporary directory removed on drop.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the end-to-end part.
pub fn run_e2e(cfg: &E2eConfig) -> Result<E2eReport, BenchError> {
    let (rs, rl) = cfg.replay_frames;
    let (cs, cl) = cfg.chain_frames;
    if rl <= rs || cl <= cs || rs == 0 || cs == 0 {
        return Err(BenchError::Option {
            name: "run lengths",
            value: format!("{rs},{rl} / {cs},{cl}"),
            reason: "need 0 < short < long",
        });
    }
    let load0 = loadavg();
    let tmp = TempDir(std::env::temp_dir().join(format!(
        "irfront-e2e-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    )));
    std::fs::create_dir_all(&tmp.0).map_err(io(format!("creating {}", tmp.0.display())))?;
    let full = cfg.bundle.clone().unwrap_or_else(|| tmp.0.join("bundle"));
    let render_ms = ensure_bundle(&full, cfg.sensor_px, cfg.seed, rl.max(cl))?;
    let (short_b, long_b) = (tmp.0.join(format!("n{rs}")), tmp.0.join(format!("n{rl}")));
    subset_bundle(&full, &short_b, rs)?;
    subset_bundle(&full, &long_b, rl)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let confined = taskset_available();
    let out = tmp.0.join("run.mcap");
    let ceiling_skipped = ceiling_skip_reason(cores, confined, &cfg.threads);
    let pair_outs = [tmp.0.join("pair-0.mcap"), tmp.0.join("pair-1.mcap")];
    let pair_outs = [pair_outs[0].as_path(), pair_outs[1].as_path()];
    let mut best_pair: [Option<PairRun>; 2] = [None, None];
    // The thread counts take turns within each repeat, so a change of the machine's
    // load over the bench falls on every count alike; the fastest run of each length
    // is kept.
    let counts: Vec<usize> = cfg.threads.clone();
    let mut best: Vec<(Option<ReplayRun>, Option<ReplayRun>, Option<u64>)> =
        vec![(None, None, None); counts.len()];
    let faster = |a: Option<ReplayRun>, b: ReplayRun| match a {
        Some(a) if a.wall_ms <= b.wall_ms => Some(a),
        _ => Some(b),
    };
    for _ in 0..cfg.repeats.max(1) {
        for (i, &t) in counts.iter().enumerate() {
            // Confine only below the machine's CPUs (taskset cannot add CPUs).
            let confine = confined && t < cores;
            let s = replay_once(&cfg.irfront, &short_b, &out, t, confine)?;
            let l = replay_once(&cfg.irfront, &long_b, &out, t, confine)?;
            let b = &mut best[i];
            b.0 = faster(b.0, s);
            b.1 = faster(b.1, l);
            b.2 = b.2.max(l.peak_rss_kib);
        }
        // The ceiling's pairs take their turn in the same repeat.
        if ceiling_skipped.is_none() {
            for (slot, (bundle, n)) in best_pair.iter_mut().zip([(&short_b, rs), (&long_b, rl)]) {
                *slot = faster_pair(*slot, replay_pair(&cfg.irfront, bundle, n, pair_outs)?);
            }
        }
    }
    let mut replay = Vec::new();
    for (&t, (s, l, rss)) in counts.iter().zip(best) {
        let wall = |r: Option<ReplayRun>| r.map_or(f64::NAN, |r| r.wall_ms);
        let short = RunLength {
            frames: rs,
            wall_ms: wall(s),
        };
        let long = RunLength {
            frames: rl,
            wall_ms: wall(l),
        };
        let cpu = match (s.and_then(|r| r.cpu), l.and_then(|r| r.cpu)) {
            (Some(a), Some(b)) => Some(CpuSplit::per_frame(&a, &b, rl - rs)),
            _ => None,
        };
        replay.push(SideRuns {
            threads: t,
            short,
            long,
            per_frame_ms: per_frame_ms(short, long),
            peak_rss_kib: rss,
            cpu_per_frame_ms: cpu,
        });
    }
    let row = |t: usize| {
        replay
            .iter()
            .find(|r| r.threads == t)
            .and_then(|r| r.per_frame_ms)
    };
    let ceiling = match best_pair {
        [Some(short), Some(long)] => Some(Ceiling::new(short, long, row(1), row(2))),
        _ => None,
    };
    let (mut opencv, mut opencv_version, mut opencv_quality, mut opencv_error) =
        (Vec::new(), None, None, None);
    if cfg.opencv {
        match run_chain(cfg, &full) {
            Ok((runs, v, q)) => {
                opencv = runs;
                opencv_version = Some(v);
                opencv_quality = Some(q);
            }
            Err(e) => opencv_error = Some(e.to_string()),
        }
    }
    Ok(E2eReport {
        machine: Machine::detect(),
        loadavg: [load0, loadavg()],
        sensor_px: cfg.sensor_px,
        jitter: JITTER,
        render_ms,
        replay,
        opencv,
        opencv_version,
        opencv_quality,
        opencv_error,
        confined,
        repeats: cfg.repeats.max(1),
        ceiling,
        ceiling_skipped,
    })
}

type ChainResult = (Vec<SideRuns>, String, serde_json::Value);

fn run_chain(cfg: &E2eConfig, bundle: &Path) -> Result<ChainResult, BenchError> {
    let (cs, cl) = cfg.chain_frames;
    let threads: Vec<String> = cfg.threads.iter().map(ToString::to_string).collect();
    let o = Command::new(&cfg.python)
        .arg(&cfg.chain_script)
        .arg(bundle)
        .arg("--frames")
        .arg(format!("{cs},{cl}"))
        .arg("--threads")
        .arg(threads.join(","))
        .arg("--repeats")
        .arg(cfg.repeats.max(1).to_string())
        .output()
        .map_err(io(format!(
            "running {} {}",
            cfg.python,
            cfg.chain_script.display()
        )))?;
    if !o.status.success() {
        return Err(BenchError::Script(format!(
            "{} exited with {}: {}",
            cfg.chain_script.display(),
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    parse_chain(&String::from_utf8_lossy(&o.stdout), cfg.chain_frames)
}

/// Parses the chain script's JSON (`{"version", "runs": {T: {N: ms}}, …}`) into runs
/// per thread count; the other keys are returned as the quality value.
pub fn parse_chain(stdout: &str, (cs, cl): (usize, usize)) -> Result<ChainResult, BenchError> {
    let v: serde_json::Value = serde_json::from_str(stdout.trim())
        .map_err(|e| BenchError::Script(format!("bad JSON ({e}): {}", stdout.trim())))?;
    let mut runs = Vec::new();
    for (t, per) in v["runs"].as_object().into_iter().flatten() {
        let threads: usize = t
            .parse()
            .map_err(|_| BenchError::Script(format!("thread count {t:?}")))?;
        let ms = |n: usize| per[n.to_string()].as_f64().unwrap_or(f64::NAN);
        runs.push(SideRuns::timed(threads, (cs, ms(cs)), (cl, ms(cl))));
    }
    runs.sort_by_key(|r| r.threads);
    let mut quality = v.clone();
    if let Some(q) = quality.as_object_mut() {
        q.remove("runs");
        q.remove("version");
    }
    Ok((
        runs,
        v["version"].as_str().unwrap_or("?").to_owned(),
        quality,
    ))
}

/// The end-to-end table: per thread count, replay and OpenCV ms per frame (and the
/// runs they came from), the ratio OpenCV / replay (> 1: replay faster), and the
/// scaling from the first thread count.
pub fn format_e2e(r: &E2eReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let m = &r.machine;
    let _ = writeln!(
        s,
        "end to end: {} ({}, {} cores), loadavg start [{}] end [{}]",
        m.cpu_model, m.simd, m.cores, r.loadavg[0], r.loadavg[1]
    );
    let _ = writeln!(
        s,
        "bundle: flight {}², vibration σ {}° / {} mm, onto the rig's grid; replay writes MCAP as in flight; fastest of {} runs per length{}",
        r.sensor_px,
        r.jitter.0,
        r.jitter.1,
        r.repeats,
        if r.confined {
            "; T cores = taskset -c 0..T-1"
        } else {
            "; taskset missing: replay not confined"
        }
    );
    if let Some(v) = &r.opencv_version {
        let _ = writeln!(
            s,
            "OpenCV {v} chain (tools/bench/opencv_chain.py), cv2.setNumThreads(T)"
        );
    }
    if let Some(e) = &r.opencv_error {
        let _ = writeln!(s, "OpenCV chain failed: {e}");
    }
    let _ = writeln!(
        s,
        "{:>2}  {:>28}  {:>30}  {:>9}  {:>9}",
        "T", "replay ms/frame (runs)", "OpenCV chain ms/frame (runs)", "cv/ours", "peak RSS"
    );
    let f = |x: Option<f64>| x.map_or("—".into(), |v| format!("{v:.1}"));
    for rp in &r.replay {
        let cv = r.opencv.iter().find(|c| c.threads == rp.threads);
        let ratio = match (cv.and_then(|c| c.per_frame_ms), rp.per_frame_ms) {
            (Some(c), Some(o)) if o > 0.0 => format!("{:.1}×", c / o),
            _ => "—".into(),
        };
        let runs = |x: &SideRuns| {
            format!(
                "{} ({}f {:.0} / {}f {:.0} ms)",
                f(x.per_frame_ms),
                x.short.frames,
                x.short.wall_ms,
                x.long.frames,
                x.long.wall_ms
            )
        };
        let _ = writeln!(
            s,
            "{:>2}  {:>28}  {:>30}  {:>9}  {:>9}",
            rp.threads,
            runs(rp),
            cv.map_or("—".into(), runs),
            ratio,
            rp.peak_rss_kib
                .map_or("—".into(), |k| format!("{:.0} MiB", k as f64 / 1024.0))
        );
    }
    let scale = |v: &[SideRuns]| -> Option<String> {
        let a = v.first()?.per_frame_ms?;
        let b = v.last()?.per_frame_ms?;
        (v.len() > 1).then(|| format!("{:.2}×", a / b))
    };
    for rp in &r.replay {
        if let Some(c) = &rp.cpu_per_frame_ms {
            let _ = writeln!(
                s,
                "{:>2}  cpu ms/frame: acquisition {:.1}, processing {:.1}, writer {:.1}, other workers {:.1}; process {:.1} ({:.2} CPUs busy)",
                rp.threads,
                c.acquisition,
                c.processing,
                c.writer,
                c.rest,
                c.process,
                rp.per_frame_ms.map_or(f64::NAN, |w| c.process / w)
            );
        }
    }
    if let Some(x) = scale(&r.replay) {
        let _ = write!(
            s,
            "scaling {}T→{}T: replay {x} (issue 15 target ≥ 1.70×)",
            r.replay[0].threads,
            r.replay[r.replay.len() - 1].threads
        );
        if let Some(c) = scale(&r.opencv) {
            let _ = write!(s, ", OpenCV chain {c}");
        }
        let _ = writeln!(s);
    }
    if let Some(line) = format_ceiling(r) {
        let _ = writeln!(s, "{line}");
    }
    if let Some(q) = &r.opencv_quality {
        let _ = writeln!(s, "OpenCV chain quality: {q}");
    }
    s
}

/// The ceiling line of [`format_e2e`]: what two 1-CPU copies at once cost per frame,
/// the ratio it gives, and the replay's scaling as a share of it; or why it was not
/// measured. `None` when neither is known (a report from before the ceiling).
pub fn format_ceiling(r: &E2eReport) -> Option<String> {
    let Some(c) = &r.ceiling else {
        return r
            .ceiling_skipped
            .as_ref()
            .map(|why| format!("ceiling: not measured ({why})"));
    };
    let f = |x: Option<f64>| x.map_or("—".into(), |v| format!("{v:.1}"));
    let mut line = format!(
        "ceiling: two 1-CPU replays at once (taskset -c {} | -c {}): {} ms/frame each ({}f {:.0} / {}f {:.0} ms; copies {} | {})",
        PAIR_CPUS[0],
        PAIR_CPUS[1],
        f(c.per_frame_ms),
        c.short.frames,
        c.short.wall_ms,
        c.long.frames,
        c.long.wall_ms,
        f(c.each_per_frame_ms[0]),
        f(c.each_per_frame_ms[1]),
    );
    match c.ratio {
        Some(x) => line += &format!(" → this machine gives {x:.2}× for two CPUs on this workload"),
        None => line += " → no ratio (no 1-CPU cost per frame or no difference)",
    }
    if let (Some(sc), Some(e)) = (c.replay_scaling, c.efficiency) {
        line += &format!("; the replay's {sc:.2}× is {:.0} % of it", e * 100.0);
    }
    Some(line)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rss_and_chain() {
        assert_eq!(
            parse_peak_rss_kib("irfront: 24 frames\nirfront: peak RSS 151234 KiB (VmHWM)\n"),
            Some(151_234)
        );
        assert_eq!(parse_peak_rss_kib("nothing"), None);
        let c = parse_cpu_split(
            "irfront: 24 frames\nirfront: cpu ms: acquisition 12, processing 340, writer 56, rest 78, process 486\n",
        )
        .unwrap();
        assert_eq!(
            (c.acquisition, c.processing, c.writer, c.rest, c.process),
            (12.0, 340.0, 56.0, 78.0, 486.0)
        );
        let d = CpuSplit::per_frame(&CpuSplit::default(), &c, 2);
        assert_eq!(d.processing, 170.0);
        assert_eq!(parse_cpu_split("irfront: cpu ms: nonsense"), None);
        let (runs, v, q) = parse_chain(
            r#"{"version": "5.1.0", "runs": {"2": {"4": 500.0, "16": 2900.0}, "1": {"4": 900, "16": 4500}}, "posed": 1.0}"#,
            (4, 16),
        )
        .unwrap();
        assert_eq!(v, "5.1.0");
        assert_eq!(runs[0].threads, 1);
        assert_eq!(runs[0].per_frame_ms, Some(300.0));
        assert_eq!(runs[1].per_frame_ms, Some(200.0));
        assert_eq!(q["posed"], 1.0);
        assert!(parse_chain("Traceback", (4, 16)).is_err());
    }

    fn row(threads: usize, short_ms: f64, long_ms: f64) -> SideRuns {
        SideRuns::timed(threads, (24, short_ms), (96, long_ms))
    }

    fn pair(frames: usize, a: f64, b: f64) -> PairRun {
        PairRun {
            frames,
            wall_ms: a.max(b),
            each_ms: [a, b],
        }
    }

    /// 1 CPU: 40 ms/frame; 2 CPUs: 28 (1.43×); two copies at once: 41 each (the later
    /// copy; the other 40.5), so two CPUs give 2 × 40 / 41 = 1.95× and the replay's
    /// scaling is 73 % of it.
    fn measured() -> (Vec<SideRuns>, Ceiling) {
        let rows = vec![
            row(1, 1000.0, 1000.0 + 72.0 * 40.0),
            row(2, 800.0, 800.0 + 72.0 * 28.0),
        ];
        let c = Ceiling::new(
            pair(24, 1040.0, 1050.0),
            pair(96, 1040.0 + 72.0 * 40.5, 1050.0 + 72.0 * 41.0),
            rows[0].per_frame_ms,
            rows[1].per_frame_ms,
        );
        (rows, c)
    }

    fn report(replay: Vec<SideRuns>, ceiling: Option<Ceiling>, skipped: Option<&str>) -> E2eReport {
        E2eReport {
            machine: Machine {
                cpu_model: "Test CPU".into(),
                simd: "AVX2",
                cores: 2,
            },
            loadavg: ["0.00".into(), "0.00".into()],
            sensor_px: 1024,
            jitter: JITTER,
            render_ms: 0.0,
            replay,
            opencv: Vec::new(),
            opencv_version: None,
            opencv_quality: None,
            opencv_error: None,
            confined: true,
            repeats: 2,
            ceiling,
            ceiling_skipped: skipped.map(Into::into),
        }
    }

    #[test]
    fn ceiling_arithmetic() {
        let close = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() < 1e-9);
        let (_, c) = measured();
        assert!(close(c.per_frame_ms, 41.0), "{c:?}");
        assert!(close(c.each_per_frame_ms[0], 40.5), "{c:?}");
        assert!(close(c.each_per_frame_ms[1], 41.0), "{c:?}");
        assert!(close(c.single_per_frame_ms, 40.0), "{c:?}");
        assert!(close(c.ratio, 80.0 / 41.0), "{c:?}");
        assert!(close(c.replay_scaling, 40.0 / 28.0), "{c:?}");
        assert!(close(c.efficiency, (40.0 / 28.0) / (80.0 / 41.0)), "{c:?}");
        // A perfectly shared machine: the copies cost what one alone does → 2×.
        assert_eq!(ceiling_ratio(40.0, 40.0), Some(2.0));
        assert_eq!(ceiling_ratio(40.0, 0.0), None);
        assert_eq!(ceiling_ratio(f64::NAN, 40.0), None);
        // Without the 1-CPU row there is neither ratio nor efficiency.
        let c = Ceiling::new(c.short, c.long, None, Some(28.0));
        assert!(close(c.per_frame_ms, 41.0));
        assert_eq!(
            (c.ratio, c.replay_scaling, c.efficiency),
            (None, None, None)
        );
        assert_eq!(ceiling_skip_reason(2, true, &[1, 2]), None);
        assert!(ceiling_skip_reason(1, true, &[1, 2]).is_some_and(|w| w.starts_with("1 CPU")));
        assert!(ceiling_skip_reason(2, false, &[1, 2]).is_some_and(|w| w.contains("taskset")));
        assert!(ceiling_skip_reason(4, true, &[1, 4]).is_some_and(|w| w.contains("[1, 4]")));
    }

    #[test]
    fn formats_the_ceiling_under_the_scaling_line() {
        let (rows, c) = measured();
        let text = format_e2e(&report(rows.clone(), Some(c), None));
        let lines: Vec<&str> = text.lines().collect();
        let at = lines
            .iter()
            .position(|l| l.starts_with("scaling 1T→2T: replay 1.43×"))
            .unwrap();
        assert_eq!(
            lines[at + 1],
            "ceiling: two 1-CPU replays at once (taskset -c 0 | -c 1): 41.0 ms/frame each \
             (24f 1050 / 96f 4002 ms; copies 40.5 | 41.0) → this machine gives 1.95× for two \
             CPUs on this workload; the replay's 1.43× is 73 % of it"
        );
        let json = serde_json::to_value(report(rows.clone(), Some(c), None)).unwrap();
        assert_eq!(json["ceiling"]["short"]["each_ms"][1], 1050.0);
        assert!(json["ceiling_skipped"].is_null());

        let why = ceiling_skip_reason(2, false, &[1, 2]).unwrap();
        let text = format_e2e(&report(rows, None, Some(&why)));
        let lines: Vec<&str> = text.lines().collect();
        let at = lines.iter().position(|l| l.starts_with("scaling")).unwrap();
        assert_eq!(lines[at + 1], format!("ceiling: not measured ({why})"));
        assert_eq!(lines.iter().filter(|l| l.starts_with("ceiling")).count(), 1);
    }
}
