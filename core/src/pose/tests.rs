//! Synthetic end-to-end tests of [`PoseSolver`]: rig corners projected with a known
//! pose plus noise, handed over as quads with random first corners in random order.
#![allow(clippy::unwrap_used)]

use irfront_testkit::rng::{Generator, XorShift64Star};
use nalgebra::{Matrix3, Rotation3, Vector3};

use super::*;
use crate::grid::Grid;

/// The FORMAT.md §2 example rig, with the two fiducials it elides filled in (as in
/// `rig.rs`'s tests) and mild distortion.
pub(super) const FLIGHT: &str = r#"
[camera]
width = 1024
height = 1024
fx = 2800.0
fy = 2800
cx = 511.5
cy = 511.5
dist = [-0.05, 0.02, 0.0005, -0.0003, 0.0, 0.0, 0.0, 0.0]

[model]
chord_mm = 1372.0
le_x0_mm = 0.0
le_dxdz = 0.0

[[fiducial]]
corners_mm = [[120.0, 0.0, 150.0], [171.0, 0.0, 150.0], [171.0, 0.0, 201.0], [120.0, 0.0, 201.0]]
[[fiducial]]
corners_mm = [[120.0, 0.0, -201.0], [171.0, 0.0, -201.0], [171.0, 0.0, -150.0], [120.0, 0.0, -150.0]]
[[fiducial]]
corners_mm = [[1060.0, 0.0, -25.0], [1111.0, 0.0, -25.0], [1111.0, 0.0, 26.0], [1060.0, 0.0, 26.0]]

[grid]
x_min_mm = 205.0
x_max_mm = 1029.0
z_min_mm = -203.0
z_max_mm = 203.0
pitch_mm = 0.5
"#;

/// A wind-tunnel rig: wide-angle lens with strong rational distortion, a curved
/// surface (the 12 corners are slightly non-coplanar), fiducials on the surface.
pub(super) const TUNNEL: &str = r#"
[camera]
width = 1024
height = 1024
fx = 950.0
fy = 952.0
cx = 515.0
cy = 508.0
dist = [-0.3, 0.1, 0.001, -0.0008, -0.01, 0.02, 0.005, 0.001]

[model]
chord_mm = 1372.0
le_x0_mm = 0.0
le_dxdz = 0.0

[model.surface]
x_mm = [0.0, 700.0, 1400.0]
z_mm = [-300.0, 300.0]
y_mm = [[0.0, -30.0, 0.0], [0.0, -30.0, 0.0]]

[[fiducial]]
corners_mm = [[120.0, -5.14, 150.0], [171.0, -7.33, 150.0], [171.0, -7.33, 201.0], [120.0, -5.14, 201.0]]
[[fiducial]]
corners_mm = [[120.0, -5.14, -201.0], [171.0, -7.33, -201.0], [171.0, -7.33, -150.0], [120.0, -5.14, -150.0]]
[[fiducial]]
corners_mm = [[1060.0, -14.14, -25.0], [1111.0, -12.0, -25.0], [1111.0, -12.0, 26.0], [1060.0, -14.14, 26.0]]

[grid]
x_min_mm = 205.0
x_max_mm = 1029.0
z_min_mm = -203.0
z_max_mm = 203.0
pitch_mm = 0.5
"#;

pub(super) fn rig(text: &str) -> Rig {
    let r: Rig = toml::from_str(text).expect("rig parses");
    r.validate().expect("rig valid");
    r
}

/// The tests' generator: xorshift64* with Box–Muller normals (the tests are tuned on
/// its numbers).
pub(super) type Rng = XorShift64Star;

/// A camera at `centre` (model frame) looking at `target`, rolled by `roll_deg` about
/// its optical axis (0: model +X right, +Z up in the image).
pub(super) fn look_at(centre: Vector3<f64>, target: Vector3<f64>, roll_deg: f64) -> Pose {
    let z = (target - centre).normalize();
    // Image "up" (−y_c) should be +Z at zero roll.
    let up = Vector3::new(0.0, 0.0, 1.0);
    let x = (-up).cross(&z).normalize();
    let x = -x; // so that +X maps to +u at zero roll
    let y = z.cross(&x);
    let r0 = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), roll_deg.to_radians()).into_inner();
    let r = roll * r0;
    Pose::from_rt(&r, -(r * centre))
}

/// The rig's 12 corners seen with `pose`, plus Gaussian noise of `sigma` px.
pub(super) fn observe(
    solver: &PoseSolver,
    pose: &Pose,
    sigma: f64,
    rng: &mut Rng,
) -> [[f64; 2]; 12] {
    let mut out = [[0.0; 2]; 12];
    for (o, pm) in out.iter_mut().zip(&solver.target().corners) {
        let p = solver.camera().project(pose, pm).expect("in front");
        *o = [p[0] + sigma * rng.normal(), p[1] + sigma * rng.normal()];
    }
    out
}

/// Quads from observed corners: random first corner, shuffled order.
pub(super) fn quads(obs: &[[f64; 2]; 12], rng: &mut Rng) -> Vec<Quad> {
    let mut q: Vec<Quad> = (0..3)
        .map(|j| {
            let k = rng.below(4);
            let c = [0, 1, 2, 3].map(|m| obs[4 * j + (m + k) % 4]);
            Quad::from_corners(c, 10.0 + rng.uniform() as f32, 0.05)
        })
        .collect();
    for i in (1..q.len()).rev() {
        q.swap(i, rng.below(i + 1));
    }
    q
}

fn grid_mapping_errors(solver: &PoseSolver, rig: &Rig, est: &Pose, truth: &Pose) -> Vec<f64> {
    let g = Grid::from(&rig.grid);
    let s = crate::surface::Surface::from_spec(rig.model.surface.as_ref());
    let mut e = Vec::new();
    for i in (0..g.height).step_by(g.height / 12) {
        for j in (0..g.width).step_by(g.width / 12) {
            let p = Vector3::from(s.point(g.x(j), g.z(i)));
            let a = solver.camera().project(est, &p).expect("in front");
            let b = solver.camera().project(truth, &p).expect("in front");
            e.push(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
        }
    }
    e
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn flight_pose(roll: f64) -> Pose {
    look_at(
        Vector3::new(650.0, -2800.0, 40.0),
        Vector3::new(615.0, 0.0, 0.0),
        roll,
    )
}

#[test]
fn recovers_the_pose_with_noise() {
    let rig = rig(FLIGHT);
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(1);
    let mut medians = Vec::new();
    for trial in 0..20 {
        let truth = flight_pose(-20.0 + 2.0 * trial as f64);
        let obs = observe(&solver, &truth, 0.05, &mut rng);
        let est = solver.solve(&quads(&obs, &mut rng)).unwrap();
        assert_eq!(est.corners_px, obs, "corners in rig order");
        assert!(est.reproj_rms_px < 0.1, "{}", est.reproj_rms_px);
        let m = median(grid_mapping_errors(&solver, &rig, &est.pose, &truth));
        assert!(m <= 0.1, "median mapping error {m} px");
        medians.push(m);
        assert!(
            est.mapping_sigma_mm > 0.0 && est.mapping_sigma_mm < 2.0,
            "{}",
            est.mapping_sigma_mm
        );
        assert!(est.covariance[0] > 0.0 && est.covariance[35] > 0.0);
        assert!(est.pose.rvec.norm() <= std::f64::consts::PI);
    }
    let overall = median(medians);
    assert!(overall < 0.08, "{overall}");
}

#[test]
fn identification_works_for_any_roll() {
    for (text, centre, target) in [
        // Far enough that the rolled fiducial triangle stays on the sensor.
        (
            FLIGHT,
            Vector3::new(650.0, -3400.0, 40.0),
            Vector3::new(615.0, 0.0, 0.0),
        ),
        (
            TUNNEL,
            Vector3::new(-750.0, -1400.0, 200.0),
            Vector3::new(600.0, 0.0, 0.0),
        ),
    ] {
        let rig = rig(text);
        let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
        let mut rng = Rng::new(7);
        for step in 0..=24 {
            let roll = -180.0 + 15.0 * step as f64;
            let truth = look_at(centre, target, roll);
            let obs = observe(&solver, &truth, 0.05, &mut rng);
            for p in &obs {
                assert!(
                    solver.camera().contains(*p, 1.0),
                    "roll {roll}: {p:?} off the sensor"
                );
            }
            let est = solver
                .solve(&quads(&obs, &mut rng))
                .unwrap_or_else(|e| panic!("roll {roll}: {e:?}"));
            assert_eq!(est.corners_px, obs, "roll {roll}");
            let a = est.pose.rotation_angle_to(&truth);
            assert!(a < 1e-2, "roll {roll}: rotation off by {a} rad");
            let m = median(grid_mapping_errors(&solver, &rig, &est.pose, &truth));
            assert!(m <= 0.1, "roll {roll}: median mapping error {m} px");
            assert!(est.reproj_rms_px < 0.12);
        }
    }
}

#[test]
fn tunnel_pose_is_accurate() {
    let rig = rig(TUNNEL);
    assert!(
        PoseSolver::new(&rig.to_valid().unwrap())
            .unwrap()
            .target()
            .plane
            .is_some(),
        "quasi-planar"
    );
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(3);
    let truth = look_at(
        Vector3::new(-300.0, -900.0, 150.0),
        Vector3::new(600.0, 0.0, 0.0),
        30.0,
    );
    let obs = observe(&solver, &truth, 0.05, &mut rng);
    let est = solver.solve(&quads(&obs, &mut rng)).unwrap();
    let m = median(grid_mapping_errors(&solver, &rig, &est.pose, &truth));
    assert!(m <= 0.1, "{m}");
}

#[test]
fn non_planar_rig_uses_the_dlt_start() {
    let mut rig = rig(FLIGHT);
    for c in rig.fiducial[2].corners_mm.iter_mut() {
        // The aft fiducial is on a bracket tilted 60° toward the camera.
        let a = 60f64.to_radians();
        let dx = c[0] - 1060.0;
        c[0] = 1060.0 + dx * a.cos();
        c[1] = -dx * a.sin() - 40.0;
    }
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    assert!(solver.target().plane.is_none());
    let mut rng = Rng::new(11);
    for roll in [-170.0, -60.0, 0.0, 45.0, 135.0] {
        let truth = flight_pose(roll);
        let obs = observe(&solver, &truth, 0.05, &mut rng);
        let est = solver.solve(&quads(&obs, &mut rng)).unwrap();
        assert_eq!(est.corners_px, obs);
        let a = est.pose.rotation_angle_to(&truth);
        assert!(a < 2e-3, "roll {roll}: rotation off by {a} rad");
    }
}

#[test]
fn distractors_are_ignored() {
    let rig = rig(FLIGHT);
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(5);
    for roll in [-135.0, 0.0, 90.0] {
        let truth = flight_pose(roll);
        let obs = observe(&solver, &truth, 0.05, &mut rng);
        let mut q = quads(&obs, &mut rng);
        // Distractors: a similar square elsewhere on the model (a bright patch), a
        // small one, and a copy of a fiducial shifted by 60 px — all scoring higher.
        for (dx, dz, size) in [(600.0, 100.0, 51.0), (400.0, -150.0, 20.0)] {
            let c = [
                [dx, 0.0, dz],
                [dx + size, 0.0, dz],
                [dx + size, 0.0, dz + size],
                [dx, 0.0, dz + size],
            ]
            .map(|p| solver.camera().project(&truth, &Vector3::from(p)).unwrap());
            q.insert(1, Quad::from_corners(c, 50.0, 0.05));
        }
        let mut shifted = q[0];
        for c in shifted.corners.iter_mut() {
            c[0] += 60.0;
        }
        q.push(Quad::from_corners(shifted.corners, 40.0, 0.05));
        let est = solver.solve(&q).unwrap();
        assert_eq!(est.corners_px, obs, "roll {roll}");
        assert!(solver.last_stats().triples >= 10);
    }
}

#[test]
fn two_candidates_give_no_pose() {
    let rig = rig(FLIGHT);
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(9);
    let obs = observe(&solver, &flight_pose(0.0), 0.05, &mut rng);
    let q = quads(&obs, &mut rng);
    assert_eq!(solver.solve(&q[..2]), Err(NoPoseReason::FiducialsNotFound));
    assert_eq!(solver.solve(&[]), Err(NoPoseReason::FiducialsNotFound));
}

#[test]
fn wrong_geometry_triple_gives_no_pose() {
    let rig = rig(FLIGHT);
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(13);
    for roll in [-90.0, 0.0, 170.0] {
        let truth = flight_pose(roll);
        let mut obs = observe(&solver, &truth, 0.05, &mut rng);
        // Fiducial 2 moved 300 mm upstream: a consistent-looking square in the wrong place.
        for m in 0..4 {
            let mut p = Vector3::from(rig.fiducial[2].corners_mm[m]);
            p.x -= 300.0;
            obs[8 + m] = solver.camera().project(&truth, &p).unwrap();
        }
        let r = solver.solve(&quads(&obs, &mut rng));
        assert!(r.is_err(), "roll {roll}: got a pose from a wrong triple");
    }
}

#[test]
fn large_noise_is_rejected_as_high_reprojection() {
    let rig = rig(FLIGHT);
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(17);
    let obs = observe(&solver, &flight_pose(10.0), 4.0, &mut rng);
    let r = solver.solve(&quads(&obs, &mut rng));
    assert!(
        matches!(
            r,
            Err(NoPoseReason::HighReprojection | NoPoseReason::Ambiguous)
        ),
        "{r:?}"
    );
}

#[test]
fn three_fold_symmetric_rig_is_ambiguous() {
    // Three identical squares at 120° about the origin, each rotated with its place: a
    // rotation by 120° maps the rig onto itself, so no identification can be told apart.
    let mut rig = rig(FLIGHT);
    for (j, f) in rig.fiducial.iter_mut().enumerate() {
        let a = (90.0 + 120.0 * j as f64).to_radians();
        let (ca, sa) = (a.cos(), a.sin());
        for (m, c) in f.corners_mm.iter_mut().enumerate() {
            let (lx, lz) = [(-25.0, -25.0), (25.0, -25.0), (25.0, 25.0), (-25.0, 25.0)][m];
            let (x, z) = (lx + 300.0, lz);
            *c = [615.0 + ca * x - sa * z, 0.0, ca * z + sa * x];
        }
    }
    rig.validate().unwrap();
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(19);
    let obs = observe(&solver, &flight_pose(0.0), 0.05, &mut rng);
    assert_eq!(
        solver.solve(&quads(&obs, &mut rng)),
        Err(NoPoseReason::Ambiguous)
    );
}

#[test]
fn solver_reports_no_scratch_and_rejects_bad_rigs() {
    let mut rig = rig(FLIGHT);
    assert_eq!(
        PoseSolver::new(&rig.to_valid().unwrap())
            .unwrap()
            .scratch_bytes(),
        0
    );
    rig.fiducial.pop();
    assert!(
        rig.to_valid().is_err(),
        "a rig without three fiducials is no ValidRig"
    );
}

/// The `tunnel` scenario of the simulator (`sim/src/scenario.rs`):
/// fiducials on a bump `Y = −40 sin(πx/900)` mm (the 12 corners are not coplanar),
/// 17 mm lens with strong distortion, 45° oblique view from 780 mm, 30° roll.
fn sim_tunnel_rig(sensor_px: usize) -> Rig {
    use crate::rig::SurfaceSpec;
    let mut rig = rig(TUNNEL);
    let xs: Vec<f64> = (0..=9).map(|i| i as f64 * 100.0).collect();
    let bump = |x: f64| -40.0 * (std::f64::consts::PI * x / 900.0).sin();
    let spec = SurfaceSpec {
        x_mm: xs.clone(),
        z_mm: vec![-400.0, 0.0, 400.0],
        y_mm: [1.0, 0.97, 0.94]
            .iter()
            .map(|k| xs.iter().map(|&x| k * bump(x)).collect())
            .collect(),
    };
    let s = crate::surface::Surface::from_spec(Some(&spec));
    for (f, (x, z)) in rig
        .fiducial
        .iter_mut()
        .zip([(90.0, 95.0), (90.0, -146.0), (670.0, -25.0)])
    {
        f.corners_mm = [(x, z), (x + 51.0, z), (x + 51.0, z + 51.0), (x, z + 51.0)]
            .iter()
            .map(|&(x, z)| [x, s.y(x, z), z])
            .collect();
    }
    rig.model.surface = Some(spec);
    rig.model.chord_mm = 900.0;
    rig.grid = crate::rig::GridSpec {
        x_min_mm: 150.0,
        x_max_mm: 650.0,
        z_min_mm: -150.0,
        z_max_mm: 150.0,
        pitch_mm: 0.5,
    };
    let c = &mut rig.camera;
    let k = sensor_px as f64 / c.width as f64;
    (c.fx, c.fy, c.cx, c.cy) = (
        950.0 * k,
        948.0 * k,
        (515.2 + 0.5) * k - 0.5,
        (508.7 + 0.5) * k - 0.5,
    );
    (c.width, c.height) = (sensor_px, sensor_px);
    rig.validate().unwrap();
    rig
}

#[test]
fn sim_tunnel_geometry_solves_at_every_roll() {
    for (sensor, sigma) in [(1024usize, 0.05), (256, 0.05), (256, 0.15)] {
        let rig = sim_tunnel_rig(sensor);
        let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
        let mut rng = Rng::new(23);
        let target = Vector3::new(405.0, -35.0, 0.0);
        let a = 45f64.to_radians();
        let centre = target + Vector3::new(0.0, -780.0 * a.cos(), 780.0 * a.sin());
        let mut solved = 0;
        for step in 0..24 {
            let roll = -180.0 + 15.0 * step as f64;
            let truth = look_at(centre, target, roll);
            let obs = observe(&solver, &truth, sigma, &mut rng);
            if !obs.iter().all(|p| solver.camera().contains(*p, 2.0)) {
                continue;
            }
            let est = solver
                .solve(&quads(&obs, &mut rng))
                .unwrap_or_else(|e| panic!("{sensor} px, σ {sigma}, roll {roll}: {e:?}"));
            assert_eq!(est.corners_px, obs, "{sensor} px roll {roll}");
            let m = median(grid_mapping_errors(&solver, &rig, &est.pose, &truth));
            assert!(m <= 0.1 * sigma / 0.05, "{sensor} px roll {roll}: {m} px");
            solved += 1;
        }
        eprintln!("sim tunnel {sensor} px σ {sigma}: {solved}/24 rolls on the sensor, all solved");
        assert!(
            solved >= 8,
            "only {solved} rolls kept the fiducials on the sensor"
        );
    }
}

/// `mapping_sigma_mm` against Monte Carlo: the RMS displacement of the sample points
/// over many noisy solves should match the predicted 1-σ figure.
#[test]
fn mapping_sigma_matches_monte_carlo() {
    let rig = rig(FLIGHT);
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(29);
    let truth = flight_pose(5.0);
    let sampler = MappingSampler::new(&rig);
    let r_true = truth.rotation();
    let (mut sum_d2, mut sum_pred2, n) = (0.0, 0.0, 300);
    for _ in 0..n {
        let obs = observe(&solver, &truth, 0.1, &mut rng);
        let est = solver.solve(&quads(&obs, &mut rng)).unwrap();
        sum_pred2 += est.mapping_sigma_mm.powi(2);
        // Displacement of each sample: its true pixel's ray, moved with the estimate.
        let r_est = est.pose.rotation();
        let mut d2 = 0.0;
        for pm in sampler.points() {
            let pc = r_true * pm + truth.t;
            let dir = pc / pc.z;
            let o = -(r_est.transpose() * est.pose.t);
            let d = r_est.transpose() * dir;
            let x = o + d * ((pm.y - o.y) / d.y);
            d2 += (x.x - pm.x).powi(2) + (x.z - pm.z).powi(2);
        }
        sum_d2 += d2 / sampler.points().len() as f64;
    }
    let mc = (sum_d2 / n as f64).sqrt();
    let pred = (sum_pred2 / n as f64).sqrt();
    eprintln!("mapping sigma: Monte Carlo {mc:.4} mm, predicted {pred:.4} mm");
    assert!(
        mc / pred > 0.75 && mc / pred < 1.33,
        "Monte Carlo {mc} mm vs predicted {pred} mm"
    );
}

#[test]
fn clockwise_quads_are_reordered_not_dropped() {
    let rig = rig(FLIGHT);
    let mut solver = PoseSolver::new(&rig.to_valid().unwrap()).unwrap();
    let mut rng = Rng::new(31);
    let obs = observe(&solver, &flight_pose(-30.0), 0.05, &mut rng);
    let mut q = quads(&obs, &mut rng);
    q[1].corners.reverse();
    let est = solver.solve(&q).unwrap();
    assert_eq!(est.corners_px, obs);
}
