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
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn rig_of(c: &Value) -> Rig {
    let cam = &c["camera"];
    let mut dist = [0.0; 8];
    for (d, v) in dist.iter_mut().zip(cam["dist"].as_array().into_iter().flatten()) {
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
        for c in &cases {
            let rig = rig_of(c);
            let Ok(mut solver) = PoseSolver::new(&rig) else {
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
