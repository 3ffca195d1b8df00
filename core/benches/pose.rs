//! Bench: fiducial identification + PnP (`PoseSolver::solve`) on the corners of
//! `core/tests/fixtures/pnp.json` — the same points `opencv_pose.py` times
//! `cv2.solvePnP` on. Run: `cargo bench -p irfront-core --bench pose`.

use std::time::Instant;

use irfront_core::pose::PoseSolver;
use irfront_core::quad::Quad;
use irfront_core::rig::{
    CameraSpec, DetectionSpec, FiducialSpec, FiducialsSpec, GridSpec, ModelSpec, ProcessingSpec,
    Rig,
};
use irfront_testkit::bench::thread_cpu_ns;
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn rig_of(c: &Value) -> Rig {
    let cam = &c["camera"];
    let mut dist = [0.0; 8];
    for (d, v) in dist
        .iter_mut()
        .zip(cam["dist"].as_array().into_iter().flatten())
    {
        *d = f(v);
    }
    Rig {
        camera: CameraSpec {
            width: cam["width"].as_u64().unwrap_or(0) as usize,
            height: cam["height"].as_u64().unwrap_or(0) as usize,
            fx: f(&cam["fx"]),
            fy: f(&cam["fy"]),
            cx: f(&cam["cx"]),
            cy: f(&cam["cy"]),
            dist,
        },
        model: ModelSpec {
            chord_mm: 1372.0,
            le_x0_mm: 0.0,
            le_dxdz: 0.0,
            surface: None,
        },
        fiducial: c["fiducials"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|fid| FiducialSpec {
                corners_mm: fid
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|p| [f(&p[0]), f(&p[1]), f(&p[2])])
                    .collect(),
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
    }
}

fn quads_of(c: &Value, distractors: usize) -> Vec<Quad> {
    let pts: Vec<[f64; 2]> = c["image_points"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| [f(&p[0]), f(&p[1])])
        .collect();
    let mut q: Vec<Quad> = (0..3)
        .map(|j| {
            let corners = [0, 1, 2, 3].map(|m| pts[4 * j + (m + j + 1) % 4]);
            Quad::from_corners(corners, 1.0, 0.05)
        })
        .collect();
    q.reverse();
    for d in 0..distractors {
        let mut x = q[d % 3];
        for p in x.corners.iter_mut() {
            p[0] += 37.0 * (d + 1) as f64;
            p[1] -= 23.0 * (d + 1) as f64;
        }
        q.insert(0, Quad::from_corners(x.corners, 2.0, 0.05));
    }
    q
}

fn main() {
    micro();
    let path = format!("{}/tests/fixtures/pnp.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let fixture: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
    let cases = fixture["cases"].as_array().cloned().unwrap_or_default();
    if cases.is_empty() {
        eprintln!("no fixture cases at {path}");
        return;
    }
    const REPS: usize = 300;
    for distractors in [0usize, 3] {
        let mut per_case = Vec::new();
        let mut lm_iters = 0u64;
        let mut lm_runs = 0u64;
        // The machine is shared: wall time overstates the cost, so CPU time is printed too.
        let cpu0 = thread_cpu_ns();
        let wall0 = Instant::now();
        for c in &cases {
            let rig = rig_of(c);
            let Ok(mut solver) = rig.to_valid().and_then(|r| PoseSolver::new(&r)) else {
                eprintln!("bad rig");
                return;
            };
            let q = quads_of(c, distractors);
            let ok = solver.solve(&q).is_ok();
            let s = solver.last_stats();
            lm_iters += u64::from(s.lm_iterations);
            lm_runs += u64::from(s.lm_runs);
            let t0 = Instant::now();
            for _ in 0..REPS {
                std::hint::black_box(solver.solve(std::hint::black_box(&q)).is_ok());
            }
            per_case.push((t0.elapsed().as_secs_f64() / REPS as f64 * 1e6, ok));
        }
        let n_solves = (REPS * cases.len()) as f64;
        let cpu1 = thread_cpu_ns();
        if cpu1 > 0 {
            println!(
                "  CPU time per solve {:.1} us (wall {:.1} us; includes set-up)",
                (cpu1 - cpu0) as f64 * 1e-9 / n_solves * 1e6,
                wall0.elapsed().as_secs_f64() / n_solves * 1e6
            );
        }
        let mut us: Vec<f64> = per_case.iter().map(|p| p.0).collect();
        us.sort_by(f64::total_cmp);
        let n_ok = per_case.iter().filter(|p| p.1).count();
        println!(
            "pose solve ({} candidates): median {:.1} us, max {:.1} us over {} cases ({} solved); LM runs/case {:.1}, iterations/run {:.1}",
            3 + distractors,
            us[us.len() / 2],
            us[us.len() - 1],
            us.len(),
            n_ok,
            lm_runs as f64 / cases.len() as f64,
            lm_iters as f64 / lm_runs.max(1) as f64
        );
    }
}

/// Component timings: the closed-form start, candidate preparation, one LM run.
fn micro() {
    use irfront_core::pose::homography::fit_dlt;
    let plane: Vec<[f64; 2]> = (0..12)
        .map(|i| [i as f64 * 37.0 % 100.0, (i * i) as f64 * 13.0 % 77.0])
        .collect();
    let img: Vec<[f64; 2]> = plane
        .iter()
        .map(|p| [p[0] * 0.001 + 0.01, p[1] * 0.0011 - 0.02 + p[0] * 1e-5])
        .collect();
    let t0 = Instant::now();
    for _ in 0..10000 {
        std::hint::black_box(fit_dlt(std::hint::black_box(&plane), &img));
    }
    println!(
        "fit_dlt 12 pts: {:.2} us",
        t0.elapsed().as_secs_f64() / 10000.0 * 1e6
    );
    let path = format!("{}/tests/fixtures/pnp.json", env!("CARGO_MANIFEST_DIR"));
    let fixture: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_default())
        .unwrap_or(Value::Null);
    let c = &fixture["cases"][0];
    let rig = rig_of(c);
    let Ok(solver) = rig.to_valid().and_then(|r| PoseSolver::new(&r)) else {
        return;
    };
    let q = quads_of(c, 0);
    let t0 = Instant::now();
    for _ in 0..10000 {
        for (i, qq) in q.iter().enumerate() {
            std::hint::black_box(irfront_core::pose::identify::CandidateView::new(
                i,
                qq,
                solver.camera(),
                solver.target(),
            ));
        }
    }
    println!(
        "3 candidate views: {:.2} us",
        t0.elapsed().as_secs_f64() / 10000.0 * 1e6
    );
    let pts: Vec<[f64; 2]> = c["image_points"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| [f(&p[0]), f(&p[1])])
        .collect();
    let start = irfront_core::transform::Pose {
        rvec: nalgebra::Vector3::new(
            f(&c["cv2_rvec"][0]) + 0.01,
            f(&c["cv2_rvec"][1]),
            f(&c["cv2_rvec"][2]),
        ),
        t: nalgebra::Vector3::new(
            f(&c["cv2_tvec"][0]) + 5.0,
            f(&c["cv2_tvec"][1]),
            f(&c["cv2_tvec"][2]),
        ),
    };
    let t0 = Instant::now();
    let mut it = 0;
    for _ in 0..10000 {
        let r = irfront_core::pose::pnp::refine_pose_lm(
            solver.camera(),
            &solver.target().corners,
            &pts,
            &start,
            &Default::default(),
        );
        it = r.map(|r| r.iterations).unwrap_or(0);
    }
    println!(
        "LM: {:.2} us ({it} iterations)",
        t0.elapsed().as_secs_f64() / 10000.0 * 1e6
    );
}
