//! The simulated camera's frame loop allocates nothing after warm-up when rendering
//! serially (`set_parallel(false)`), and renders bit-identically either way.
#![allow(clippy::unwrap_used)]

use irfront_core::Image;
use irfront_sim::{SimCamera, SimOptions};
use irfront_testkit::CountingAllocator;

#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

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
    let ((), n) = A.count_in(|| {
        for i in [1, 2, 3, 4, 0, 5, 7] {
            ser.render_frame(i, &mut b);
        }
    });
    assert_eq!(n, 0, "{n} allocations in the serial frame loop");
    // Report (not assert) what rayon's pool does on the parallel path.
    let ((), n) = A.count_in(|| {
        for i in [1, 2, 3, 4, 0, 5, 7] {
            par.render_frame(i, &mut a);
        }
    });
    eprintln!("parallel path: {n} allocations over 7 frames");
}
