//! Detector robustness on rendered boards: every in-plane rotation, low contrast
//! with heavy noise and blur, inverted polarity, square boards, partial views.

#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::synth::{BoardRender, render_board, true_corners};
use irfront_calib::intrinsics::{IntrinsicsError, find_chessboard_corners};
use irfront_core::Image;
use irfront_core::camera::CameraModel;
use irfront_core::transform::Pose;

mod common;
use common::{assert_lattice_order, match_rms, pose};

/// A small sensor keeps rendering fast.
fn small_camera() -> CameraModel {
    CameraModel {
        fx: 330.0,
        fy: 330.0,
        cx: 160.0,
        cy: 128.0,
        dist: [-0.08, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        width: 320,
        height: 256,
    }
}

/// RMS against the truth after nearest matching, and that the order is a lattice
/// labelling with corner 0 at the smallest u + v among the four board corners that
/// are allowed (the orientation-preserving ones).
fn check(det: &[[f64; 2]], truth: &[[f64; 2]], cols: usize, rows: usize) -> f64 {
    let (rms, idx) = match_rms(det, truth);
    assert_lattice_order(&idx, cols, rows);
    // Clockwise from first axis to second in the image.
    let d1 = [det[1][0] - det[0][0], det[1][1] - det[0][1]];
    let d2 = [det[cols][0] - det[0][0], det[cols][1] - det[0][1]];
    assert!(d1[0] * d2[1] - d1[1] * d2[0] > 0.0, "not clockwise");
    rms
}

/// The 7 × 5 board of 20 mm squares most tests use: noise 0.01, 4× supersampling,
/// blur `blur_sigma` px.
fn board_7x5(blur_sigma: f64) -> BoardRender {
    BoardRender {
        cols: 7,
        rows: 5,
        square_mm: 20.0,
        blur_sigma,
        noise_sigma: 0.01,
        supersample: 4,
        ..BoardRender::default()
    }
}

/// Detects board `r` in `img` (rendered at pose `p`), panicking with `what` if it is
/// not found, and [`check`]s it against the truth; returns the detection and its RMS.
fn detect(
    cam: &CameraModel,
    p: &Pose,
    r: &BoardRender,
    img: &Image<f32>,
    what: &str,
) -> (Vec<[f64; 2]>, f64) {
    let det =
        find_chessboard_corners(img, r.cols, r.rows).unwrap_or_else(|e| panic!("{what}: {e}"));
    let rms = check(&det, &true_corners(cam, p, r), r.cols, r.rows);
    (det, rms)
}

#[test]
fn every_in_plane_rotation_is_found_and_ordered() {
    let cam = small_camera();
    let r = board_7x5(1.0);
    let mut worst: f64 = 0.0;
    for step in 0..12 {
        let roll = 30.0 * step as f64 + 7.0;
        let p = pose(&r, roll, 15.0, -10.0, [0.0, 0.0, 420.0]);
        let img = render_board(
            &cam,
            &p,
            &BoardRender {
                seed: step + 1,
                ..r
            },
        );
        let (_, rms) = detect(&cam, &p, &r, &img, &format!("roll {roll}"));
        worst = worst.max(rms);
    }
    eprintln!("worst corner rms over 12 rolls: {worst:.4} px");
    assert!(worst < 0.1, "{worst}");
}

#[test]
fn low_contrast_heavy_noise_and_blur() {
    let cam = small_camera();
    // Contrast 0.1, noise 0.01 (SNR 10), blur 1.5 px: a weakly heated board.
    let r = BoardRender {
        cols: 7,
        rows: 5,
        square_mm: 20.0,
        dark: 0.45,
        light: 0.55,
        background: 0.5,
        blur_sigma: 1.5,
        noise_sigma: 0.01,
        supersample: 4,
        ..BoardRender::default()
    };
    for (k, &(roll, ax, ay)) in [(20.0, 25.0, 0.0), (-70.0, -10.0, 30.0), (160.0, 30.0, 20.0)]
        .iter()
        .enumerate()
    {
        let p = pose(&r, roll, ax, ay, [0.0, 0.0, 400.0]);
        let img = render_board(
            &cam,
            &p,
            &BoardRender {
                seed: 40 + k as u64,
                ..r
            },
        );
        let (_, rms) = detect(&cam, &p, &r, &img, &format!("low contrast view {k}"));
        eprintln!("low contrast view {k}: rms {rms:.4} px");
        // Measured 0.136–0.149 px (gradient orthogonality alone: 0.23–0.25).
        assert!(rms < 0.2, "{rms}");
    }
}

#[test]
fn inverted_polarity_and_square_board() {
    let cam = small_camera();
    let r = BoardRender {
        cols: 6,
        rows: 6,
        square_mm: 20.0,
        dark: 0.8,
        light: 0.2,
        background: 0.9,
        blur_sigma: 1.0,
        noise_sigma: 0.01,
        supersample: 4,
        ..BoardRender::default()
    };
    let p = pose(&r, 123.0, 20.0, 15.0, [0.0, 0.0, 400.0]);
    let img = render_board(&cam, &p, &r);
    let (det, rms) = detect(&cam, &p, &r, &img, "inverted 6 × 6");
    assert!(rms < 0.1, "{rms}");
    // Corner 0 is the allowed board corner with the smallest u + v.
    let s = |q: [f64; 2]| q[0] + q[1];
    for k in [5, 30, 35] {
        assert!(s(det[0]) <= s(det[k]) + 1e-9 || k == 35);
    }
}

#[test]
fn partial_or_wrong_size_board_is_not_found() {
    let cam = small_camera();
    let r = BoardRender {
        cols: 7,
        rows: 5,
        square_mm: 20.0,
        blur_sigma: 1.0,
        supersample: 3,
        ..BoardRender::default()
    };
    // Shifted so that two corner columns fall off the sensor.
    let p = pose(&r, 0.0, 0.0, 0.0, [170.0, 0.0, 400.0]);
    let img = render_board(&cam, &p, &r);
    let e = find_chessboard_corners(&img, r.cols, r.rows).unwrap_err();
    assert!(matches!(e, IntrinsicsError::BoardNotFound { .. }), "{e}");
    // Whole board, wrong size asked.
    let p = pose(&r, 10.0, 10.0, 0.0, [0.0, 0.0, 400.0]);
    let img = render_board(&cam, &p, &r);
    assert!(find_chessboard_corners(&img, 6, 5).is_err());
    assert!(find_chessboard_corners(&img, 7, 5).is_ok());
    // 5x7 is the same board turned by 90°: found, labelled along the other axis.
    let d = find_chessboard_corners(&img, 5, 7).unwrap();
    assert_eq!(d.len(), 35);
}

#[test]
fn detection_time_on_640x512() {
    let cam = CameraModel {
        fx: 610.0,
        fy: 610.0,
        cx: 320.0,
        cy: 256.0,
        dist: [0.0; 8],
        width: 640,
        height: 512,
    };
    let r = BoardRender {
        blur_sigma: 1.0,
        noise_sigma: 0.02,
        supersample: 2,
        ..BoardRender::default()
    };
    let img = render_board(&cam, &pose(&r, 30.0, 20.0, 10.0, [0.0, 0.0, 560.0]), &r);
    let t = std::time::Instant::now();
    let det = find_chessboard_corners(&img, r.cols, r.rows).unwrap();
    eprintln!("find_chessboard_corners 640x512: {:?}", t.elapsed());
    assert_eq!(det.len(), 54);
}

#[test]
fn uneven_heating_gradient_and_hot_spot() {
    let cam = small_camera();
    let r = board_7x5(1.2);
    let p = pose(&r, 63.0, 20.0, -15.0, [0.0, 0.0, 400.0]);
    let mut img = render_board(&cam, &p, &r);
    // A left-to-right ramp as large as the square contrast, and a warm blob.
    for y in 0..img.height() {
        for x in 0..img.width() {
            let ramp = 0.4 * x as f32 / img.width() as f32;
            let (dx, dy) = (x as f32 - 200.0, y as f32 - 100.0);
            let blob = 0.3 * (-(dx * dx + dy * dy) / (2.0 * 30.0 * 30.0)).exp();
            img.set(x, y, img.get(x, y) + ramp + blob);
        }
    }
    let (_, rms) = detect(&cam, &p, &r, &img, "uneven heating");
    eprintln!("uneven heating: rms {rms:.4} px");
    assert!(rms < 0.1, "{rms}");
}

#[test]
fn heavy_blur_and_steep_tilt() {
    let cam = small_camera();
    let r = board_7x5(2.5);
    let p = pose(&r, 30.0, 10.0, 5.0, [0.0, 0.0, 380.0]);
    let img = render_board(&cam, &p, &r);
    let (_, blur_rms) = detect(&cam, &p, &r, &img, "blur 2.5 px");
    let r2 = board_7x5(1.0);
    let p = pose(&r2, -20.0, 50.0, 0.0, [0.0, 0.0, 330.0]);
    let img = render_board(&cam, &p, &r2);
    let (_, tilt_rms) = detect(&cam, &p, &r2, &img, "tilt 50°");
    eprintln!("blur 2.5 px: rms {blur_rms:.4} px; tilt 50°: rms {tilt_rms:.4} px");
    assert!(blur_rms < 0.1 && tilt_rms < 0.1);
}

#[test]
fn small_squares_down_to_8_px() {
    let cam = small_camera();
    let r = board_7x5(1.0);
    // Measured: 13.2 / 11.0 / 9.4 / 8.2 px squares → 0.030 / 0.030 / 0.036 / 0.039 px.
    let mut out = Vec::new();
    for z in [500.0, 600.0, 700.0, 800.0] {
        let p = pose(&r, 25.0, 15.0, 10.0, [0.0, 0.0, z]);
        let img = render_board(&cam, &p, &r);
        let sq_px = 20.0 * cam.fx / z;
        let (_, rms) = detect(&cam, &p, &r, &img, &format!("{sq_px:.1} px squares"));
        out.push(format!("{sq_px:.1} px squares: rms {rms:.4}"));
        assert!(rms < 0.06, "{sq_px} px squares: {rms}");
    }
    eprintln!("{out:#?}");
}
