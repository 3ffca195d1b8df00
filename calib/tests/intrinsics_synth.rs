//! Corner detection and calibration on rendered chessboards (known camera, poses,
//! blur and noise).

#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::synth::{BoardRender, render_board, true_corners};
use irfront_calib::intrinsics::{DistortionModel, calibrate, find_chessboard_corners};
use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;
use irfront_testkit::rng::{Generator, XorShift64};

mod common;
use common::{assert_lattice_order, match_rms, pose};

fn camera() -> CameraModel {
    CameraModel {
        fx: 610.0,
        fy: 605.0,
        cx: 322.5,
        cy: 251.0,
        dist: [-0.12, 0.04, 0.0008, -0.0005, 0.0, 0.0, 0.0, 0.0],
        width: 640,
        height: 512,
    }
}

fn views(r: &BoardRender) -> Vec<Pose> {
    [
        (0.0, 0.0, 0.0, [0.0, 0.0, 520.0]),
        (37.0, 25.0, -10.0, [-140.0, -100.0, 560.0]),
        (90.0, -20.0, 25.0, [150.0, -110.0, 600.0]),
        (135.0, 30.0, 15.0, [140.0, 110.0, 580.0]),
        (200.0, -15.0, -30.0, [-150.0, 100.0, 560.0]),
        (290.0, 10.0, 35.0, [20.0, 5.0, 620.0]),
        (-60.0, -35.0, 0.0, [0.0, -120.0, 600.0]),
        (170.0, 0.0, -25.0, [-160.0, 0.0, 540.0]),
    ]
    .iter()
    .map(|&(roll, a, b, at)| pose(r, roll, a, b, at))
    .collect()
}

#[test]
fn corners_are_accurate_at_moderate_noise_and_blur_any_rotation() {
    let cam = camera();
    let r = BoardRender {
        blur_sigma: 1.0,
        noise_sigma: 0.02, // contrast 0.4: SNR 20
        ..BoardRender::default()
    };
    let mut worst: f64 = 0.0;
    for (v, p) in views(&r).iter().enumerate() {
        let img = render_board(
            &cam,
            p,
            &BoardRender {
                seed: v as u64 + 1,
                ..r
            },
        );
        let truth = true_corners(&cam, p, &r);
        let det = find_chessboard_corners(&img, r.cols, r.rows)
            .unwrap_or_else(|e| panic!("view {v}: {e}"));
        let (rms, idx) = match_rms(&det, &truth);
        assert_lattice_order(&idx, r.cols, r.rows);
        eprintln!("view {v}: corner rms {rms:.4} px");
        worst = worst.max(rms);
    }
    // Measured 0.031–0.039 px per view (gradient orthogonality alone: 0.055–0.07).
    assert!(worst <= 0.05, "worst corner rms {worst} px");
}

#[test]
fn calibration_from_rendered_views_recovers_the_camera() {
    let cam = camera();
    let r = BoardRender {
        blur_sigma: 1.0,
        noise_sigma: 0.02,
        ..BoardRender::default()
    };
    let pts: Vec<Vec<[f64; 2]>> = views(&r)
        .iter()
        .enumerate()
        .map(|(v, p)| {
            let img = render_board(
                &cam,
                p,
                &BoardRender {
                    seed: v as u64 + 11,
                    ..r
                },
            );
            find_chessboard_corners(&img, r.cols, r.rows).unwrap()
        })
        .collect();
    let res = calibrate(
        &pts,
        r.cols,
        r.rows,
        r.square_mm,
        cam.width,
        cam.height,
        DistortionModel::Standard5,
    )
    .unwrap();
    let c = &res.camera;
    eprintln!("{c:?} rms {} px", res.rms_px);
    assert!((c.fx / cam.fx - 1.0).abs() < 0.005, "fx {}", c.fx);
    assert!((c.fy / cam.fy - 1.0).abs() < 0.005, "fy {}", c.fy);
    assert!((c.cx - cam.cx).abs() < 1.0, "cx {}", c.cx);
    assert!((c.cy - cam.cy).abs() < 1.0, "cy {}", c.cy);
    assert!(res.rms_px < 0.05, "rms {}", res.rms_px);
    assert_eq!(res.per_view_rms_px.len(), 8);
}

#[test]
fn calibration_from_exact_projections_is_exact() {
    let cam = camera();
    let r = BoardRender::default();
    let pts: Vec<Vec<[f64; 2]>> = views(&r)
        .iter()
        .map(|p| true_corners(&cam, p, &r))
        .collect();
    let res = calibrate(
        &pts,
        r.cols,
        r.rows,
        r.square_mm,
        640,
        512,
        DistortionModel::Standard5,
    )
    .unwrap();
    let c = &res.camera;
    assert!(res.rms_px < 1e-6, "rms {}", res.rms_px);
    assert!((c.fx - cam.fx).abs() < 1e-4 && (c.fy - cam.fy).abs() < 1e-4);
    assert!((c.cx - cam.cx).abs() < 1e-4 && (c.cy - cam.cy).abs() < 1e-4);
    for k in 0..5 {
        assert!((c.dist[k] - cam.dist[k]).abs() < 1e-6, "dist {:?}", c.dist);
    }
}

#[test]
fn calibration_time_30_views_rational() {
    let cam = CameraModel {
        dist: [-0.2, 0.05, 0.001, -0.0005, 0.01, 0.1, 0.01, 0.002],
        ..camera()
    };
    let r = BoardRender::default();
    let mut pts = Vec::new();
    let mut rng = XorShift64::new(12345);
    let mut rnd = || rng.uniform();
    while pts.len() < 30 {
        let p = pose(
            &r,
            360.0 * rnd(),
            60.0 * rnd() - 30.0,
            60.0 * rnd() - 30.0,
            [
                300.0 * rnd() - 150.0,
                200.0 * rnd() - 100.0,
                500.0 + 150.0 * rnd(),
            ],
        );
        let c = true_corners(&cam, &p, &r);
        if c.iter().all(|q| cam.contains(*q, 2.0)) {
            // 0.05 px of deterministic pseudo-noise.
            pts.push(
                c.iter()
                    .map(|q| [q[0] + 0.1 * (rnd() - 0.5), q[1] + 0.1 * (rnd() - 0.5)])
                    .collect::<Vec<_>>(),
            );
        }
    }
    let t = std::time::Instant::now();
    let res = calibrate(
        &pts,
        r.cols,
        r.rows,
        r.square_mm,
        640,
        512,
        DistortionModel::Rational8,
    )
    .unwrap();
    eprintln!(
        "calibrate 30 views rational: {:?}, rms {} px, {:?}",
        t.elapsed(),
        res.rms_px,
        res.camera
    );
    assert!((res.camera.fx / cam.fx - 1.0).abs() < 0.005);
    assert!((res.camera.cx - cam.cx).abs() < 1.0 && (res.camera.cy - cam.cy).abs() < 1.0);
    assert!(res.rms_px < 0.05);
}
