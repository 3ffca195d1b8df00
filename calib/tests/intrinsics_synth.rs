//! Corner detection and calibration on rendered chessboards (known camera, poses,
//! blur and noise).

#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::synth::{BoardRender, render_board, true_corners};
use irfront_calib::intrinsics::{DistortionModel, calibrate, find_chessboard_corners};
use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;
use nalgebra::{Rotation3, Vector3};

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

/// Board centre placed at camera point `(x, y, z)` mm; in-plane rotation `roll`,
/// tilts `tx`, `ty` (degrees).
fn pose(r: &BoardRender, roll: f64, tilt_x: f64, tilt_y: f64, at: [f64; 3]) -> Pose {
    let rot = Rotation3::from_euler_angles(tilt_x.to_radians(), tilt_y.to_radians(), 0.0)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), roll.to_radians());
    let centre = Vector3::new(
        0.5 * (r.cols - 1) as f64 * r.square_mm,
        0.5 * (r.rows - 1) as f64 * r.square_mm,
        0.0,
    );
    let t = Vector3::new(at[0], at[1], at[2]) - rot * centre;
    Pose::from_rt(rot.matrix(), t)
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

/// Matches each detection to the nearest truth; returns (rms, truth indices).
fn match_rms(det: &[[f64; 2]], truth: &[[f64; 2]]) -> (f64, Vec<usize>) {
    let mut sum = 0.0;
    let mut idx = Vec::new();
    for d in det {
        let (k, e) = truth
            .iter()
            .enumerate()
            .map(|(k, t)| (k, (t[0] - d[0]).powi(2) + (t[1] - d[1]).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        sum += e;
        idx.push(k);
    }
    ((sum / det.len() as f64).sqrt(), idx)
}

/// The detected order is the truth order up to a board symmetry (an orientation-
/// preserving lattice map), so it is a valid labelling for calibration.
fn assert_lattice_order(idx: &[usize], cols: usize, rows: usize) {
    assert_eq!(idx.len(), cols * rows);
    let cr = |k: usize| ((k % cols) as i64, (k / cols) as i64);
    let (o, a, b) = (cr(idx[0]), cr(idx[1]), cr(idx[cols]));
    let (ex, ey) = ((a.0 - o.0, a.1 - o.1), (b.0 - o.0, b.1 - o.1));
    for (k, &t) in idx.iter().enumerate() {
        let (c, r) = ((k % cols) as i64, (k / cols) as i64);
        let want = (o.0 + c * ex.0 + r * ey.0, o.1 + c * ex.1 + r * ey.1);
        assert_eq!(cr(t), want, "corner {k}");
    }
    // Orientation-preserving: the truth's axes are mapped with determinant +1.
    assert_eq!(ex.0 * ey.1 - ex.1 * ey.0, 1, "mirrored labelling");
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
    let mut state = 12345u64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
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
