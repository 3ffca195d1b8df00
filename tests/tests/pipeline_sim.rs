#![allow(clippy::unwrap_used)]
//! The whole pipeline on simulator frames, checked against the simulator's truth:
//! calibration fitted from the simulated plates, every frame through
//! `irfront_core::pipeline::Pipeline`, per-burst numbers compared with the true ones.

use irfront_core::Image;
use irfront_core::pipeline::Pipeline;
use irfront_sim::{SimCamera, SimOptions};

/// Per-burst outcome.
#[derive(Debug)]
struct BurstResult {
    truth_xc: f64,
    dominant_xc: f64,
    mean_xc: f64,
    median_xc: f64,
    uncertainty_xc: f64,
    n_frames: usize,
    n_used: usize,
    front_median_err_mm: f64,
    rows_decided: f64,
    pose_err_px: f64,
}

fn run(scenario: &str, sensor: usize, bursts: usize, frames: usize, seed: u64) -> Vec<BurstResult> {
    let opts = SimOptions {
        seed,
        bursts,
        frames_per_burst: frames,
        sensor_px: Some(sensor),
        ..SimOptions::default()
    };
    let mut cam = SimCamera::new(scenario, opts).unwrap();
    let rig = cam.rig().clone();
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    let mut pipe = Pipeline::new(&rig.to_valid().unwrap(), &calib).unwrap();
    let camera = irfront_core::camera::CameraModel::from(&rig.camera);
    let grid = pipe.grid();
    let mut raw = Image::new(rig.camera.width, rig.camera.height, 0u16);
    let mut out = Vec::new();
    let n = cam.n_frames();
    let mut errs: Vec<f64> = Vec::new();
    let mut decided = 0usize;
    let mut eligible = 0usize;
    let mut pose_errs: Vec<f64> = Vec::new();
    for i in 0..n {
        let info = cam.render_frame(i, &mut raw);
        let meta = info.meta(i);
        let truth_pose = cam.true_pose(i).unwrap();
        let bt = cam.burst_truth(info.burst as usize).unwrap().clone();
        let o = pipe.process_frame(&raw, meta).unwrap();
        if let Ok(est) = &o.pose {
            // Mapping error: grid points projected with the estimated vs true pose.
            for &(j, r) in &[
                (0, 0),
                (grid.width - 1, 0),
                (grid.width / 2, grid.height / 2),
                (0, grid.height - 1),
            ] {
                let p = nalgebra::Vector3::new(grid.x(j), 0.0, grid.z(r));
                if let (Some(a), Some(b)) = (
                    camera.project(&est.pose, &p),
                    camera.project(&truth_pose, &p),
                ) {
                    pose_errs.push(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
                }
            }
        }
        for (r, t) in bt.front_x_mm.iter().enumerate() {
            if let Some(tx) = t {
                eligible += 1;
                let x = o.front.x_mm[r];
                if x.is_finite() {
                    decided += 1;
                    errs.push((x as f64 - tx).abs());
                }
            }
        }
        if std::env::var("IRFRONT_DEBUG_PNG").is_ok() && i == 0 {
            let g = o.grid_image;
            let mut img = Image::new(g.width(), g.height(), 0u16);
            let (lo, hi) = (-0.3f32, 0.3f32);
            for (d, s) in img.as_mut_slice().iter_mut().zip(g.as_slice()) {
                *d = if s.is_finite() {
                    (((s - lo) / (hi - lo)).clamp(0.0, 1.0) * 60000.0) as u16
                } else {
                    0
                };
            }
            for (r, x) in o.front.x_mm.iter().enumerate() {
                if x.is_finite() {
                    let j = grid.col_of(*x as f64).round() as usize;
                    if j < g.width() {
                        img.set(j, r, 65535);
                    }
                }
                if let Some(Some(tx)) = bt.front_x_mm.get(r) {
                    let j = grid.col_of(*tx).round() as usize;
                    if j < g.width() && r % 2 == 0 {
                        img.set(j, r, 30000);
                    }
                }
            }
            for r in (0..g.height()).step_by(40) {
                eprintln!(
                    "row {r}: det {:.1} truth {:?}",
                    o.front.x_mm[r], bt.front_x_mm[r]
                );
            }
            irfront_tools::preview::write_preview_png(
                std::path::Path::new(&format!("/tmp/dbg-{scenario}.png")),
                &img,
            )
            .unwrap();
        }
        let last_of_burst =
            i + 1 == n || cam.frame_truth(i + 1).map(|f| f.burst) != Some(info.burst);
        if last_of_burst {
            let p = pipe.finish_burst().unwrap();
            let s = p.summary;
            errs.sort_by(f64::total_cmp);
            pose_errs.sort_by(f64::total_cmp);
            out.push(BurstResult {
                truth_xc: bt.dominant_xc.unwrap(),
                dominant_xc: s.dominant_xc,
                mean_xc: s.mean_xc,
                median_xc: s.median_xc,
                uncertainty_xc: s.uncertainty_xc,
                n_frames: s.n_frames,
                n_used: s.n_used,
                front_median_err_mm: errs.get(errs.len() / 2).copied().unwrap_or(f64::NAN),
                rows_decided: decided as f64 / eligible.max(1) as f64,
                pose_err_px: pose_errs
                    .get(pose_errs.len() / 2)
                    .copied()
                    .unwrap_or(f64::NAN),
            });
            errs.clear();
            pose_errs.clear();
            decided = 0;
            eligible = 0;
        }
    }
    for b in &out {
        eprintln!("{scenario}: {b:?}");
    }
    out
}

fn check_accuracy(r: &[BurstResult], tol_xc: f64) {
    for b in r {
        assert_eq!(b.n_used, b.n_frames, "every frame posed and fronted: {b:?}");
        assert!(b.pose_err_px < 0.1, "pose mapping error: {b:?}");
        assert!(
            (b.dominant_xc - b.truth_xc).abs() < tol_xc,
            "dominant x/c: {b:?}"
        );
        assert!(b.front_median_err_mm < 2.0, "front error: {b:?}");
        assert!(b.rows_decided >= 0.9, "rows decided: {b:?}");
        assert!(
            (b.dominant_xc - b.truth_xc).abs() < 3.0 * b.uncertainty_xc,
            "truth within 3 uncertainties: {b:?}"
        );
    }
}

#[test]
fn flight_end_to_end() {
    check_accuracy(&run("flight", 512, 2, 4, 7), 0.003);
}

#[test]
fn ts_end_to_end() {
    check_accuracy(&run("ts", 512, 2, 3, 11), 0.003);
}

#[test]
fn weak_heating_end_to_end() {
    check_accuracy(&run("weak-heating", 512, 2, 3, 13), 0.003);
}

#[test]
fn tunnel_end_to_end() {
    check_accuracy(&run("tunnel", 1024, 1, 3, 17), 0.003);
}

#[test]
fn bugstrike_dominant_is_robust() {
    let r = run("bugstrike", 512, 2, 3, 19);
    check_accuracy(&r, 0.003);
    for b in &r {
        // Paper Fig. 12: the wedges drag the mean (and, less, the median) forward.
        assert!(b.mean_xc < b.dominant_xc - 0.002, "{b:?}");
        assert!(
            b.dominant_xc - b.mean_xc > b.dominant_xc - b.median_xc,
            "{b:?}"
        );
    }
}

/// Slow suite (IRFRONT_SLOW=1): over many seeds and scenarios, the truth lies within
/// ±3 `uncertainty_xc` of the dominant x/c for at least 95 % of bursts.
#[test]
fn uncertainty_covers_truth_over_many_seeds() {
    if std::env::var("IRFRONT_SLOW").as_deref() != Ok("1") {
        eprintln!("skipped: set IRFRONT_SLOW=1 to run the many-seed coverage suite");
        return;
    }
    let mut n = 0usize;
    let mut covered = 0usize;
    for seed in 100..112u64 {
        for scenario in ["flight", "ts", "weak-heating", "bugstrike"] {
            for b in run(scenario, 384, 1, 5, seed) {
                n += 1;
                if (b.dominant_xc - b.truth_xc).abs() <= 3.0 * b.uncertainty_xc {
                    covered += 1;
                }
            }
        }
    }
    eprintln!("coverage: {covered} of {n} bursts within 3 uncertainties");
    assert!(covered as f64 >= 0.95 * n as f64, "{covered} of {n}");
}
