//! The runtime's overlapped frame loop (a frame's registration alongside the front
//! detection of the frame before, when the next frame already waits) writes the same
//! records as the plain loop: a simulated vibrating flight of two bursts through
//! `runtime::run` both ways, every frame and burst record compared (all but the stage
//! timings), in order.
#![allow(clippy::unwrap_used)]

use std::sync::{Arc, Mutex};

use irfront::RuntimeError;
use irfront::records::{BurstRecord, FrameRecord};
use irfront::runtime::{RunOptions, run};
use irfront::sink::{LogLevel, RecordSink};
use irfront::source::pace::Pace;
use irfront::source::sim::SimSource;
use irfront_core::pipeline::Pipeline;
use irfront_sim::SimOptions;

struct Recorder(Arc<Mutex<Vec<String>>>);

impl RecordSink for Recorder {
    fn frame(&mut self, rec: &FrameRecord) -> Result<(), RuntimeError> {
        let line = format!(
            "frame {:?} pose {:?} front {:?} xc {:?}",
            rec.meta, rec.pose, rec.front, rec.dominant_xc
        );
        self.0.lock().unwrap().push(line);
        Ok(())
    }
    fn burst(&mut self, rec: &BurstRecord) -> Result<(), RuntimeError> {
        let bits = rec
            .average
            .as_slice()
            .iter()
            .fold(0u64, |h, v| h.rotate_left(5) ^ u64::from(v.to_bits()));
        let line = format!("burst {:?} average {bits:016x}", rec.summary);
        self.0.lock().unwrap().push(line);
        Ok(())
    }
    fn log(&mut self, _level: LogLevel, text: &str) -> Result<(), RuntimeError> {
        self.0.lock().unwrap().push(format!("log {text}"));
        Ok(())
    }
}

fn records(overlap: bool) -> (Vec<String>, u64, u64) {
    let opts = SimOptions {
        seed: 4,
        bursts: 2,
        frames_per_burst: 6,
        sensor_px: Some(256),
        jitter: Some((0.3, 3.0)),
        ..SimOptions::default()
    };
    let mut src = SimSource::new("flight", opts, Pace::Fast).unwrap();
    let rig = src.rig().clone();
    let calib = irfront_calib::radiometric::fit_rendered(src.plates()).unwrap();
    let pipe = Pipeline::new(&rig.into_valid().unwrap(), &calib).unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let sinks: Vec<Box<dyn RecordSink>> = vec![Box::new(Recorder(seen.clone()))];
    let report = run(
        Box::new(src),
        pipe,
        sinks,
        RunOptions {
            overlap,
            report_to_stderr: false,
            ..RunOptions::default()
        },
    )
    .unwrap();
    let seen = seen.lock().unwrap().clone();
    let d = report.diagnostics;
    (seen, d.processed, d.frames_overlapped)
}

#[test]
fn overlapped_runtime_writes_the_same_records() {
    let (plain, n_plain, o_plain) = records(false);
    let (overlapped, n_overlapped, o_overlapped) = records(true);
    assert_eq!((n_plain, n_overlapped), (12, 12));
    assert_eq!(o_plain, 0);
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cpus > 1 {
        // The simulator renders a 256² frame faster than the pipeline takes it: the
        // next frame waits, so frames overlap (all but the first of each burst, at most).
        assert!(o_overlapped > 0, "no frame overlapped");
        assert!(o_overlapped <= 10, "{o_overlapped}");
    }
    assert_eq!(plain.iter().filter(|l| l.starts_with("burst")).count(), 2);
    assert_eq!(plain.len(), overlapped.len());
    for (i, (a, b)) in plain.iter().zip(&overlapped).enumerate() {
        assert_eq!(a, b, "record {i} differs");
    }
}
