//! Fiducial detection timing on a synthetic 1024² frame: full search and tracked search,
//! with corner accuracy against the true projected corners, and a check (by a counting
//! global allocator) that detection does not allocate.
//!
//! `cargo bench -p irfront-core --bench fiducial` (or `cargo run --release` style:
//! `cargo bench -p irfront-core --bench fiducial -- --quick` for fewer runs).
//! It also writes the frame and its truth to `$IRFRONT_FIDUCIAL_DUMP` (default
//! `/tmp/irfront_fiducial_1024`) `.f32` (raw little-endian, row-major) and `.json`,
//! for `core/benches/opencv_fiducial.py` to run OpenCV on the same pixels.

use std::time::{Duration, Instant};

use heapless::Vec as HVec;
use irfront_core::Image;
use irfront_core::fiducial::boxblur::BoxBlur3;
use irfront_core::fiducial::contour::BorderTracer;
use irfront_core::fiducial::prefilter::{HighPass, Prefilter};
use irfront_core::fiducial::search::Searcher;
use irfront_core::fiducial::synth::Scene;
use irfront_core::fiducial::{
    DetectStats, FiducialConfig, FiducialDetector, MAX_CANDIDATES, SearchMode,
};
use irfront_core::kernels::{GaussianBlur, median3, sobel};
use irfront_core::quad::Quad;
use irfront_core::rig::Polarity;
use irfront_testkit::CountingAllocator;

/// Counts allocations made through the global allocator.
#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

fn corner_rms(found: &[Quad], truth: &[[[f64; 2]; 4]]) -> (usize, f64) {
    let (mut n, mut ss) = (0, 0.0);
    for t in truth {
        let c = [
            t.iter().map(|p| p[0]).sum::<f64>() / 4.0,
            t.iter().map(|p| p[1]).sum::<f64>() / 4.0,
        ];
        let Some(q) = found
            .iter()
            .find(|q| (q.centroid[0] - c[0]).hypot(q.centroid[1] - c[1]) < 10.0)
        else {
            continue;
        };
        let best = (0..4)
            .map(|s| {
                (0..4)
                    .map(|k| {
                        let (a, b) = (q.corners[(k + s) % 4], t[k]);
                        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
                    })
                    .sum::<f64>()
            })
            .fold(f64::INFINITY, f64::min);
        n += 1;
        ss += best;
    }
    (n, (ss / (4 * n.max(1)) as f64).sqrt())
}

fn stats(mut v: Vec<Duration>) -> (Duration, Duration) {
    v.sort();
    (v[0], v[v.len() / 2])
}

/// Per-step cost on one 108² tracking window (the size a 51 px fiducial gets).
fn breakdown(img: &Image<f32>, cfg: &FiducialConfig, centre: [f64; 2]) {
    let s = 108;
    let mut win = Image::new(s, s, 0.0f32);
    for y in 0..s {
        let (u0, v0) = (centre[0] as usize - s / 2, centre[1] as usize - s / 2);
        win.row_mut(y).copy_from_slice(&img.row(v0 + y)[u0..u0 + s]);
    }
    let mut a = Image::new(s, s, 0.0f32);
    let mut b = Image::new(s, s, 0.0f32);
    let mut c = Image::new(s, s, 0.0f32);
    let mut bb = BoxBlur3::new(s, s, cfg.highpass_sigma_px).expect("blur");
    let mut g = GaussianBlur::new(s, s, cfg.smooth_sigma_px).expect("blur");
    let mut pre = Prefilter::new(cfg, HighPass::Blur, s, s).expect("prefilter");
    let mut tr = BorderTracer::new(s, s, 4096);
    let time = |f: &mut dyn FnMut()| {
        (0..20)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed()
            })
            .min()
            .expect("runs")
    };
    let t_box = time(&mut || bb.process(&win, &mut a).expect("blur"));
    let t_med = time(&mut || median3(&win, &mut b).expect("median"));
    let t_gauss = time(&mut || g.process(&win, &mut b).expect("blur"));
    let t_sobel = time(&mut || sobel(&win, &mut b, &mut c).expect("sobel"));
    let t_pre = time(&mut || pre.process(&win).expect("prefilter"));
    let peak = pre
        .filtered
        .as_slice()
        .iter()
        .fold(0.0f32, |m, &v| m.max(v));
    let t_trace = time(&mut || {
        for l in 0..cfg.n_levels {
            tr.begin(peak * (0.08 + 0.07 * l as f32));
            while tr.next(&pre.filtered).is_some() {}
        }
    });
    println!(
        "one {s}² window: box high-pass {t_box:.1?}, median3 {t_med:.1?}, gaussian {t_gauss:.1?}, sobel {t_sobel:.1?} (prefilter total {t_pre:.1?}); {} levels of border following {t_trace:.1?}",
        cfg.n_levels
    );
    let mut searcher = Searcher::new(cfg, HighPass::Mean, s, s).expect("searcher");
    let mut found: HVec<Quad, MAX_CANDIDATES> = HVec::new();
    let mut st = DetectStats::default();
    let t_search = time(&mut || {
        found.clear();
        searcher
            .run(&win, cfg, [0.0, 0.0], &mut found, &mut st)
            .expect("search")
    });
    let t_kernels = t_med + t_gauss + t_sobel;
    println!(
        "one {s}² window search {t_search:.1?} ({} found): shared kernels (median3 + gaussian + sobel) {t_kernels:.1?}, fiducial code {:.1?}",
        found.len(),
        t_search.saturating_sub(t_kernels)
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (n_full, n_tracked) = if quick { (2, 5) } else { (5, 30) };
    let scene = Scene::standard(1024, Polarity::Bright, 15.0);
    let img = scene.render();
    let truth = scene.true_corners();
    let rig = scene.rig();
    let mut det = FiducialDetector::new(&rig, 1024, 1024).expect("detector");
    let mut out: HVec<Quad, MAX_CANDIDATES> = HVec::new();

    let dump = std::env::var("IRFRONT_FIDUCIAL_DUMP")
        .unwrap_or_else(|_| "/tmp/irfront_fiducial_1024".to_string());
    let bytes: Vec<u8> = img
        .as_slice()
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let cfg = det.config();
    let json = format!(
        "{{\"width\": 1024, \"height\": 1024, \"corners\": {truth:?}, \"highpass_sigma_px\": {}, \"smooth_sigma_px\": {}, \"n_levels\": {}, \"level_range\": [{}, {}], \"rdp_frac\": {}}}",
        cfg.highpass_sigma_px,
        cfg.smooth_sigma_px,
        cfg.n_levels,
        cfg.level_range.0,
        cfg.level_range.1,
        cfg.rdp_frac
    );
    if std::fs::write(format!("{dump}.f32"), &bytes).is_ok()
        && std::fs::write(format!("{dump}.json"), json).is_ok()
    {
        println!("wrote {dump}.f32 / .json");
    }

    // Timed inside dedicated rayon pools, as the runtime's processing thread runs (a
    // caller outside the pool goes through rayon's injector queue, which allocates a
    // block every few dozen injected jobs).
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        println!("--- {threads} thread(s)");
        pool.install(|| timed(&mut det, &img, &truth, &mut out, n_full, n_tracked));
    }
}

fn timed(
    det: &mut FiducialDetector,
    img: &Image<f32>,
    truth: &[[[f64; 2]; 4]],
    out: &mut HVec<Quad, MAX_CANDIDATES>,
    n_full: usize,
    n_tracked: usize,
) {
    // Warm up (first touch of every buffer).
    det.detect_full(img, out).expect("detect");
    let prev: Vec<Quad> = out.iter().copied().collect();
    det.detect_tracked(img, &prev, out).expect("detect");
    let scratch = det.scratch_bytes();

    let c0 = A.allocations();
    det.detect_full(img, out).expect("detect");
    let c1 = A.allocations();
    det.detect_tracked(img, &prev, out).expect("detect");
    let c2 = A.allocations();
    println!("allocations: full {}, tracked {}", c1 - c0, c2 - c1);
    let mut full = Vec::with_capacity(n_full);
    let mut tracked = Vec::with_capacity(n_tracked);
    let a0 = A.allocations();
    for _ in 0..n_full {
        let t = Instant::now();
        det.detect_full(img, out).expect("detect");
        full.push(t.elapsed());
    }
    let (n_full_found, rms_full) = corner_rms(out, truth);
    let mut mode = SearchMode::Full;
    let mut px_tracked = 0;
    for _ in 0..n_tracked {
        let t = Instant::now();
        let st = det.detect_tracked(img, &prev, out).expect("detect");
        mode = st.mode;
        px_tracked = st.pixels_searched;
        tracked.push(t.elapsed());
    }
    let allocs = A.allocations() - a0;
    let (n_tr_found, rms_tr) = corner_rms(out, truth);
    let (fmin, fmed) = stats(full);
    let (tmin, tmed) = stats(tracked);
    println!(
        "fiducial 1024²: full search    min {fmin:>10.3?} median {fmed:>10.3?}  ({n_full_found}/3 found, corner RMS {rms_full:.4} px)"
    );
    println!(
        "fiducial 1024²: tracked ({mode:?}) min {tmin:>10.3?} median {tmed:>10.3?}  ({n_tr_found}/3 found, corner RMS {rms_tr:.4} px, {px_tracked} px filtered)"
    );
    println!(
        "scratch {:.1} MiB (unchanged: {}), allocations during detection: {allocs}",
        scratch as f64 / (1 << 20) as f64,
        det.scratch_bytes() == scratch
    );
    let c0 = [
        truth[0].iter().map(|p| p[0]).sum::<f64>() / 4.0,
        truth[0].iter().map(|p| p[1]).sum::<f64>() / 4.0,
    ];
    breakdown(img, det.config(), c0);
    assert_eq!(allocs, 0, "detection allocated");
    assert_eq!(det.scratch_bytes(), scratch, "scratch grew");
}
