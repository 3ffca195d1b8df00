//! Front detection + per-frame statistics on a 1649×813 grid image, and the burst
//! products of a 20-frame burst, with 1 and 2 threads.
//! `cargo bench -p irfront-core --bench front`.

use std::time::Instant;

use irfront_core::burst::{BurstAverager, HumanImage};
use irfront_core::front::FrontDetector;
use irfront_core::front::synth::{FrontShape, Synth};
use irfront_core::image::Image;
use irfront_core::pipeline::MAX_FRAMES_PER_BURST;
use irfront_core::records::{BurstSummary, FrontLine};
use irfront_core::stats::{BurstStats, FrameStats};

fn main() {
    let s = Synth {
        pitch: 0.5,
        x_range: (205.0, 1029.0),
        z_half: 203.0,
        front: FrontShape::Sawtooth(500.0),
        wedge: Some((420.0, 60.0)),
        noise: 0.01,
        seed: 11,
    };
    let rig = s.rig(&[10.0, -10.0]);
    let g = s.grid();
    let t = Instant::now();
    let img = s.field();
    println!(
        "synthetic field {}x{}: {:.0} ms",
        g.width,
        g.height,
        t.elapsed().as_secs_f64() * 1e3
    );
    let mut det = FrontDetector::new(&rig.to_valid().expect("valid rig")).expect("detector");
    let mut front = FrontLine::new(g.height);
    let mut fs = FrameStats::for_rig(&rig).expect("stats");
    let mut bs = BurstStats::for_rig(&rig).expect("burst stats");
    let mut avg = BurstAverager::new(g.width, g.height);
    let mut avg_img = Image::new(g.width, g.height, 0.0f32);
    // Normalisation σ = 24 sensor px ≈ 24 mm at 1 mm/px = 48 grid px.
    let mut human = HumanImage::new(g, 48.0).expect("human");
    let mut human_img = Image::new(g.width, g.height, 0u16);
    let mut mf = FrontLine::new(g.height);
    let mut summary = BurstSummary::empty(MAX_FRAMES_PER_BURST);
    println!(
        "detector scratch: {:.1} MB",
        det.scratch_bytes() as f64 / 1e6
    );
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            det.detect(&img, &mut front).expect("detect");
            let n = 5;
            let t = Instant::now();
            let mut st = None;
            let mut fsum = None;
            for _ in 0..n {
                st = Some(det.detect(&img, &mut front).expect("detect"));
                fsum = Some(fs.compute(&front));
            }
            let ms = t.elapsed().as_secs_f64() * 1e3 / n as f64;
            println!("front + statistics, {threads} thread(s): {ms:.2} ms/frame  {st:?} {fsum:?}");
            if let Some(st) = st {
                let t = st.timings;
                let f = |d: std::time::Duration| d.as_secs_f64() * 1e3;
                println!(
                    "  steps (last frame): equalise {:.2}, median {:.2}, low-pass {:.2}, gradient+projection {:.2}, selection {:.2}, coarse pass + decision {:.2} ms (the paper's chain alone {:.2} ms)",
                    f(t.equalise),
                    f(t.median),
                    f(t.lowpass),
                    f(t.gradient),
                    f(t.select),
                    f(t.coarse),
                    f(t.equalise + t.median + t.lowpass + t.gradient + t.select)
                );
            }
            let t = Instant::now();
            for _ in 0..n {
                fs.compute(&front);
            }
            println!("  of which statistics: {:.3} ms", t.elapsed().as_secs_f64() * 1e3 / n as f64);

            let f = fs.compute(&front);
            let t = Instant::now();
            bs.reset(1);
            avg.reset();
            for k in 0..20 {
                avg.add(&img).expect("add");
                bs.add_frame(k as f64 * 0.05, Some((&front, &f)), 0.5);
            }
            let t_acc = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            avg.average(&mut avg_img).expect("avg");
            bs.median_front(&mut mf);
            bs.finish(&mut summary);
            let t_fin = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let level = human.render(&avg_img, &mf, None, &mut human_img).expect("human");
            let t_h = t.elapsed().as_secs_f64() * 1e3;
            println!(
                "burst of 20, {threads} thread(s): accumulate {t_acc:.2} ms, average+stats {t_fin:.2} ms, human image {t_h:.2} ms (DC level {level:.3}); dominant {:.4}",
                summary.dominant_xc
            );
        });
    }
}
