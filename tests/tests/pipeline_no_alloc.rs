//! Fixed memory: after a warm-up burst, the whole pipeline — radiometry, fiducials,
//! pose, grid map, Lanczos, front, statistics, burst average and human image — runs
//! frames and closes bursts without a single heap allocation (counting allocator); also
//! with the optional super-resolved average on (`[processing] superres_factor = 2`), and
//! overlapped (`Pipeline::push_frame`: a frame's registration alongside the detection of
//! the frame before, a `rayon::join` per frame).
//!
//! The frames are rendered by the simulator before counting starts; the pipeline runs
//! inside a dedicated rayon pool, as the runtime's processing thread does (a thread
//! outside the pool would go through rayon's injector queue, which allocates blocks).
#![allow(clippy::unwrap_used)]

use irfront_core::Image;
use irfront_core::pipeline::Pipeline;
use irfront_sim::{SimCamera, SimOptions};
use irfront_testkit::CountingAllocator;

#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

/// One test for both configurations, run one after the other: the allocator counts
/// every thread of the process, and libtest would run two tests side by side.
#[test]
fn steady_state_pipeline_does_not_allocate() {
    steady_state(0, false);
    steady_state(2, false);
    steady_state(0, true);
}

fn steady_state(superres_factor: usize, overlap: bool) {
    let opts = SimOptions {
        seed: 5,
        bursts: 2,
        frames_per_burst: 3,
        sensor_px: Some(384),
        ..SimOptions::default()
    };
    let mut cam = SimCamera::new("flight", opts).unwrap();
    let mut rig = cam.rig().clone();
    rig.processing.superres_factor = superres_factor;
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    let mut frames = Vec::new();
    for i in 0..cam.n_frames() {
        let mut raw = Image::new(rig.camera.width, rig.camera.height, 0u16);
        let info = cam.render_frame(i, &mut raw);
        frames.push((raw, info.meta(i)));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        let mut pipe = Pipeline::new(&rig.to_valid().unwrap(), &calib).unwrap();
        let mut run_burst = |b: i64| {
            let mut posed = 0;
            for (raw, meta) in frames.iter().filter(|(_, m)| m.burst == b) {
                if overlap {
                    let p = pipe.push_frame(raw, *meta);
                    p.registered.unwrap();
                    if let Some(out) = p.previous {
                        posed += usize::from(out.unwrap().pose.is_ok());
                    }
                    continue;
                }
                let out = pipe.process_frame(raw, *meta).unwrap();
                if out.pose.is_err() {
                    eprintln!("no pose: {:?} candidates {}", out.pose, out.n_candidates);
                }
                posed += usize::from(out.pose.is_ok());
            }
            if let Some(out) = pipe.flush() {
                posed += usize::from(out.unwrap().pose.is_ok());
            }
            let p = pipe.finish_burst().unwrap();
            assert!(p.summary.dominant_xc.is_finite());
            assert_eq!(p.superres.is_some(), superres_factor > 0);
            posed
        };
        let b0 = frames[0].1.burst;
        let b1 = frames.last().unwrap().1.burst;
        assert_eq!(run_burst(b0), 3, "warm-up burst posed");
        let (posed, n) = A.count_in(|| run_burst(b1));
        assert_eq!(posed, 3);
        assert_eq!(n, 0, "allocations in the steady-state frame loop");
    });
}
