//! Parity with OpenCV's `cv2.calibrateCamera` on the same image points
//! (fixtures from `tools/fixtures/gen_chessboard_fixtures.py`, see its docstring).
//!
//! Tolerances: the RMS must match cv2's within 1e-3 px or be lower (both minimise
//! the same cost; a lower value is a better minimum). Both converge to the same
//! minimum (measured: K equal to < 1e-4 px, dist to < 1e-5, even for the rational
//! model, where cv2 and we both land on k1 ≈ −8.9 for data made with k1 = −0.25 —
//! the rational terms trade off against each other). K must agree to 1e-3 px for
//! the 5-term model and 1e-2 px for the rational one (its minimum is flat).

#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::{DistortionModel, calibrate};
use serde_json::Value;

fn load(name: &str) -> Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn run(name: &str, model: DistortionModel) -> (irfront_calib::intrinsics::IntrinsicsResult, Value) {
    let f = load(name);
    let pts: Vec<Vec<[f64; 2]>> = f["image_points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            v.as_array()
                .unwrap()
                .iter()
                .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
                .collect()
        })
        .collect();
    let u = |k: &str| f[k].as_u64().unwrap() as usize;
    let res = calibrate(
        &pts,
        u("cols"),
        u("rows"),
        f["square_mm"].as_f64().unwrap(),
        u("width"),
        u("height"),
        model,
    )
    .unwrap();
    (res, f["cv2"].clone())
}

fn check(name: &str, model: DistortionModel, k_abs: f64, k_rel: f64) {
    let (res, cv) = run(name, model);
    let g = |k: &str| cv[k].as_f64().unwrap();
    let c = &res.camera;
    eprintln!(
        "{name}: ours rms {:.6} fx {:.4} fy {:.4} cx {:.4} cy {:.4} dist {:?}",
        res.rms_px, c.fx, c.fy, c.cx, c.cy, c.dist
    );
    eprintln!(
        "{name}: cv2  rms {:.6} fx {:.4} fy {:.4} cx {:.4} cy {:.4}",
        g("rms"),
        g("fx"),
        g("fy"),
        g("cx"),
        g("cy")
    );
    assert!(
        res.rms_px <= g("rms") + 1e-3,
        "rms {} vs cv2 {}",
        res.rms_px,
        g("rms")
    );
    for (ours, key) in [(c.fx, "fx"), (c.fy, "fy"), (c.cx, "cx"), (c.cy, "cy")] {
        let tol = k_abs.max(k_rel * g(key).abs());
        assert!(
            (ours - g(key)).abs() <= tol,
            "{key}: ours {ours} cv2 {}",
            g(key)
        );
    }
    let cd = cv["dist"].as_array().unwrap();
    if model == DistortionModel::Standard5 {
        for (a, b) in c.dist.iter().zip(cd) {
            assert!(
                (a - b.as_f64().unwrap()).abs() < 1e-5,
                "dist {:?} vs {cd:?}",
                c.dist
            );
        }
    }
    let pv = cv["per_view_rms"].as_array().unwrap();
    for (a, b) in res.per_view_rms_px.iter().zip(pv) {
        assert!(
            (a - b.as_f64().unwrap()).abs() < 1e-4,
            "per-view {a} vs {b}"
        );
    }
}

#[test]
fn standard5_matches_opencv() {
    check(
        "chessboard_standard5.json",
        DistortionModel::Standard5,
        1e-3,
        0.0,
    );
}

#[test]
fn rational8_matches_opencv() {
    check(
        "chessboard_rational8.json",
        DistortionModel::Rational8,
        1e-2,
        0.0,
    );
}

/// Detector parity: on the same rendered 8-bit images (blur 1 px, noise 2.55 DN at
/// 102 DN contrast), our corners must be at least as close to the true projections
/// as `cv2.findChessboardCorners` + `cv2.cornerSubPix` (5×5 window), plus 0.005 px.
#[test]
fn detection_is_at_least_as_accurate_as_opencv() {
    let f = load("chessboard_detection.json");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let (cols, rows) = (
        f["cols"].as_u64().unwrap() as usize,
        f["rows"].as_u64().unwrap() as usize,
    );
    for v in f["views"].as_array().unwrap() {
        let img =
            irfront_calib::intrinsics::load_image(&dir.join(v["image"].as_str().unwrap())).unwrap();
        let det = irfront_calib::intrinsics::find_chessboard_corners(&img, cols, rows).unwrap();
        let truth: Vec<[f64; 2]> = v["truth"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect();
        let sum: f64 = det
            .iter()
            .map(|d| {
                truth
                    .iter()
                    .map(|t| (t[0] - d[0]).powi(2) + (t[1] - d[1]).powi(2))
                    .fold(f64::MAX, f64::min)
            })
            .sum();
        let ours = (sum / det.len() as f64).sqrt();
        let cv = v["cv2_rms_vs_truth"].as_f64().unwrap();
        eprintln!("{}: ours {ours:.4} px, cv2 {cv:.4} px", v["image"]);
        assert!(ours <= cv + 0.005, "ours {ours} vs cv2 {cv}");
    }
}
