//! Minimum and median wall time of the radiometry stage (decimated and full-resolution
//! low-pass) on one simulator frame, 1 and 2 threads — robust to a shared machine:
//! `cargo run --release -p irfront-tests --example radiometry_min -- [REPS]`.
#![allow(clippy::unwrap_used)]

use irfront_core::Image;
use irfront_core::radiometry::Radiometry;
use irfront_sim::{SimCamera, SimOptions};

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let opts = SimOptions {
        seed: 3,
        bursts: 1,
        frames_per_burst: 1,
        ..SimOptions::default()
    };
    let mut cam = SimCamera::new("flight", opts).unwrap();
    let rig = cam.rig().clone();
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    let (w, h) = (rig.camera.width, rig.camera.height);
    let mut raw = Image::new(w, h, 0u16);
    let info = cam.render_frame(0, &mut raw);
    let (mut t, mut v, mut c) = (
        Image::new(w, h, 0f32),
        Image::new(w, h, 0f32),
        Image::new(w, h, 0f32),
    );
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for (name, full) in [("decimated", false), ("full-res", true)] {
            let mut st = if full {
                Radiometry::new_full_resolution(&calib, &rig.processing).unwrap()
            } else {
                Radiometry::new(&calib, &rig.processing).unwrap()
            };
            let mut ms: Vec<f64> = (0..reps)
                .map(|_| {
                    let t0 = std::time::Instant::now();
                    pool.install(|| {
                        st.process_with_counts(&raw, info.freestream_c, &mut t, &mut v, &mut c)
                            .unwrap()
                    });
                    t0.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            ms.sort_by(f64::total_cmp);
            println!(
                "{threads}T {name:>9}: min {:.3} ms, median {:.3} ms",
                ms[0],
                ms[reps / 2]
            );
        }
    }
}
