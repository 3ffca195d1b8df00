//! The steady-state frame loop allocates nothing: source → ring → pipeline → record
//! slots → writer thread and back, counted with a global allocator over every thread.
//!
//! Excluded by construction: the sinks (MCAP compression/JSON, CSV, MAVLink are the
//! writer's business; here the writer runs a no-op sink), thread start-up and the
//! warm-up frames (first use of channels and thread-locals). Counting starts when the
//! source delivers frame `WARMUP` and stops at frame `WARMUP + MEASURED`.
//!
//! A `harness = false` test binary: libtest's own threads would otherwise allocate
//! while counting is on.
//!
//! Sources: the test pattern (always), and the simulator `flight` scenario at a small
//! sensor (its renderer draws into the caller's slot).
#![allow(clippy::unwrap_used)]

use irfront::burst::BurstMode;
use irfront::rig_io::identity_calibration;
use irfront::runtime::{RunOptions, run};
use irfront::sink::NullSink;
use irfront::source::pace::Pace;
use irfront::source::pattern::{PatternOptions, PatternSource};
use irfront::source::sim::SimSource;
use irfront::source::{FrameSource, SourceError};
use irfront_core::Image;
use irfront_core::pipeline::{FrameMeta, Pipeline};
use irfront_sim::SimOptions;
use irfront_testkit::CountingAllocator;

#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

const WARMUP: u64 = 25;
const MEASURED: u64 = 40;

/// Wraps a source and switches counting on and off at fixed frame indices.
struct Gate<S>(S, u64);

impl<S: FrameSource> FrameSource for Gate<S> {
    fn size(&self) -> (usize, usize) {
        self.0.size()
    }
    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError> {
        if self.1 == WARMUP {
            A.start_recording();
        }
        if self.1 == WARMUP + MEASURED {
            A.stop_recording();
        }
        self.1 += 1;
        self.0.next_frame(dst)
    }
    fn is_live(&self) -> bool {
        self.0.is_live()
    }
}

mod common;

/// Allocations (all threads) between frames `WARMUP` and `WARMUP + MEASURED`.
fn measure(src: Box<dyn FrameSource>, pipe: Pipeline) -> usize {
    let opts = RunOptions {
        bursts: BurstMode::FramesPerBurst(10),
        report_to_stderr: false,
        tick: std::time::Duration::from_secs(3600),
        ..RunOptions::default()
    };
    let r = run(src, pipe, vec![Box::new(NullSink)], opts).unwrap();
    A.stop_recording();
    assert!(r.diagnostics.processed >= WARMUP + MEASURED);
    A.recorded()
}

fn main() {
    // NOALLOC_BT=1: print a backtrace of every allocation counted.
    A.set_backtraces(std::env::var_os("NOALLOC_BT").is_some());
    // One test function: the counter is global, so the two sources run one after the
    // other.
    let (w, h) = (96, 64);
    let src = PatternSource::new(PatternOptions {
        width: w,
        height: h,
        frames: Some(WARMUP + MEASURED + 10),
        frames_per_burst: 1000,
        fps: None,
        freestream_c: -20.0,
    })
    .unwrap();
    let pipe = Pipeline::new(
        &common::small_rig(w, h).into_valid().unwrap(),
        &identity_calibration(w, h),
    )
    .unwrap();
    let n = measure(Box::new(Gate(src, 0)), pipe);
    println!("no_alloc: pattern source {n} allocations in {MEASURED} steady-state frames");
    assert_eq!(
        n,
        0,
        "pattern source: {n} allocations in {MEASURED} steady-state frames, sizes {:?}",
        A.recorded_sizes()
    );

    let opts = SimOptions {
        bursts: 8,
        frames_per_burst: 10,
        sensor_px: Some(96),
        ..SimOptions::default()
    };
    let sim = SimSource::new("flight", opts, Pace::Fast).unwrap();
    let rig = sim.rig().clone();
    let (w, h) = (rig.camera.width, rig.camera.height);
    let pipe = Pipeline::new(&rig.to_valid().unwrap(), &identity_calibration(w, h)).unwrap();
    let n = measure(Box::new(Gate(sim, 0)), pipe);
    println!("no_alloc: sim source {n} allocations in {MEASURED} steady-state frames");
    assert_eq!(
        n,
        0,
        "sim source: {n} allocations in {MEASURED} steady-state frames, sizes {:?}",
        A.recorded_sizes()
    );
    println!("1 passed, 0 failed");
}
