//! The simulated camera's frame loop allocates nothing after warm-up when rendering
//! serially (`set_parallel(false)`), and renders bit-identically either way.
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use irfront_core::Image;
use irfront_tools::sim::{SimCamera, SimOptions};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn serial_frame_loop_does_not_allocate_and_matches_parallel() {
    let opts = SimOptions {
        bursts: 2,
        frames_per_burst: 3,
        sensor_px: Some(96),
        ..SimOptions::default()
    };
    let mut par = SimCamera::new("bugstrike", opts.clone()).unwrap();
    let mut ser = SimCamera::new("bugstrike", opts).unwrap();
    ser.set_parallel(false);
    let mut a = Image::new(96, 96, 0u16);
    let mut b = Image::new(96, 96, 0u16);
    for i in 0..6 {
        par.render_frame(i, &mut a);
        ser.render_frame(i, &mut b);
        assert_eq!(a, b, "frame {i}");
    }
    // Warm: every frame below, including a burst change (raster rebuilt in place).
    let before = ALLOCS.load(Ordering::Relaxed);
    for i in [1, 2, 3, 4, 0, 5, 7] {
        ser.render_frame(i, &mut b);
    }
    let n = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(n, 0, "{n} allocations in the serial frame loop");
}
