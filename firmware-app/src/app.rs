//! The commands wired from the library's parts (`main.rs` only parses and calls);
//! `irfront demo` is in [`crate::demo`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicU64;

use irfront_bundle::Bundle;
use irfront_core::Rig;
use irfront_core::pipeline::Pipeline;
use irfront_core::radiometry::{BadPixel, RadiometricCalibration};
#[cfg(feature = "sim")]
use irfront_sim::SimOptions;

use crate::RuntimeError;
use crate::burst::CaptureControl;
use crate::config::{self, Calibration, FlightConfig, SourceConfig};
use crate::csv_out::{CsvPaths, CsvSink};
use crate::diagnostics::Stats;
use crate::mcap_log::{McapOptions, McapSink, McapTarget, RunInfo};
use crate::rig_io;
use crate::runtime::{self, Freestream, RunOptions, RunReport};
use crate::sink::RecordSink;
use crate::source::FrameSource;
use crate::source::pace::Pace;
use crate::source::pattern::{PatternOptions, PatternSource};
use crate::source::replay::ReplaySource;
#[cfg(feature = "sim")]
use crate::source::sim::SimSource;
use crate::telemetry::{Telemetry, TelemetryConfig};

/// What the MCAP records about the rig and calibration. A rig that cannot be written as
/// TOML is an error: the log would otherwise carry an empty rig.
pub fn run_info(
    rig: &Rig,
    calib: &RadiometricCalibration,
    what: &str,
) -> Result<RunInfo, RuntimeError> {
    let mut c = BTreeMap::new();
    c.insert("width".into(), calib.width.to_string());
    c.insert("height".into(), calib.height.to_string());
    let count = |k: BadPixel| calib.bad.iter().filter(|&&b| b == k).count().to_string();
    c.insert("bad_dead".into(), count(BadPixel::Dead));
    c.insert("bad_stuck".into(), count(BadPixel::Stuck));
    c.insert("bad_flickering".into(), count(BadPixel::Flickering));
    c.insert("bad_out_of_family".into(), count(BadPixel::OutOfFamily));
    c.insert("curve_r".into(), calib.curve.r.to_string());
    c.insert("curve_b_k".into(), calib.curve.b.to_string());
    c.insert("curve_f".into(), calib.curve.f.to_string());
    c.insert("curve_o".into(), calib.curve.o.to_string());
    c.insert(
        "plate_residual_k".into(),
        format!("{:?}", calib.plate_residual_k),
    );
    let mut run = BTreeMap::new();
    run.insert("source".into(), what.to_string());
    run.insert("irfront_version".into(), env!("CARGO_PKG_VERSION").into());
    let rig_toml = toml::to_string(rig).map_err(|source| RuntimeError::Encode {
        what: "rig for the MCAP run metadata",
        source,
    })?;
    Ok(RunInfo {
        rig_toml,
        calibration: c,
        run,
    })
}

pub(crate) fn pipeline(
    rig: &Rig,
    calib: &RadiometricCalibration,
    what: &Path,
) -> Result<Pipeline, RuntimeError> {
    // The rig is checked here, once; the stages take the `ValidRig`.
    rig.to_valid()
        .and_then(|rig| Pipeline::new(&rig, calib))
        .map_err(|source| RuntimeError::Pipeline {
            what: what.display().to_string(),
            source,
        })
}

/// `irfront replay`: every frame of `bundle` through the aircraft path into `output`.
pub fn replay(
    bundle: &Path,
    output: &Path,
    csv: &CsvPaths,
    pace: Pace,
) -> Result<RunReport, RuntimeError> {
    replay_with(bundle, output, csv, pace, None)
}

/// [`replay`], with `superres` (when given) overriding the rig's
/// `[processing] superres_factor`: the super-resolved burst average on the grid refined
/// by that factor goes to the MCAP topic `/irfront/burst/superres` (0 = off).
pub fn replay_with(
    bundle: &Path,
    output: &Path,
    csv: &CsvPaths,
    pace: Pace,
    superres: Option<usize>,
) -> Result<RunReport, RuntimeError> {
    let mut b = Bundle::open(bundle)?;
    if let Some(f) = superres {
        b.rig.processing.superres_factor = f;
    }
    let calib = rig_io::calibration_from_bundle(&b)?;
    let pipe = pipeline(&b.rig, &calib, &b.root.join("rig.toml"))?;
    let grid = pipe.grid();
    let info = run_info(&b.rig, &calib, &format!("replay {}", bundle.display()))?;
    // The pipeline holds its own tables: the fit's gain/offset/bad map (9 MiB at
    // 1024²) would stay resident through the run otherwise (docs/memory.md).
    drop(calib);
    let mcap = McapSink::create(McapOptions::file(output), grid, info)?;
    let mut sinks: Vec<Box<dyn RecordSink>> = vec![Box::new(mcap)];
    if csv.summary.is_some() || csv.fronts.is_some() || csv.poses.is_some() {
        sinks.push(Box::new(CsvSink::create(csv, grid)?));
    }
    let src = ReplaySource::new(&b, pace);
    runtime::run(Box::new(src), pipe, sinks, RunOptions::default())
}

/// `irfront run --config`: unattended mode.
pub fn run_flight(config: &Path) -> Result<RunReport, RuntimeError> {
    let cfg = FlightConfig::load(config)?;
    let cfg_err = |key: &str, reason: String| RuntimeError::Config {
        path: config.into(),
        key: key.into(),
        reason,
    };
    let rig_override = cfg.rig.as_deref().map(rig_io::load_rig).transpose()?;
    let capture = CaptureControl::new();
    let freestream_cell = Arc::new(AtomicU64::new(f64::NAN.to_bits()));
    // Source, its rig and its own calibration plates (if any).
    let (source, rig, own_calib): (Box<dyn FrameSource>, Rig, Option<RadiometricCalibration>) =
        match &cfg.source {
            #[cfg(not(feature = "sim"))]
            SourceConfig::Sim(_) => {
                return Err(cfg_err(
                    "source.kind",
                    "\"sim\": this build has no simulator (cargo feature `sim`)".into(),
                ));
            }
            #[cfg(feature = "sim")]
            SourceConfig::Sim(sim) => {
                let mut s = SimSource::new(
                    &sim.scenario,
                    SimOptions {
                        seed: sim.seed,
                        bursts: sim.bursts,
                        frames_per_burst: sim.frames_per_burst,
                        sensor_px: sim.sensor_px,
                        ..SimOptions::default()
                    },
                    sim.pace,
                )?;
                let rig = rig_override.clone().unwrap_or_else(|| s.rig().clone());
                let calib = if cfg.calibration == Calibration::Source {
                    Some(rig_io::calibration_from_sim(s.plates())?)
                } else {
                    None
                };
                (Box::new(s), rig, calib)
            }
            SourceConfig::Replay(r) => {
                let b = Bundle::open(&r.bundle)?;
                let calib = if cfg.calibration == Calibration::Source {
                    Some(rig_io::calibration_from_bundle(&b)?)
                } else {
                    None
                };
                let rig = rig_override.clone().unwrap_or_else(|| b.rig.clone());
                (Box::new(ReplaySource::new(&b, r.pace)), rig, calib)
            }
            SourceConfig::Pattern(p) => {
                let rig = rig_override
                    .clone()
                    .ok_or_else(|| cfg_err("rig", "required".into()))?;
                let s = PatternSource::new(PatternOptions {
                    width: p.width,
                    height: p.height,
                    frames: p.frames,
                    frames_per_burst: p.frames_per_burst,
                    fps: Some(p.fps),
                    freestream_c: -20.0,
                })?;
                (Box::new(s), rig, None)
            }
            SourceConfig::Aravis(_) | SourceConfig::V4l(_) => {
                let rig = rig_override
                    .clone()
                    .ok_or_else(|| cfg_err("rig", "required".into()))?;
                (camera_source(&cfg.source, &rig, config)?, rig, None)
            }
        };
    if source.size() != (rig.camera.width, rig.camera.height) {
        return Err(cfg_err(
            "source",
            format!(
                "delivers {:?} frames but the rig's camera is {}x{}",
                source.size(),
                rig.camera.width,
                rig.camera.height
            ),
        ));
    }
    let calib = match &cfg.calibration {
        Calibration::Identity => rig_io::identity_calibration(rig.camera.width, rig.camera.height),
        Calibration::PlatesDir(d) => rig_io::calibration_from_dir(d)?,
        Calibration::Bundle(b) => rig_io::calibration_from_bundle(&Bundle::open(b)?)?,
        Calibration::Source => {
            own_calib.ok_or_else(|| cfg_err("calibration", "no plates for this source".into()))?
        }
    };
    let pipe = pipeline(&rig, &calib, config)?;
    let grid = pipe.grid();
    let mcap = McapSink::create(
        McapOptions {
            target: McapTarget::Rotating {
                dir: cfg.mcap.dir.clone(),
                max_bytes: cfg.mcap.rotate_bytes,
                max_age: cfg.mcap.rotate_age,
            },
            chunk_bytes: cfg.mcap.chunk_bytes,
            flush_interval: cfg.mcap.flush_interval,
            low_water_bytes: cfg.mcap.low_water_bytes,
        },
        grid,
        run_info(&rig, &calib, &format!("run {}", config.display()))?,
    )?;
    // As in `replay_with`: the pipeline holds its own tables.
    drop(calib);
    let mut sinks: Vec<Box<dyn RecordSink>> = vec![Box::new(mcap)];
    let stats = Arc::new(Stats::default());
    let telemetry = match &cfg.telemetry {
        Some(t) => {
            let tel = Telemetry::start(
                TelemetryConfig {
                    link: t.link.clone(),
                    system_id: t.system_id,
                    component_id: t.component_id,
                    signing_key: t.signing_key,
                    link_id: t.link_id,
                    command_mode: cfg.bursts == config::Bursts::Command,
                    freestream_name: match &cfg.freestream {
                        config::Freestream::Mavlink { name } => Some(name.clone()),
                        _ => None,
                    },
                    echo: t.echo,
                    warnings: t.warnings.into(),
                },
                stats.clone(),
                capture.clone(),
                freestream_cell.clone(),
            )?;
            sinks.push(Box::new(tel.sink()));
            Some(tel)
        }
        None => None,
    };
    let freestream = match cfg.freestream {
        config::Freestream::Fixed { value_c } => Freestream::Fixed(value_c),
        config::Freestream::Mavlink { .. } => Freestream::Shared(freestream_cell),
        config::Freestream::Source => Freestream::Source,
    };
    let opts = RunOptions {
        ring_slots: cfg.runtime.ring_slots,
        bursts: cfg.bursts.into(),
        capture,
        freestream,
        stats,
        ..RunOptions::default()
    };
    // SIGTERM (systemd stop) and SIGINT end the run cleanly: the open burst is closed
    // and the MCAP finished with its summary, instead of losing the open chunk.
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, Arc::clone(&opts.stop))
            .map_err(|e| RuntimeError::io(Path::new("signal handler"), e))?;
    }
    let report = runtime::run(source, pipe, sinks, opts);
    if let (Some(_), Some(t)) = (&telemetry, &cfg.telemetry) {
        // The link stays up a moment: the ground may still ask for the last bursts.
        std::thread::sleep(std::time::Duration::from_secs_f64(t.linger_s));
    }
    drop(telemetry);
    report
}

#[allow(unused_variables)]
fn camera_source(
    src: &SourceConfig,
    rig: &Rig,
    config: &Path,
) -> Result<Box<dyn FrameSource>, RuntimeError> {
    let (w, h) = (rig.camera.width, rig.camera.height);
    match src {
        #[cfg(feature = "aravis")]
        SourceConfig::Aravis(a) => Ok(Box::new(crate::source::aravis::AravisSource::open(
            crate::source::aravis::AravisOptions {
                device_id: a.device_id.clone(),
                width: w,
                height: h,
                pixel_format: a.pixel_format,
                trigger: a.trigger,
                fps: a.fps,
                buffers: a.buffers,
            },
        )?)),
        #[cfg(feature = "v4l")]
        SourceConfig::V4l(v) => Ok(Box::new(crate::source::v4l::open(
            &v.device, w, h, v.shift,
        )?)),
        _ => Err(RuntimeError::Config {
            path: config.into(),
            key: "source.kind".into(),
            reason: "this build has no driver for it (rebuild with --features aravis / v4l)".into(),
        }),
    }
}

/// `irfront calib intrinsics`: finds the chessboard in every image, calibrates OpenCV's
/// model (chosen by held-out residual) and writes the `[camera]` table to `output`.
pub fn calib_intrinsics(
    board: &str,
    square_mm: f64,
    output: &Path,
    images: &[PathBuf],
) -> Result<irfront_calib::intrinsics::IntrinsicsResult, RuntimeError> {
    use irfront_calib::intrinsics;
    let (cols, rows) = intrinsics::parse_board_size(board)?;
    let result = intrinsics::run(images, cols, rows, square_mm)?;
    intrinsics::write_camera_toml(output, &result.camera)?;
    Ok(result)
}

/// `irfront detect`: the front detection and statistics on images already on the model
/// ([`crate::detect`]), then the CSVs asked for.
pub fn detect(
    opts: &crate::detect::DetectOptions,
) -> Result<crate::detect::DetectReport, RuntimeError> {
    crate::detect::run(opts)
}

/// `irfront calib …`: runs the subcommand and prints what it did (warnings on
/// stderr, one line each).
pub fn calib(cmd: &crate::cli::CalibCommand) -> Result<(), RuntimeError> {
    use crate::cli::CalibCommand;
    use irfront_calib::intrinsics::{self, CameraFileForm};
    match cmd {
        CalibCommand::Intrinsics {
            board,
            square_mm,
            output,
            opencv_yaml,
            ros_yaml,
            report,
            images,
        } => {
            let r = calib_intrinsics(board, *square_mm, output, images)?;
            for w in &r.warnings {
                eprintln!("irfront: warning: {w}");
            }
            println!("{}", r.summary());
            println!("rms_px = {:.6}", r.rms_px);
            println!(
                "model {}; fx {:.3} ± {:.3}, fy {:.3} ± {:.3}, cx {:.3} ± {:.3}, cy {:.3} ± {:.3} px",
                r.model.name(),
                r.camera.fx,
                r.sigma.fx,
                r.camera.fy,
                r.sigma.fy,
                r.camera.cx,
                r.sigma.cx,
                r.camera.cy,
                r.sigma.cy
            );
            println!("wrote {}", output.display());
            for (path, form) in [
                (opencv_yaml, CameraFileForm::OpenCv),
                (ros_yaml, CameraFileForm::Ros),
            ] {
                if let Some(p) = path {
                    intrinsics::write_text(p, &intrinsics::camera_file(&r.camera, form))?;
                    println!("wrote {}", p.display());
                }
            }
            if let Some(d) = report {
                let files = intrinsics::write_report(&r, d)?;
                println!("wrote {} report files into {}", files.len(), d.display());
            }
            Ok(())
        }
        CalibCommand::Convert { to, input, output } => {
            let form: CameraFileForm = to.parse()?;
            intrinsics::convert(input, output, form)?;
            println!("wrote {}", output.display());
            Ok(())
        }
    }
}
