//! Prints per-stage wall times of the pipeline on simulator frames:
//! `cargo run --release -p irfront-tests --example stage_timings -- [SCENARIO] [SENSOR_PX]`.
#![allow(clippy::unwrap_used)]

use irfront_core::Image;
use irfront_core::pipeline::Pipeline;
use irfront_sim::{SimCamera, SimOptions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = args.get(1).map(String::as_str).unwrap_or("flight");
    let px: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1024);
    let opts = SimOptions {
        seed: 3,
        bursts: 1,
        frames_per_burst: 6,
        sensor_px: Some(px),
        ..SimOptions::default()
    };
    let mut cam = SimCamera::new(scenario, opts).unwrap();
    let rig = cam.rig().clone();
    let t = std::time::Instant::now();
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    println!(
        "plates + calibration fit: {:.1} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    let mut pipe = Pipeline::new(&rig.to_valid().unwrap(), &calib).unwrap();
    let mut raw = Image::new(rig.camera.width, rig.camera.height, 0u16);
    println!(
        "{:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "frame", "radiom", "fiducial", "pose", "resample", "front", "total ms"
    );
    for i in 0..cam.n_frames() {
        let info = cam.render_frame(i, &mut raw);
        let meta = info.meta(i);
        let t = std::time::Instant::now();
        let o = pipe.process_frame(&raw, meta).unwrap();
        let total = t.elapsed().as_secs_f64() * 1e3;
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        let tm = o.timings;
        println!(
            "{i:>5} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2}",
            ms(tm.radiometry),
            ms(tm.fiducials),
            ms(tm.pose),
            ms(tm.resample),
            ms(tm.front),
            total
        );
    }
    let t = std::time::Instant::now();
    let p = pipe.finish_burst().unwrap();
    println!(
        "burst products: {:.2} ms; dominant x/c {:.4}",
        t.elapsed().as_secs_f64() * 1e3,
        p.summary.dominant_xc
    );
}
