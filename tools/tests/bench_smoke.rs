//! Smoke test of the benchmark harness: a tiny run (sensor 256, 2 frames, one warm-up
//! frame, a 2-thread pool, no OpenCV) must produce every timing and sane accuracy
//! figures. (One thread count only: the grid is full-size whatever the sensor, so each
//! pass costs ~1 s in the dev profile; the 1-thread pool runs the same code.)
#![allow(clippy::unwrap_used)]

use irfront_tools::bench::table::{format_accuracy, format_table};
use irfront_tools::bench::{BenchConfig, kernels::KERNELS, run};

#[test]
fn tiny_run_produces_every_number() {
    let cfg = BenchConfig {
        sensor_px: 256,
        frames: 2,
        warmup_frames: 1,
        threads: vec![2],
        opencv: false,
        ..BenchConfig::default()
    };
    let r = run(&cfg).unwrap();
    assert_eq!(r.pipeline.len(), 1);
    for p in &r.pipeline {
        assert_eq!(p.frame_total.n, 2);
        assert!(p.frame_total.median_ms > 0.0);
        // 2 frames overlapped: one call finishes the first while registering the second.
        assert_eq!(p.frame_overlapped.n, 1);
        assert!(p.radiometry.median_ms > 0.0);
        assert_eq!(p.finish_burst.n, 1);
    }
    assert_eq!(r.kernels.len(), KERNELS.len());
    for k in &r.kernels {
        assert!(k.timing.n > 0, "{} at {}T has no samples", k.id, k.threads);
    }
    let a = &r.accuracy;
    assert_eq!(a.frames_posed, 2, "{a:?}");
    assert!(a.corner_rms_px < 0.5, "{a:?}");
    assert!(a.pose_mapping_median_px < 2.0, "{a:?}");
    assert!(a.dominant_xc_err.abs() < 0.05, "{a:?}");
    assert!(r.opencv.is_none() && r.opencv_error.is_none());
    let table = format_table(&r);
    assert!(table.contains("GaussianBlur σ24") && table.contains("end-to-end"));
    assert!(format_accuracy(&r).contains("corner RMS"));
    let json = serde_json::to_string(&r).unwrap();
    assert!(json.contains("\"frame_total\""));
}

#[test]
fn rejects_bad_options() {
    let cfg = BenchConfig {
        frames: 0,
        ..BenchConfig::default()
    };
    assert!(run(&cfg).is_err());
    let cfg = BenchConfig {
        threads: vec![0],
        ..BenchConfig::default()
    };
    assert!(run(&cfg).is_err());
}

/// The Python side on the same tiny case, where cv2 is installed (skipped otherwise):
/// every OpenCV row comes back and lands in the table.
#[test]
fn opencv_side_runs_when_available() {
    if !irfront_tools::bench::opencv::opencv_available("python3") {
        eprintln!("python3 with cv2 and numpy not available: skipped");
        return;
    }
    let cfg = BenchConfig {
        sensor_px: 256,
        frames: 1,
        warmup_frames: 0,
        threads: vec![2],
        opencv: true,
        opencv_frames: 1,
        ..BenchConfig::default()
    };
    let r = run(&cfg).unwrap();
    assert!(r.opencv_error.is_none(), "{:?}", r.opencv_error);
    let cv = r.opencv.as_ref().unwrap();
    let rows = &cv.timings[&2];
    for id in [
        "gauss_s2",
        "gauss_s8",
        "gauss_s24",
        "median3",
        "median5",
        "sobel",
        "equalize_hist_8u",
        "remap_lanczos4",
        "solvepnp_iterative",
        "fiducial_contours",
    ] {
        assert!(rows.get(id).is_some_and(|t| t.n == 1), "{id}: {rows:?}");
    }
    assert!(format_table(&r).contains("OpenCV 2T"));
}
