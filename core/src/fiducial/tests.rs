//! Scenario tests on synthetic scenes (see [`super::synth`]).

use heapless::Vec as HVec;

use super::synth::{PixelPolygon, Scene};
use super::*;
use crate::quad::Quad;
use crate::rig::Polarity;

/// Corner RMS (px) of the best cyclic assignment of `q`'s corners to `truth`.
fn corner_rms(q: &Quad, truth: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|s| {
            let e: f64 = (0..4)
                .map(|k| {
                    let (a, b) = (q.corners[(k + s) % 4], truth[k]);
                    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
                })
                .sum();
            (e / 4.0).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

/// For every truth quad (in order), the RMS corner error of the candidate nearest to it
/// (`None` when no candidate lies within 10 px).
fn match_truth(found: &[Quad], truth: &[[[f64; 2]; 4]]) -> Vec<Option<f64>> {
    truth
        .iter()
        .map(|t| {
            let c = [
                t.iter().map(|p| p[0]).sum::<f64>() / 4.0,
                t.iter().map(|p| p[1]).sum::<f64>() / 4.0,
            ];
            found
                .iter()
                .filter(|q| (q.centroid[0] - c[0]).hypot(q.centroid[1] - c[1]) < 10.0)
                .map(|q| corner_rms(q, t))
                .reduce(f64::min)
        })
        .collect()
}

fn detect(scene: &Scene) -> (HVec<Quad, MAX_CANDIDATES>, DetectStats, FiducialDetector) {
    let img = scene.render();
    let rig = scene.rig();
    rig.validate().unwrap();
    let (w, h) = img.size();
    let mut det = FiducialDetector::new(&rig, w, h).unwrap();
    let mut out = HVec::new();
    let stats = det.detect(&img, &mut out).unwrap();
    (out, stats, det)
}

fn pooled_rms(errs: &[Option<f64>]) -> f64 {
    let v: Vec<f64> = errs.iter().map(|e| e.unwrap()).collect();
    (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
}

fn assert_all_three(scene: &Scene, limit_px: f64) -> (HVec<Quad, MAX_CANDIDATES>, FiducialDetector) {
    let (out, stats, det) = detect(scene);
    let errs = match_truth(&out, &scene.true_corners());
    assert!(errs.iter().all(|e| e.is_some()), "not all found: {errs:?} {stats:?} {out:?}");
    let rms = pooled_rms(&errs);
    eprintln!("corner rms {rms:.4} px, per fiducial {errs:?}, {} candidates", out.len());
    assert!(rms <= limit_px, "corner rms {rms} px > {limit_px}: {errs:?}");
    for q in &out {
        assert!(q.signed_area_displayed() > 0.0, "not CCW as displayed: {q:?}");
    }
    (out, det)
}

#[test]
fn bright_fiducials_to_five_hundredths() {
    let scene = Scene::standard(512, Polarity::Bright, 0.0);
    let (out, _) = assert_all_three(&scene, 0.05);
    assert_eq!(out.len(), 3, "{out:?}");
}

#[test]
#[ignore]
fn explore_bias() {
    for (tilt, grad, front) in [(0.0, [0.0, 0.0], 0.0), (8.0, [0.0, 0.0], 0.0), (8.0, [0.002, -0.001], 1.5)] {
        for shift in [0.0, 0.25, 0.5] {
            let mut scene = Scene::standard(512, Polarity::Bright, 0.0);
            scene.netd_k = 0.0;
            scene.pose = super::synth::look_at([shift, shift], 2800.0, 0.0, tilt);
            scene.background_grad = grad;
            scene.front_step_k = front;
            let img = scene.render();
            let mut det = FiducialDetector::new(&scene.rig(), 512, 512).unwrap();
            let mut out = HVec::new();
            det.detect(&img, &mut out).unwrap();
            let t = scene.true_corners();
            let errs = match_truth(&out, &t);
            eprintln!("tilt {tilt} grad {grad:?} front {front} shift {shift}: {errs:?}");
            let q = out.iter().find(|q| (q.centroid[0] - t[0].iter().map(|p| p[0]).sum::<f64>() / 4.0).abs() < 5.0).unwrap();
            eprintln!("   found {:?}\n   truth {:?}", q.corners, t[0]);
        }
    }
}
