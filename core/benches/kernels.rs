//! Kernel and front-end timings on 1024² f32 (plain binary; criterion is not a
//! dependency). `cargo bench -p irfront-core --bench kernels`
//!
//! Prints ms per call (best of several runs) for every kernel, fast path on 1 and 2
//! threads (local rayon pools) and the scalar reference on 1, then the whole radiometric
//! front-end, and heap allocations per call of each fast path (a counting allocator).
//! The OpenCV side-by-side is `core/benches/opencv_kernels.py`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use irfront_core::Image;
use irfront_core::kernels::{
    GaussianBlur, HistEq, median3, median3_reference, median5, median5_reference, sobel,
    sobel_reference,
};
use irfront_core::radiometry::lut::PlanckLut;
use irfront_core::radiometry::{BadPixel, PlanckCurve, RadiometricCalibration, Radiometry};
use irfront_core::rig::ProcessingSpec;
use irfront_testkit::CountingAllocator;
use irfront_testkit::bench::thread_cpu_ns;
use irfront_testkit::rng::{Generator, XorShift64};

#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

const N: usize = 1024;

fn time(mut f: impl FnMut()) -> (f64, f64) {
    f(); // warm-up
    let a0 = A.allocations();
    let mut best = Duration::MAX;
    let start = Instant::now();
    let mut runs = 0usize;
    while runs < 5 || (start.elapsed() < Duration::from_millis(400) && runs < 200) {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed());
        runs += 1;
    }
    let allocs = (A.allocations() - a0) as f64 / runs as f64;
    (best.as_secs_f64() * 1e3, allocs)
}

/// Best on-CPU time per call, ms, of `f` run on the calling thread (use inside a
/// 1-thread pool): unlike wall time it is not inflated when a loaded machine preempts
/// the run (longer calls are preempted more often).
fn cpu_time(mut f: impl FnMut()) -> f64 {
    f();
    let mut best = u64::MAX;
    for _ in 0..8 {
        let c = thread_cpu_ns();
        f();
        best = best.min(thread_cpu_ns() - c);
    }
    best as f64 * 1e-6
}

fn once(mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e3
}

fn image() -> Image<f32> {
    let mut rng = XorShift64::new(0x2545_F491_4F6C_DD1D);
    let data = (0..N * N)
        .map(|i| {
            let (x, y) = ((i % N) as f32, (i / N) as f32);
            20.0 + 5.0 * (x * 0.01).sin() * (y * 0.013).cos() + rng.uniform_f32()
        })
        .collect();
    Image::from_vec(N, N, data).unwrap_or_else(|_| Image::new(N, N, 0.0))
}

fn row(
    name: &str,
    fast: impl FnMut() + Send,
    reference: Option<&mut (dyn FnMut() + Send)>,
    pools: &[rayon::ThreadPool],
) {
    let mut fast = fast;
    let (t1, a1) = pools[0].install(|| time(&mut fast));
    let (t2, a2) = pools[1].install(|| time(&mut fast));
    let c1 = pools[0].install(|| cpu_time(&mut fast));
    let r = reference.map(|f| pools[0].install(|| once(f)));
    let rs = r.map_or("        -".into(), |r| format!("{r:9.2}"));
    println!(
        "{name:<28} {t1:9.3} {t2:9.3} {c1:9.3} {rs}   {:.1}/{:.1}",
        a1, a2
    );
}

fn main() {
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("pool")
        })
        .collect();
    let src = image();
    let mut dst = Image::new(N, N, 0.0f32);
    let mut dst2 = Image::new(N, N, 0.0f32);
    println!("1024x1024 f32, ms per call: wall best of runs on 1 and 2 threads, on-CPU best");
    println!("of 8 on 1 thread (robust to preemption on a loaded machine; '-' = below the");
    println!("scheduler tick, use the wall figure); reference timed once");
    println!(
        "{:<28} {:>9} {:>9} {:>9} {:>9}   allocs/call (1T/2T)",
        "kernel", "fast 1T", "fast 2T", "cpu 1T", "ref 1T"
    );
    let front_only = std::env::var("FRONT_ONLY").is_ok();
    if front_only {
        front_end(&pools, &src);
        return;
    }
    if !front_only {
        let rg = irfront_core::kernels::recursive::RecursiveGaussian::new(24.0);
        let mut tmp = vec![0.0f32; N * N];
        let (tv, _) =
            pools[0].install(|| time(|| rg.vertical_to_blocks(src.as_slice(), N, N, &mut tmp)));
        let d = dst.as_mut_slice();
        let (th, _) = pools[0].install(|| time(|| rg.horizontal_from_blocks(&tmp, N, N, d)));
        println!("recursive gaussian passes (1T): vertical {tv:.3} ms, horizontal {th:.3} ms");
    }
    for sigma in [2.0f32, 8.0, 24.0].into_iter().filter(|_| !front_only) {
        let mut g = GaussianBlur::new(N, N, sigma).expect("blur");
        let mut gr = g.clone();
        let (s, d) = (&src, &mut dst);
        let mut d2 = Image::new(N, N, 0.0);
        row(
            &format!("gaussian sigma {sigma}"),
            || g.process(s, d).expect("blur"),
            Some(&mut || gr.process_reference(s, &mut d2).expect("ref")),
            &pools,
        );
    }
    if !front_only {
        let mut holes = src.clone();
        for y in 0..N {
            for x in 0..N / 8 {
                holes.set(x, y, f32::NAN);
            }
        }
        let mut g = GaussianBlur::new(N, N, 24.0).expect("blur");
        let d = &mut dst;
        row(
            "gaussian masked sigma 24",
            || g.process_masked(&holes, d).expect("m"),
            None,
            &pools,
        );
    }
    if !front_only {
        let d = &mut dst;
        let mut d2 = Image::new(N, N, 0.0);
        row(
            "median 3x3",
            || median3(&src, d).expect("m"),
            Some(&mut || median3_reference(&src, &mut d2).expect("m")),
            &pools,
        );
    }
    {
        let d = &mut dst;
        let mut d2 = Image::new(N, N, 0.0);
        row(
            "median 5x5",
            || median5(&src, d).expect("m"),
            Some(&mut || median5_reference(&src, &mut d2).expect("m")),
            &pools,
        );
    }
    {
        let (gx, gy) = (&mut dst, &mut dst2);
        let (mut rx, mut ry) = (Image::new(N, N, 0.0), Image::new(N, N, 0.0));
        row(
            "sobel",
            || sobel(&src, gx, gy).expect("s"),
            Some(&mut || sobel_reference(&src, &mut rx, &mut ry).expect("s")),
            &pools,
        );
    }
    {
        let mut he = HistEq::new(N, N);
        let mut hr = HistEq::new(N, N);
        let d = &mut dst;
        let mut d2 = Image::new(N, N, 0.0);
        row(
            "histeq f32",
            || he.process(&src, d).expect("h"),
            Some(&mut || hr.process_reference(&src, &mut d2).expect("h")),
            &pools,
        );
        let raw = Image::from_vec(
            N,
            N,
            src.as_slice().iter().map(|v| (v * 1000.0) as u16).collect(),
        )
        .expect("raw");
        let mut out = Image::new(N, N, 0u16);
        let mut he = HistEq::new(N, N);
        row(
            "histeq u16",
            || he.equalize_u16(&raw, &mut out).expect("h"),
            None,
            &pools,
        );
    }
    // LUT vs the exact Planck inverse.
    let curve = PlanckCurve {
        r: 1.46e6,
        b: 1500.0,
        f: 1.0,
        o: -1336.0,
    };
    {
        let lut = PlanckLut::new(curve, 0.0, 16383.0);
        let counts: Vec<f32> = (0..N * N).map(|i| 2000.0 + (i % 12000) as f32).collect();
        let mut out = vec![0.0f32; N * N];
        let (tl, _) = time(|| {
            for (o, &c) in out.iter_mut().zip(&counts) {
                *o = lut.kelvin(c);
            }
            black_box(&out);
        });
        let (te, _) = time(|| {
            for (o, &c) in out.iter_mut().zip(&counts) {
                *o = curve.temperature_k(c as f64) as f32;
            }
            black_box(&out);
        });
        println!("radiometry LUT vs exact      {tl:9.3} {te:9.3}   (1T, table / ln)");
    }
    front_end(&pools, &src);
}

/// The whole radiometric front-end on a synthetic 1024² calibration.
fn front_end(pools: &[rayon::ThreadPool], src: &Image<f32>) {
    let curve = PlanckCurve {
        r: 1.46e6,
        b: 1500.0,
        f: 1.0,
        o: -1336.0,
    };
    let (mut dst, mut dst2) = (Image::new(N, N, 0.0f32), Image::new(N, N, 0.0f32));
    // The whole front-end.
    let n = N * N;
    let calib = RadiometricCalibration {
        width: N,
        height: N,
        gain: (0..n)
            .map(|i| 1.0 + 0.02 * ((i % 13) as f32 / 13.0 - 0.5))
            .collect(),
        offset: (0..n)
            .map(|i| 10.0 * ((i % 7) as f32 / 7.0 - 0.5))
            .collect(),
        bad: (0..n)
            .map(|i| {
                if i % 997 == 0 {
                    BadPixel::Dead
                } else {
                    BadPixel::Good
                }
            })
            .collect(),
        curve,
        plate_residual_k: vec![],
    };
    let mut st = Radiometry::new(&calib, &ProcessingSpec::default()).expect("stage");
    let raw = Image::from_vec(
        N,
        N,
        src.as_slice()
            .iter()
            .map(|&t| curve.counts(t as f64 + 273.15) as u16)
            .collect(),
    )
    .expect("raw");
    if std::env::var("FRONT_DIAG").is_ok() {
        let stats = st.process(&raw, 10.0, &mut dst, &mut dst2).expect("front");
        println!("stats {stats:?}");
        let mut g = GaussianBlur::new(N, N, 24.0).expect("g");
        let mut lowp = Image::new(N, N, 0.0);
        let (tb, _) = time(|| g.process(&dst, &mut lowp).expect("g"));
        let (tb2, _) = time(|| g.process(src, &mut lowp).expect("g"));
        let sub = dst.as_slice().iter().filter(|v| v.is_subnormal()).count();
        println!(
            "blur of temp {tb:.3} blur of src {tb2:.3}; subnormal {sub}; t[0..4] {:?}",
            &dst.as_slice()[..4]
        );
    }
    let (t, v) = (&mut dst, &mut dst2);
    row(
        "front-end (sigma 24)",
        || {
            st.process(&raw, 10.0, t, v).expect("front");
        },
        None,
        pools,
    );
}
