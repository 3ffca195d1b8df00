//! Peer test of issue 12: irfront's calibration against OpenCV's on the same hard
//! simulated infrared set ([`ir_set`]: 9×6 board, 40 mm squares, low-emissivity dark
//! squares, k1 ≈ −0.35 rational lens, tilts up to 60°, boards touching the image
//! edges, 0.5 px blur, noise, gain/offset non-uniformity, vignetting), written as
//! 16-bit PGM to a temp dir. `tests/python/opencv_calibrate.py` runs OpenCV's own
//! corners (findChessboardCorners/SB + cornerSubPix) and
//! `cv2.calibrateCamera(CALIB_RATIONAL_MODEL)`; irfront runs `intrinsics::run` on
//! the same files. Both are printed side by side.
//!
//! Asserts (the issue's "done when"): irfront uses every board OpenCV uses; its
//! RMS ≤ OpenCV's; fx, fy within 0.05 % and cx, cy within 1 px of the truth, and
//! at least as close as OpenCV's; the distortion displacement within 0.1 px of the
//! truth's over the covered area; corner RMS vs truth ≤ 0.03 px.

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use irfront_calib::intrinsics::synth_set::{IrSet, IrSetConfig, ir_set, write_set};
use irfront_calib::intrinsics::{IntrinsicsResult, run};
use irfront_core::camera::CameraModel;

mod common;
use common::match_rms;

fn python_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python/opencv_calibrate.py")
}

/// OpenCV's result, as the script prints it.
#[derive(serde::Deserialize)]
struct Cv {
    views_used: Vec<usize>,
    corner_rms_px: f64,
    rms_px: f64,
    #[serde(rename = "K")]
    k: [f64; 4],
    dist: [f64; 8],
}

fn opencv(dir: &Path, c: &IrSetConfig) -> Cv {
    let out = Command::new("python3")
        .arg(python_script())
        .arg(dir)
        .args([
            c.cols.to_string(),
            c.rows.to_string(),
            c.square_mm.to_string(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "opencv_calibrate.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The largest difference of the distortion displacement (pixel minus its
/// undistorted pinhole image under the same camera) between `est` and `truth` over
/// `pts`, pixels.
fn displacement_error(est: &CameraModel, truth: &CameraModel, pts: &[[f64; 2]]) -> f64 {
    let disp = |c: &CameraModel, p: [f64; 2]| {
        let (x, y) = c.undistort_pixel(p[0], p[1]).unwrap();
        [p[0] - (c.fx * x + c.cx), p[1] - (c.fy * y + c.cy)]
    };
    pts.iter()
        .map(|&p| {
            let (a, b) = (disp(est, p), disp(truth, p));
            (a[0] - b[0]).hypot(a[1] - b[1])
        })
        .fold(0.0, f64::max)
}

/// irfront's corner RMS vs truth over the views it used.
fn corner_rms(set: &IrSet, paths: &[PathBuf], r: &IntrinsicsResult) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (name, pts) in r.view_names.iter().zip(&r.image_points) {
        let k = paths
            .iter()
            .position(|p| p.display().to_string() == *name)
            .unwrap();
        let truth: Vec<[f64; 2]> = set.views[k].corners.iter().flatten().copied().collect();
        let (rms, _) = match_rms(pts, &truth);
        s += rms * rms * pts.len() as f64;
        n += pts.len();
    }
    (s / n as f64).sqrt()
}

struct Outcome {
    used: Vec<usize>,
    rms: f64,
    k: [f64; 4],
    disp: f64,
    corner_rms: f64,
}

fn compare(tag: &str, c: &IrSetConfig) {
    let dir = std::env::temp_dir().join(format!("irfront-peer-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let set = ir_set(c);
    let paths = write_set(&set, &dir).unwrap();
    let truth = c.camera;
    let cv = opencv(&dir, c);
    let r = run(&paths, c.cols, c.rows, c.square_mm).unwrap();
    // The covered area: every true corner of the views either side used.
    let covered: Vec<[f64; 2]> = set
        .views
        .iter()
        .flat_map(|v| v.corners.iter().flatten().copied())
        .collect();
    let cv_cam = CameraModel {
        fx: cv.k[0],
        fy: cv.k[1],
        cx: cv.k[2],
        cy: cv.k[3],
        dist: cv.dist,
        ..truth
    };
    let ir_cam = CameraModel::from(&r.camera);
    let ours = Outcome {
        used: r
            .view_names
            .iter()
            .map(|n| paths.iter().position(|p| p.display().to_string() == *n).unwrap())
            .collect(),
        rms: r.rms_px,
        k: [r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy],
        disp: displacement_error(&ir_cam, &truth, &covered),
        corner_rms: corner_rms(&set, &paths, &r),
    };
    let theirs = Outcome {
        used: cv.views_used.clone(),
        rms: cv.rms_px,
        k: cv.k,
        disp: displacement_error(&cv_cam, &truth, &covered),
        corner_rms: cv.corner_rms_px,
    };
    let tk = [truth.fx, truth.fy, truth.cx, truth.cy];
    println!("set {tag}: {} views", set.views.len());
    println!("                     irfront      OpenCV");
    println!(
        "views used        {:>9}   {:>9}",
        ours.used.len(),
        theirs.used.len()
    );
    println!("RMS px            {:>9.4}   {:>9.4}", ours.rms, theirs.rms);
    println!(
        "corner RMS px     {:>9.4}   {:>9.4}",
        ours.corner_rms, theirs.corner_rms
    );
    for (i, n) in ["fx", "fy"].iter().enumerate() {
        println!(
            "{n} error %        {:>9.4}   {:>9.4}",
            100.0 * (ours.k[i] / tk[i] - 1.0),
            100.0 * (theirs.k[i] / tk[i] - 1.0)
        );
    }
    for (i, n) in ["cx", "cy"].iter().enumerate() {
        println!(
            "{n} error px       {:>9.4}   {:>9.4}",
            ours.k[i + 2] - tk[i + 2],
            theirs.k[i + 2] - tk[i + 2]
        );
    }
    println!(
        "distortion px     {:>9.4}   {:>9.4}   (largest displacement error, covered area)",
        ours.disp, theirs.disp
    );
    println!("model {}; held-out {:?}", r.model.name(), r.held_out_rms_px);
    for w in &r.warnings {
        println!("warning: {w}");
    }
    for v in &theirs.used {
        assert!(ours.used.contains(v), "{tag}: OpenCV used view {v}, irfront did not");
    }
    assert!(ours.rms <= theirs.rms, "{tag}: RMS {} > OpenCV's {}", ours.rms, theirs.rms);
    for i in 0..2 {
        assert!((ours.k[i] / tk[i] - 1.0).abs() < 5e-4, "{tag}: f{i} {:?}", ours.k);
        assert!((ours.k[i + 2] - tk[i + 2]).abs() < 1.0, "{tag}: c{i} {:?}", ours.k);
    }
    for i in 0..4 {
        assert!(
            (ours.k[i] - tk[i]).abs() <= (theirs.k[i] - tk[i]).abs(),
            "{tag}: parameter {i}: irfront {} OpenCV {} truth {}",
            ours.k[i],
            theirs.k[i],
            tk[i]
        );
    }
    assert!(ours.disp < 0.1, "{tag}: distortion displacement {}", ours.disp);
    assert!(ours.corner_rms <= 0.03, "{tag}: corner RMS {}", ours.corner_rms);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_12_set_is_calibrated_at_least_as_well_as_opencv() {
    compare("issue12", &IrSetConfig::default());
}
