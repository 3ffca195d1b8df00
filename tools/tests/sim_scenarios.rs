//! End-to-end checks of the simulator on small sensors.

use std::time::Instant;

use irfront_core::Image;
use irfront_tools::sim::{SimCamera, SimOptions};

fn opts(px: usize) -> SimOptions {
    SimOptions {
        seed: 7,
        bursts: 2,
        frames_per_burst: 2,
        sensor_px: Some(px),
        occlude_fiducial: None,
        truth_samples: 64,
    }
}

#[test]
#[ignore = "timing report; run with --ignored --nocapture"]
fn timing_report() {
    for px in [256usize, 1024] {
        for name in ["flight", "tunnel"] {
            let t0 = Instant::now();
            let mut cam = SimCamera::new(name, opts(px)).unwrap();
            let t_new = t0.elapsed().as_secs_f64();
            let mut img = Image::new(px, px, 0u16);
            let t1 = Instant::now();
            cam.render_frame(0, &mut img);
            let t_first = t1.elapsed().as_secs_f64();
            let t2 = Instant::now();
            cam.render_frame(1, &mut img);
            let t_frame = t2.elapsed().as_secs_f64();
            eprintln!(
                "{name} {px}: new {t_new:.3} s, first frame (raster) {t_first:.3} s, next frame {t_frame:.3} s"
            );
        }
    }
}
