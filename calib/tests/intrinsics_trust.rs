//! The trust warnings of issue 12: a calibration says when its RMS, its worst
//! view, its coverage of the sensor or its parameters' σ mean it cannot be
//! trusted — and says nothing of the kind for a good one. Exact projections of the
//! simulated set's boards plus seeded noise (no rendering: fast).

#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::synth::BoardRender;
use irfront_calib::intrinsics::synth_set::{IrSetConfig, ir_set};
use irfront_calib::intrinsics::{DistortionModel, IntrinsicsResult, calibrate};
use irfront_core::camera::CameraModel;
use irfront_testkit::rng::{Generator, XorShift64};
use nalgebra::Vector3;

mod common;
use common::pose;

/// The corners of `views` plus Gaussian noise of σ `sigma` px (xorshift64 +
/// Box–Muller, seeded).
fn noisy(views: &[Vec<[f64; 2]>], sigma: f64, seed: u64) -> Vec<Vec<[f64; 2]>> {
    let mut n = XorShift64::new(seed | 1);
    views
        .iter()
        .map(|v| {
            v.iter()
                .map(|p| [p[0] + sigma * n.normal(), p[1] + sigma * n.normal()])
                .collect()
        })
        .collect()
}

/// The true corners of the simulated set's 12 boards (rendered at 1 sample per
/// pixel only to get the poses; the corners are exact projections).
fn set_corners() -> (CameraModel, Vec<Vec<[f64; 2]>>) {
    let c = IrSetConfig {
        supersample: 1,
        ..IrSetConfig::default()
    };
    let s = ir_set(&c);
    let v = s
        .views
        .iter()
        .map(|v| v.corners.iter().map(|q| q.unwrap()).collect())
        .collect();
    (c.camera, v)
}

fn fit(views: &[Vec<[f64; 2]>], cam: &CameraModel) -> IntrinsicsResult {
    calibrate(
        views,
        9,
        6,
        40.0,
        cam.width,
        cam.height,
        DistortionModel::Rational8,
    )
    .unwrap()
}

fn has(r: &IntrinsicsResult, what: &str) -> bool {
    r.warnings
        .iter()
        .any(|w| w.contains("not trusted") && w.contains(what))
}

#[test]
fn a_good_calibration_has_no_rms_view_or_sigma_warning() {
    let (cam, v) = set_corners();
    let r = fit(&noisy(&v, 0.03, 1), &cam);
    for what in [
        "RMS reprojection",
        "has RMS",
        "σ",
        "cover only",
        "covariance",
    ] {
        assert!(!has(&r, what), "{what}: {:?}", r.warnings);
    }
    assert!(r.coverage > 0.8, "{}", r.coverage);
    // σ is the size of the actual error (the noise is known): within 4σ.
    assert!(
        (r.camera.fx - cam.fx).abs() < 4.0 * r.sigma.fx,
        "{:?} {:?}",
        r.camera,
        r.sigma
    );
    assert!(
        (r.camera.cx - cam.cx).abs() < 4.0 * r.sigma.cx,
        "{:?} {:?}",
        r.camera,
        r.sigma
    );
    assert!(r.sigma.fx > 0.0 && r.sigma.dist[7] > 0.0);
}

#[test]
fn mis_detected_board_high_rms_and_poor_coverage_are_warned() {
    let (cam, v) = set_corners();
    // One corner of one board 2 px off (a mis-detection): its view is named, the
    // overall RMS stays low.
    let mut bad = noisy(&v, 0.03, 2);
    bad[3][20][0] += 2.0;
    let r = fit(&bad, &cam);
    assert!(has(&r, "view 3 has RMS"), "{:?}", r.warnings);
    assert!(!has(&r, "RMS reprojection"), "{:?}", r.warnings);
    // Corners 0.5 px off everywhere: the RMS says so.
    let r = fit(&noisy(&v, 0.5, 4), &cam);
    assert!(has(&r, "RMS reprojection"), "{:?}", r.warnings);

    // Every board small, in the middle of the sensor: coverage and corners.
    let br = BoardRender {
        cols: 9,
        rows: 6,
        square_mm: 40.0,
        ..BoardRender::default()
    };
    let small: Vec<Vec<[f64; 2]>> = [
        (10.0, 25.0, -20.0),
        (100.0, -30.0, 15.0),
        (200.0, 20.0, 30.0),
        (290.0, -25.0, -25.0),
    ]
    .iter()
    .map(|&(roll, ax, ay)| {
        let p = pose(&br, roll, ax, ay, [0.0, 0.0, 3000.0]);
        irfront_calib::intrinsics::object_points(9, 6, 40.0)
            .iter()
            .map(|o| cam.project(&p, &Vector3::new(o[0], o[1], 0.0)).unwrap())
            .collect()
    })
    .collect();
    let r = fit(&noisy(&small, 0.03, 3), &cam);
    assert!(has(&r, "cover only"), "{:?}", r.warnings);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("corner(s) of the sensor")),
        "{:?}",
        r.warnings
    );
    // Small distant boards do not determine the rational terms: σ says so.
    assert!(
        has(&r, "σ") || has(&r, "uncertainty") || has(&r, "covariance"),
        "{:?}",
        r.warnings
    );
}
