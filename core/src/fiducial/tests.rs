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

fn assert_all_three(
    scene: &Scene,
    limit_px: f64,
) -> (HVec<Quad, MAX_CANDIDATES>, FiducialDetector) {
    let (out, stats, det) = detect(scene);
    let errs = match_truth(&out, &scene.true_corners());
    assert!(
        errs.iter().all(|e| e.is_some()),
        "not all found: {errs:?} {stats:?} {out:?}"
    );
    let rms = pooled_rms(&errs);
    eprintln!(
        "corner rms {rms:.4} px, per fiducial {errs:?}, {} candidates",
        out.len()
    );
    assert!(
        rms <= limit_px,
        "corner rms {rms} px > {limit_px}: {errs:?}"
    );
    for q in &out {
        assert!(
            q.signed_area_displayed() > 0.0,
            "not CCW as displayed: {q:?}"
        );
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
fn dark_fiducials() {
    let scene = Scene::standard(512, Polarity::Dark, 0.0);
    let (out, _) = assert_all_three(&scene, 0.05);
    assert_eq!(out.len(), 3, "{out:?}");
}

#[test]
fn dark_fiducials_are_invisible_to_a_bright_detector() {
    let scene = Scene::standard(512, Polarity::Dark, 0.0);
    let img = scene.render();
    let mut rig = scene.rig();
    rig.fiducials.polarity = Polarity::Bright;
    let mut det = FiducialDetector::new(&rig, 512, 512).unwrap();
    let mut out = HVec::new();
    det.detect(&img, &mut out).unwrap();
    let errs = match_truth(&out, &scene.true_corners());
    assert!(errs.iter().all(|e| e.is_none()), "{errs:?}");
}

#[test]
fn rolled_camera() {
    for roll in [25.0, 45.0, 120.0, -150.0, -70.0] {
        let mut scene = Scene::standard(512, Polarity::Bright, roll);
        scene.seed = 7 + (roll + 200.0) as u64;
        eprintln!("roll {roll}");
        let (out, _) = assert_all_three(&scene, 0.05);
        assert_eq!(out.len(), 3, "roll {roll}: {out:?}");
    }
}

#[test]
fn oblique_view() {
    let mut scene = Scene::standard(512, Polarity::Bright, 30.0);
    scene.pose = super::synth::look_at([0.0, 0.0], 2800.0, 30.0, 35.0);
    assert_all_three(&scene, 0.05);
}

#[test]
fn strong_distortion_is_undone_before_the_line_fit() {
    // A tunnel-like wide lens: strong barrel distortion, oblique and rolled view.
    let mut scene = Scene::standard(512, Polarity::Bright, 30.0);
    scene.camera.fx = 900.0;
    scene.camera.fy = 900.0;
    scene.camera.dist = [-0.3, 0.1, 0.001, -0.0005, 0.0, 0.0, 0.0, 0.0];
    scene.pose = super::synth::look_at([0.0, 0.0], 900.0, 30.0, 30.0);
    let img = scene.render();
    let rig = scene.rig();
    let truth = scene.true_corners();
    let run = |cfg: FiducialConfig| {
        let mut det = FiducialDetector::with_config(cfg, 512, 512).unwrap();
        let mut out = HVec::new();
        det.detect(&img, &mut out).unwrap();
        match_truth(&out, &truth)
    };
    let cfg = FiducialConfig::from_rig(&rig);
    assert!(cfg.camera.is_some());
    let with = run(cfg);
    let without = run(FiducialConfig {
        camera: None,
        ..cfg
    });
    eprintln!("distorted: with undistortion {with:?}, straight lines in pixels {without:?}");
    let rms = pooled_rms(&with);
    assert!(rms <= 0.05, "{with:?}");
    assert!(pooled_rms(&without) > 2.0 * rms, "{without:?}");
}

/// Known weakness, measured: a sharp front (1.5 K over ~8 px) crossing fiducials pulls
/// the nearby edge samples; the step-shaped background model and the spread rejection
/// keep the damage to ≈ 0.04–0.08 px on the fiducials it crosses (vs ≈ 0.015 clean).
#[test]
fn front_crossing_a_fiducial_corner() {
    let mut scene = Scene::standard(512, Polarity::Bright, 45.0);
    // Put the front through fiducial 0's corner nearest the image centre.
    let f0 = scene.fiducials[0];
    scene.front_x_mm = f0[1][0] - 4.0;
    let (out, stats, _) = detect(&scene);
    let errs = match_truth(&out, &scene.true_corners());
    eprintln!("front through a corner: {errs:?}");
    assert!(
        errs.iter().all(|e| e.is_some_and(|e| e <= 0.12)),
        "{errs:?} {stats:?}"
    );
}

#[test]
fn peeled_corner_does_not_bias_the_corners() {
    let mut scene = Scene::standard(512, Polarity::Bright, 20.0);
    scene.peeled = vec![(0, 2, 12.0), (2, 0, 8.0)];
    let (out, _) = assert_all_three(&scene, 0.05);
    assert_eq!(out.len(), 3, "{out:?}");
}

#[test]
fn occluded_fiducial_leaves_two() {
    let mut scene = Scene::standard(512, Polarity::Bright, 10.0);
    scene.hidden = vec![1];
    let (out, stats, _) = detect(&scene);
    let errs = match_truth(&out, &scene.true_corners());
    assert!(errs[1].is_none(), "{errs:?}");
    assert_eq!(out.len(), 2, "{out:?} {stats:?}");
    for e in [errs[0], errs[2]] {
        assert!(e.unwrap() <= 0.05, "{errs:?}");
    }
}

#[test]
fn distractors_are_rejected() {
    let mut scene = Scene::standard(512, Polarity::Bright, 0.0);
    let hot = scene.fiducial_c;
    // A concave dart, a thin skewed parallelogram and a triangle, all fiducial-hot.
    let shapes = [
        vec![
            [220.0, 380.0],
            [290.0, 410.0],
            [220.0, 440.0],
            [240.0, 410.0],
        ],
        vec![[300.0, 60.0], [370.0, 60.0], [400.0, 72.0], [330.0, 72.0]],
        vec![[200.0, 250.0], [250.0, 250.0], [225.0, 210.0]],
    ];
    for v in &shapes {
        scene.distractors.push(PixelPolygon {
            vertices: v.clone(),
            temp_c: hot,
        });
    }
    let (out, stats, _) = detect(&scene);
    let errs = match_truth(&out, &scene.true_corners());
    assert!(
        errs.iter().all(|e| e.is_some_and(|e| e <= 0.05)),
        "{errs:?}"
    );
    assert_eq!(out.len(), 3, "distractor accepted: {out:?} {stats:?}");
    assert!(stats.rejected_concave > 0, "{stats:?}");
    assert!(stats.rejected_skew > 0, "{stats:?}");
    assert!(stats.rejected_not_quad > 0, "{stats:?}");
}

#[test]
fn convex_distractor_of_the_right_shape_is_a_candidate() {
    // The detector does not know which squares are fiducials; a square hot patch is a
    // legitimate candidate that pose identification must sort out.
    let mut scene = Scene::standard(512, Polarity::Bright, 0.0);
    scene.distractors.push(PixelPolygon {
        vertices: vec![
            [230.0, 400.0],
            [275.0, 400.0],
            [275.0, 445.0],
            [230.0, 445.0],
        ],
        temp_c: scene.fiducial_c,
    });
    let (out, _, _) = detect(&scene);
    assert_eq!(out.len(), 4, "{out:?}");
}

#[test]
fn tracking_locks_follows_and_is_cheaper() {
    let mut scene = Scene::standard(512, Polarity::Bright, 15.0);
    let rig = scene.rig();
    let mut det = FiducialDetector::new(&rig, 512, 512).unwrap();
    let mut out = HVec::new();
    let first = scene.render();
    let s1 = det.detect(&first, &mut out).unwrap();
    assert_eq!(s1.mode, SearchMode::Full);
    assert_eq!(det.tracks().len(), 3);
    let bytes = det.scratch_bytes();
    // The camera drifts between frames.
    let mut times = Vec::new();
    for step in 1..=3 {
        scene.pose = super::synth::look_at([1.5 * step as f64, -(step as f64)], 2800.0, 15.0, 8.0);
        scene.seed = step;
        let img = scene.render();
        let t0 = std::time::Instant::now();
        let s = det.detect(&img, &mut out).unwrap();
        times.push(t0.elapsed());
        assert_eq!(s.mode, SearchMode::Tracked, "{s:?}");
        assert!(
            s.pixels_searched * 4 < s1.pixels_searched,
            "{s:?} vs {s1:?}"
        );
        let errs = match_truth(&out, &scene.true_corners());
        assert!(
            errs.iter().all(|e| e.is_some_and(|e| e <= 0.05)),
            "{errs:?}"
        );
        assert_eq!(out.len(), 3);
    }
    assert_eq!(det.scratch_bytes(), bytes, "scratch grew");
    // Cheaper in work, not wall time (wall-time asserts fail under load; the bench's
    // "fiducials tracked" and "fiducials full frame" rows give the times): on the same
    // frame, tracking searches under a quarter of the pixels a full search does.
    let img = scene.render();
    let prev: Vec<Quad> = out.iter().copied().collect();
    let full = det.detect_full(&img, &mut out).unwrap();
    let tracked = det.detect_tracked(&img, &prev, &mut out).unwrap();
    assert_eq!(out.len(), 3);
    assert!(
        tracked.pixels_searched * 4 < full.pixels_searched,
        "{tracked:?} vs {full:?}"
    );
    eprintln!("512²: per-frame tracked wall times {times:?}");
}

#[test]
fn lost_track_falls_back_to_full_search() {
    let mut scene = Scene::standard(512, Polarity::Bright, 0.0);
    let rig = scene.rig();
    let mut det = FiducialDetector::new(&rig, 512, 512).unwrap();
    let mut out = HVec::new();
    det.detect(&scene.render(), &mut out).unwrap();
    let prev: Vec<Quad> = out.iter().copied().collect();
    // A big jump: every window misses.
    scene.pose = super::synth::look_at([60.0, 40.0], 2800.0, 0.0, 8.0);
    let img = scene.render();
    let s = det.detect_tracked(&img, &prev, &mut out).unwrap();
    assert_eq!(s.mode, SearchMode::TrackedFallback);
    let errs = match_truth(&out, &scene.true_corners());
    assert!(
        errs.iter().all(|e| e.is_some_and(|e| e <= 0.05)),
        "{errs:?}"
    );
    // The stage's own state: a frame with only two fiducials drops the lock.
    scene.hidden = vec![0];
    det.detect(&scene.render(), &mut out).unwrap();
    assert_eq!(out.len(), 2);
    assert!(det.tracks().is_empty());
    scene.hidden.clear();
    let s = det.detect(&scene.render(), &mut out).unwrap();
    assert_eq!((s.mode, out.len()), (SearchMode::Full, 3));
    det.reset_tracking();
    assert!(det.tracks().is_empty());
    det.set_tracks(&prev[..1]);
    assert_eq!(det.tracks().len(), 1);
}

/// FORMAT.md §2's example rig (as in `rig.rs`'s tests, which are private there).
/// The FORMAT.md example rig (shared with the rig module's tests).
const EXAMPLE_RIG: &str = crate::rig::tests::EXAMPLE;

#[test]
fn defaults_from_the_format_example_rig() {
    let rig: crate::rig::Rig = toml::from_str(EXAMPLE_RIG).unwrap();
    rig.validate().unwrap();
    let cfg = FiducialConfig::from_rig(&rig);
    // 51 mm fiducials over a ~1 m layout on 1024 px: about 42 px.
    assert!((35.0..50.0).contains(&cfg.expected_side_px), "{cfg:?}");
    let det = FiducialDetector::new(&rig, 1024, 1024).unwrap();
    assert!(det.scratch_bytes() > 0);
    let mut bad = cfg;
    bad.n_levels = 0;
    assert!(FiducialDetector::with_config(bad, 1024, 1024).is_err());
    let mut det = det;
    let mut out = HVec::new();
    assert!(
        det.detect(&crate::Image::new(10, 10, 0.0), &mut out)
            .is_err()
    );
}

/// Nothing in the detector is absolute in image units: an affine map of the input
/// (°C → corrected counts is locally ~ 50–100 counts/K plus an offset of thousands)
/// finds the same fiducials at the same corners.
#[test]
fn affine_rescaled_input_gives_the_same_corners() {
    let scene = Scene::standard(384, Polarity::Dark, 15.0);
    let img = scene.render();
    let rig = scene.rig();
    let (w, h) = img.size();
    let mut det = FiducialDetector::new(&rig, w, h).unwrap();
    let (mut a, mut b) = (HVec::new(), HVec::new());
    det.detect_full(&img, &mut a).unwrap();
    let mut counts = img.clone();
    counts
        .as_mut_slice()
        .iter_mut()
        .for_each(|v| *v = 70.0 * *v + 5000.0);
    det.detect_full(&counts, &mut b).unwrap();
    let ea = match_truth(&a, &scene.true_corners());
    let eb = match_truth(&b, &scene.true_corners());
    assert!(eb.iter().all(|e| e.is_some()), "{eb:?}");
    let (ra, rb) = (pooled_rms(&ea), pooled_rms(&eb));
    eprintln!("corner rms: °C {ra:.4} px, rescaled {rb:.4} px");
    assert!((ra - rb).abs() < 0.01, "{ra} vs {rb}");
}
