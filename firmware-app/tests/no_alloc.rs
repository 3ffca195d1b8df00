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

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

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
use irfront_tools::sim::SimOptions;

struct Counting;
static BT: AtomicBool = AtomicBool::new(false);
thread_local! { static GUARD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) }; }

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicU64 = AtomicU64::new(0);
/// Sizes of the first allocations counted (to name the culprit in the failure message).
static SIZES: [AtomicU64; 8] = [const { AtomicU64::new(0) }; 8];

fn sizes() -> Vec<u64> {
    SIZES.iter().map(|s| s.load(Ordering::Relaxed)).collect()
}

// SAFETY: forwards to the system allocator unchanged; only counts calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            let i = ALLOCS.fetch_add(1, Ordering::Relaxed) as usize;
            if i < SIZES.len() {
                SIZES[i].store(l.size() as u64, Ordering::Relaxed);
            }
            if BT.load(Ordering::Relaxed) {
                GUARD.with(|g| {
                    if !g.get() {
                        g.set(true);
                        let was = COUNTING.swap(false, Ordering::SeqCst);
                        let bt = std::backtrace::Backtrace::force_capture();
                        let name = std::thread::current().name().map(|s| s.to_string());
                        eprintln!("ALLOC {} in {:?}\n{bt}", l.size(), name);
                        COUNTING.store(was, Ordering::SeqCst);
                        g.set(false);
                    }
                });
            }
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
            COUNTING.store(true, Ordering::SeqCst);
        }
        if self.1 == WARMUP + MEASURED {
            COUNTING.store(false, Ordering::SeqCst);
        }
        self.1 += 1;
        self.0.next_frame(dst)
    }
    fn is_live(&self) -> bool {
        self.0.is_live()
    }
}

mod common;

fn measure(src: Box<dyn FrameSource>, pipe: Pipeline) -> u64 {
    ALLOCS.store(0, Ordering::SeqCst);
    let opts = RunOptions {
        bursts: BurstMode::FramesPerBurst(10),
        report_to_stderr: false,
        tick: std::time::Duration::from_secs(3600),
        ..RunOptions::default()
    };
    let r = run(src, pipe, vec![Box::new(NullSink)], opts).unwrap();
    COUNTING.store(false, Ordering::SeqCst);
    assert!(r.diagnostics.processed >= WARMUP + MEASURED);
    ALLOCS.load(Ordering::SeqCst)
}

fn main() {
    BT.store(std::env::var_os("NOALLOC_BT").is_some(), Ordering::SeqCst);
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
    let pipe = Pipeline::new(&common::small_rig(w, h), &identity_calibration(w, h)).unwrap();
    let n = measure(Box::new(Gate(src, 0)), pipe);
    println!("no_alloc: pattern source {n} allocations in {MEASURED} steady-state frames");
    assert_eq!(
        n,
        0,
        "pattern source: {n} allocations in {MEASURED} steady-state frames, sizes {:?}",
        sizes()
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
    let pipe = Pipeline::new(&rig, &identity_calibration(w, h)).unwrap();
    let n = measure(Box::new(Gate(sim, 0)), pipe);
    println!("no_alloc: sim source {n} allocations in {MEASURED} steady-state frames");
    assert_eq!(
        n,
        0,
        "sim source: {n} allocations in {MEASURED} steady-state frames, sizes {:?}",
        sizes()
    );
    println!("1 passed, 0 failed");
}
