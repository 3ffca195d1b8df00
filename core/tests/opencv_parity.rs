//! Parity of the camera model and the pose solver with OpenCV, on fixtures OpenCV
//! generated itself (`tools/fixtures/gen_opencv_fixtures.py`; see
//! `core/tests/fixtures/README.md`). No OpenCV is needed to run these.
//!
//! Tolerances, and why:
//! * projection: 1e-6 px. Both sides evaluate the same closed-form model in f64; the
//!   only differences are rounding (~1e-12 px) and OpenCV's Rodrigues (~1e-15).
//! * Jacobians: 1e-6 relative. OpenCV's are analytic as well.
//! * undistortion: 1e-6 px after scaling back by f — compared with the *normalised
//!   points that produced the pixels through `cv2.projectPoints`* (a round trip), not
//!   with `cv2.undistortPoints`, whose fixed-point iteration is only as good as its
//!   stopping criterion.
//! * PnP: our final RMS equals `cv2.solvePnP(SOLVEPNP_ITERATIVE)`'s within 1e-4 px: both
//!   minimise the same pixel cost from different starts and stop at the same minimum to
//!   well within that.
//!
//! The last test checks that [`PoseSolver::solve`] allocates nothing, with a counting
//! global allocator (per thread, so other tests running in parallel do not count).

use irfront_core::camera::CameraModel;
use irfront_core::pose::PoseSolver;
use irfront_core::pose::pnp::{LmConfig, refine_pose_lm};
use irfront_core::quad::Quad;
use irfront_core::rig::{
    CameraSpec, DetectionSpec, FiducialSpec, FiducialsSpec, GridSpec, ModelSpec, ProcessingSpec,
    Rig,
};
use irfront_core::transform::{Pose, RotationJacobian};
use irfront_testkit::CountingAllocator;
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

#[derive(Deserialize)]
struct Camera {
    width: usize,
    height: usize,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    dist: [f64; 8],
}

impl Camera {
    fn spec(&self) -> CameraSpec {
        CameraSpec {
            width: self.width,
            height: self.height,
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            dist: self.dist,
        }
    }
    fn model(&self) -> CameraModel {
        CameraModel::from(&self.spec())
    }
}

#[derive(Deserialize)]
struct CameraCase {
    camera: Camera,
    rvec: [f64; 3],
    tvec: [f64; 3],
    rotation: [[f64; 3]; 3],
    rodrigues_jacobian: Vec<[f64; 9]>,
    points: Vec<[f64; 3]>,
    pixels: Vec<[f64; 2]>,
    jac_rvec: Vec<[f64; 3]>,
    jac_t: Vec<[f64; 3]>,
    undistort_normalized: Vec<[f64; 2]>,
    undistort_pixels: Vec<[f64; 2]>,
    cv2_undistort_points: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
struct PnpCase {
    name: String,
    camera: Camera,
    fiducials: Vec<Vec<[f64; 3]>>,
    roll_deg: f64,
    true_rvec: [f64; 3],
    true_tvec: [f64; 3],
    image_points: Vec<[f64; 2]>,
    cv2_rvec: [f64; 3],
    cv2_tvec: [f64; 3],
    cv2_rms_px: f64,
    cv2_lm_rms_px: f64,
}

#[derive(Deserialize)]
struct Fixture<T> {
    opencv: String,
    cases: Vec<T>,
}

fn load<T: for<'de> Deserialize<'de>>(name: &str) -> Fixture<T> {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("fixture exists");
    serde_json::from_str(&text).expect("fixture parses")
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1.0)
}

#[test]
fn projection_and_jacobians_match_cv2_project_points() {
    let fx: Fixture<CameraCase> = load("camera.json");
    assert!(!fx.opencv.is_empty());
    let mut worst_px: f64 = 0.0;
    for (ci, c) in fx.cases.iter().enumerate() {
        let cam = c.camera.model();
        let pose = Pose {
            rvec: Vector3::from(c.rvec),
            t: Vector3::from(c.tvec),
        };
        for (k, pm) in c.points.iter().enumerate() {
            let pm = Vector3::from(*pm);
            let pj = cam.project_with_jacobians(&pose, &pm).expect("in front");
            for r in 0..2 {
                let e = (pj.uv[r] - c.pixels[k][r]).abs();
                worst_px = worst_px.max(e);
                assert!(e < 1e-6, "case {ci} point {k}: {e} px");
                for i in 0..3 {
                    let (ours, cv) = (pj.d_rvec[(r, i)], c.jac_rvec[2 * k + r][i]);
                    assert!(
                        close(ours, cv, 1e-6),
                        "case {ci} pt {k} d/drvec: {ours} vs {cv}"
                    );
                    let (ours, cv) = (pj.d_t[(r, i)], c.jac_t[2 * k + r][i]);
                    assert!(
                        close(ours, cv, 1e-6),
                        "case {ci} pt {k} d/dt: {ours} vs {cv}"
                    );
                }
            }
            // ∂uv/∂X = ∂uv/∂t · R, with OpenCV's ∂uv/∂t and R.
            let rot = Matrix3::from_fn(|r, col| c.rotation[r][col]);
            for r in 0..2 {
                for i in 0..3 {
                    let cv: f64 = (0..3).map(|m| c.jac_t[2 * k + r][m] * rot[(m, i)]).sum();
                    assert!(close(pj.d_point[(r, i)], cv, 1e-6), "case {ci} d/dX");
                }
            }
        }
    }
    eprintln!("worst projection difference vs cv2.projectPoints: {worst_px:.3e} px");
}

#[test]
fn rodrigues_matches_cv2() {
    let fx: Fixture<CameraCase> = load("camera.json");
    for c in &fx.cases {
        let j = RotationJacobian::new(&Vector3::from(c.rvec));
        for r in 0..3 {
            for col in 0..3 {
                assert!((j.r[(r, col)] - c.rotation[r][col]).abs() < 1e-12);
                for i in 0..3 {
                    let cv = c.rodrigues_jacobian[i][3 * r + col];
                    assert!(
                        (j.dr[i][(r, col)] - cv).abs() < 1e-9,
                        "{} vs {cv}",
                        j.dr[i][(r, col)]
                    );
                }
            }
        }
    }
}

#[test]
fn undistortion_round_trips_through_cv2_project_points() {
    let fx: Fixture<CameraCase> = load("camera.json");
    let mut worst: f64 = 0.0;
    for (ci, c) in fx.cases.iter().enumerate() {
        let cam = c.camera.model();
        for (k, uv) in c.undistort_pixels.iter().enumerate() {
            let (x, y) = cam.undistort_pixel(uv[0], uv[1]).expect("converges");
            let truth = c.undistort_normalized[k];
            let e = ((x - truth[0]) * cam.fx)
                .abs()
                .max(((y - truth[1]) * cam.fy).abs());
            worst = worst.max(e);
            assert!(e < 1e-6, "case {ci} point {k}: {e} px");
            let cv = c.cv2_undistort_points[k];
            let e2 = ((x - cv[0]) * cam.fx)
                .abs()
                .max(((y - cv[1]) * cam.fy).abs());
            assert!(
                e2 < 1e-6,
                "case {ci} point {k} vs cv2.undistortPoints: {e2} px"
            );
        }
    }
    eprintln!("worst undistortion error (round trip): {worst:.3e} px");
}

fn rig_of(c: &PnpCase) -> Rig {
    let rig = Rig {
        camera: c.camera.spec(),
        model: ModelSpec {
            chord_mm: 1372.0,
            le_x0_mm: 0.0,
            le_dxdz: 0.0,
            surface: None,
        },
        fiducial: c
            .fiducials
            .iter()
            .map(|f| FiducialSpec {
                corners_mm: f.clone(),
            })
            .collect(),
        fiducials: FiducialsSpec::default(),
        grid: GridSpec {
            x_min_mm: 205.0,
            x_max_mm: 1029.0,
            z_min_mm: -203.0,
            z_max_mm: 203.0,
            pitch_mm: 0.5,
        },
        detection: DetectionSpec::default(),
        processing: ProcessingSpec::default(),
    };
    rig.validate().expect("fixture rig is valid");
    rig
}

/// Quads from the fixture's corners, first corner rotated by `k` per fiducial and the
/// list reversed, so identification has work to do.
fn quads_of(c: &PnpCase, seed: usize) -> Vec<Quad> {
    let mut q: Vec<Quad> = (0..3)
        .map(|j| {
            let k = (seed + 3 * j) % 4;
            let corners = [0, 1, 2, 3].map(|m| c.image_points[4 * j + (m + k) % 4]);
            Quad::from_corners(corners, 1.0, 0.05)
        })
        .collect();
    q.rotate_left(seed % 3);
    q
}

#[test]
fn pose_solver_matches_cv2_solve_pnp_iterative() {
    let fx: Fixture<PnpCase> = load("pnp.json");
    let mut worst: f64 = 0.0;
    for (ci, c) in fx.cases.iter().enumerate() {
        let rig = rig_of(c);
        let mut solver = PoseSolver::new(&rig.to_valid().expect("valid rig")).expect("solver");
        let est = solver
            .solve(&quads_of(c, ci))
            .unwrap_or_else(|e| panic!("case {ci} ({}, roll {:.0}): {e:?}", c.name, c.roll_deg));
        for (k, p) in est.corners_px.iter().enumerate() {
            assert_eq!(*p, c.image_points[k], "case {ci}: corner {k} misidentified");
        }
        let d = (est.reproj_rms_px - c.cv2_rms_px).abs();
        worst = worst.max(d);
        assert!(
            d < 1e-4,
            "case {ci}: ours {} vs cv2 {} px",
            est.reproj_rms_px,
            c.cv2_rms_px
        );
        assert!((est.reproj_rms_px - c.cv2_lm_rms_px).abs() < 1e-4);
        let cv = Pose {
            rvec: Vector3::from(c.cv2_rvec),
            t: Vector3::from(c.cv2_tvec),
        };
        assert!(
            est.pose.rotation_angle_to(&cv) < 1e-5,
            "case {ci}: rotation differs"
        );
        assert!(
            (est.pose.t - cv.t).norm() < 0.05,
            "case {ci}: translation differs"
        );
        let truth = Pose {
            rvec: Vector3::from(c.true_rvec),
            t: Vector3::from(c.true_tvec),
        };
        assert!(est.pose.rotation_angle_to(&truth) < 0.02);
    }
    eprintln!("worst |RMS ours − RMS cv2.solvePnP|: {worst:.3e} px");
}

#[test]
fn lm_from_the_cv2_pose_does_not_get_worse() {
    let fx: Fixture<PnpCase> = load("pnp.json");
    for c in &fx.cases {
        let cam = c.camera.model();
        let model: Vec<Vector3<f64>> = c
            .fiducials
            .iter()
            .flatten()
            .map(|p| Vector3::from(*p))
            .collect();
        let start = Pose {
            rvec: Vector3::from(c.cv2_rvec),
            t: Vector3::from(c.cv2_tvec),
        };
        let fit = refine_pose_lm(&cam, &model, &c.image_points, &start, &LmConfig::default())
            .expect("converges");
        assert!(
            fit.rms_px <= c.cv2_rms_px + 1e-9,
            "{} vs {}",
            fit.rms_px,
            c.cv2_rms_px
        );
    }
}

#[test]
fn solve_allocates_nothing() {
    let fx: Fixture<PnpCase> = load("pnp.json");
    let c = &fx.cases[0];
    let rig = rig_of(c);
    let mut solver = PoseSolver::new(&rig.to_valid().expect("valid rig")).expect("solver");
    let q = quads_of(c, 1);
    let mut with_distractor = q.clone();
    let mut d = q[0];
    for p in d.corners.iter_mut() {
        p[0] += 40.0;
    }
    with_distractor.push(d);
    let two = q[..2].to_vec();
    assert!(solver.solve(&q).is_ok());
    let ((), n) = A.count_in_thread(|| {
        for _ in 0..10 {
            let a = solver.solve(&q);
            let b = solver.solve(&with_distractor);
            let e = solver.solve(&two);
            assert!(a.is_ok() && b.is_ok() && e.is_err());
        }
    });
    assert_eq!(n, 0, "solve allocated");
}
