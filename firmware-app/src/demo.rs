//! `irfront demo` (cargo feature `sim`): the built-in simulated flight through the
//! aircraft code path — the same pipeline, MCAP writer and telemetry as `irfront run`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicU64;
use std::time::Duration;

use irfront_sim::SimOptions;

use crate::RuntimeError;
use crate::app::{pipeline, run_info};
use crate::burst::CaptureControl;
use crate::diagnostics::Stats;
use crate::mcap_log::{McapOptions, McapSink};
use crate::rig_io;
use crate::runtime::{self, RunOptions, RunReport};
use crate::sink::{PrintSink, RecordSink};
use crate::source::pace::Pace;
use crate::source::sim::SimSource;
use crate::telemetry::{LinkSpec, Telemetry, TelemetryConfig, frames::COMP_ID_CAMERA};

/// Settings of `irfront demo`.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Serial device for the MAVLink telemetry.
    pub serial: Option<PathBuf>,
    /// Baud rate.
    pub baud: u32,
    /// MCAP path (default: a temporary file).
    pub output: Option<PathBuf>,
    /// Simulated sensor size, px.
    pub sensor_px: usize,
    /// Bursts.
    pub bursts: usize,
    /// Frames per burst.
    pub frames_per_burst: usize,
}

/// `irfront demo`: the simulated flight through the aircraft path; returns the MCAP path.
pub fn demo(o: &DemoOptions) -> Result<(PathBuf, RunReport), RuntimeError> {
    let opts = SimOptions {
        seed: 1,
        bursts: o.bursts,
        frames_per_burst: o.frames_per_burst,
        sensor_px: Some(o.sensor_px),
        ..SimOptions::default()
    };
    let mut src = SimSource::new("flight", opts, Pace::Fast)?;
    let rig = src.rig().clone();
    let calib = rig_io::calibration_from_sim(src.plates())?;
    let pipe = pipeline(&rig, &calib, Path::new("simulated flight rig"))?;
    let path = o.output.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("irfront-demo-{}.mcap", std::process::id()))
    });
    println!("irfront demo: MCAP log {}", path.display());
    let mcap = McapSink::create(
        McapOptions::file(&path),
        pipe.grid(),
        run_info(&rig, &calib, "demo (simulated flight)")?,
    )?;
    let stats = Arc::new(Stats::default());
    let mut sinks: Vec<Box<dyn RecordSink>> = vec![Box::new(mcap), Box::new(PrintSink)];
    let telemetry = match &o.serial {
        None => None,
        Some(dev) => {
            let t = Telemetry::start(
                TelemetryConfig {
                    link: LinkSpec::Serial {
                        path: dev.clone(),
                        baud: o.baud,
                    },
                    system_id: 1,
                    component_id: COMP_ID_CAMERA,
                    signing_key: None,
                    link_id: 0,
                    command_mode: false,
                    freestream_name: None,
                    echo: false,
                    warnings: Default::default(),
                },
                stats.clone(),
                CaptureControl::new(),
                Arc::new(AtomicU64::new(f64::NAN.to_bits())),
            )?;
            if !t.wait_connected(Duration::from_secs(3)) {
                eprintln!(
                    "irfront demo: {} not open yet; telemetry will retry",
                    dev.display()
                );
            }
            sinks.push(Box::new(t.sink()));
            Some(t)
        }
    };
    let opts = RunOptions {
        stats,
        ..RunOptions::default()
    };
    let report = runtime::run(Box::new(src), pipe, sinks, opts)?;
    if let Some(mut t) = telemetry {
        // One more heartbeat period so the ground sees the link alive after the last burst.
        std::thread::sleep(Duration::from_millis(1100));
        t.stop();
    }
    Ok((path, report))
}
