//! Wall time (min of N) of the float histogram equalisation on a grid-sized smooth image
//! with holes: `cargo run --release -p irfront-tests --example histeq_cost -- [REPS]`.
#![allow(clippy::unwrap_used)]

use irfront_core::Image;
use irfront_core::kernels::HistEq;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let (w, h) = (1649, 813);
    let mut src = Image::new(w, h, 0f32);
    for y in 0..h {
        for x in 0..w {
            let v = if x < 100 || y > 780 {
                f32::NAN
            } else {
                0.02 * ((x as f32) * 0.01).sin()
                    + 0.05 * (x > 900) as u8 as f32
                    + 0.001 * ((x * 7 + y * 13) % 17) as f32
            };
            src.set(x, y, v);
        }
    }
    let mut dst = Image::new(w, h, 0f32);
    let mut heq = HistEq::new(w, h);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut ms: Vec<f64> = (0..reps)
            .map(|_| {
                let t = std::time::Instant::now();
                pool.install(|| heq.process(&src, &mut dst).unwrap());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        println!(
            "{threads}T: min {:.3} ms median {:.3} ms",
            ms[0],
            ms[reps / 2]
        );
    }
}
