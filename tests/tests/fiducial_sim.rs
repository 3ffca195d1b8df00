#![allow(clippy::unwrap_used)]
//! Fiducial corner accuracy on simulator frames, against the simulator's projected
//! corners: calibration fitted from the simulated plates, each frame through
//! `Radiometry::process_with_counts`, the detector run on the corrected counts (the
//! radiance-linear image) and, for comparison, on the °C image.
//!
//! Why counts: the sensor averages radiance over a pixel, so an edge pixel's counts are
//! the coverage-weighted mix of the two sides, and the edge is symmetric in counts. The
//! Planck curve maps that mix to °C nonlinearly, most strongly for the cold (−40 °C
//! reflected) dark fiducials, which skews the edge profile and biases the sub-pixel
//! edge toward one side.

use heapless::Vec as HVec;
use irfront_core::Image;
use irfront_core::fiducial::{FiducialDetector, MAX_CANDIDATES};
use irfront_core::quad::Quad;
use irfront_core::radiometry::Radiometry;
use irfront_sim::scenario::Nuisance;
use irfront_sim::{SimCamera, SimOptions};

/// Target corner RMS, px, on the wing the detector was tuned on (`Nuisance::MILD`).
const TARGET_RMS_PX: f64 = 0.05;

/// Bound on the flight wing (`Nuisance::FLIGHT`: ±4 % heater ripple in stripes 30° off
/// the span, spar bands): the wall beside a fiducial edge is no longer uniform along the
/// edge, and the edge-line fits lose some of their accuracy (measured 0.053 px at 512²
/// against 0.022 px on the mild wing). Recorded here so a regression shows.
const FLIGHT_WING_RMS_PX: f64 = 0.08;

/// Smallest squared distance between the four detected corners and the four true ones
/// over the cyclic shifts and both directions (the rig's corner order need not be the
/// detector's counterclockwise-as-displayed one).
fn best_match_sq(q: &Quad, truth: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for dir in [false, true] {
        for s in 0..4 {
            let mut e = 0.0;
            for (k, t) in truth.iter().enumerate() {
                let j = if dir { (s + 4 - k) % 4 } else { (s + k) % 4 };
                let c = q.corners[j];
                e += (c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2);
            }
            best = best.min(e);
        }
    }
    best
}

/// Corner RMS (px) on `frames` frames of `scenario` at `sensor` px: (on counts, on °C).
fn corner_rms(
    scenario: &str,
    sensor: usize,
    frames: usize,
    nuisance: Option<Nuisance>,
) -> (f64, f64) {
    let opts = SimOptions {
        seed: 3,
        bursts: 1,
        frames_per_burst: frames,
        sensor_px: Some(sensor),
        nuisance,
        ..SimOptions::default()
    };
    let mut cam = SimCamera::new(scenario, opts).unwrap();
    let rig = cam.rig().clone();
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    let (w, h) = (rig.camera.width, rig.camera.height);
    let mut radiometry = Radiometry::new(&calib, &rig.processing).unwrap();
    let mut det = FiducialDetector::new(&rig, w, h).unwrap();
    let mut raw = Image::new(w, h, 0u16);
    let (mut temp, mut var, mut counts) = (
        Image::new(w, h, 0.0f32),
        Image::new(w, h, 0.0f32),
        Image::new(w, h, 0.0f32),
    );
    let mut quads: HVec<Quad, MAX_CANDIDATES> = HVec::new();
    let (mut se_counts, mut se_temp, mut n) = (0.0, 0.0, 0usize);
    for i in 0..cam.n_frames() {
        let info = cam.render_frame(i, &mut raw);
        radiometry
            .process_with_counts(&raw, info.freestream_c, &mut temp, &mut var, &mut counts)
            .unwrap();
        let truth = cam.frame_truth(i).unwrap().corners_px.clone();
        for (img, se) in [(&counts, &mut se_counts), (&temp, &mut se_temp)] {
            det.detect_full(img, &mut quads).unwrap();
            for f in truth.chunks(4) {
                let c = [
                    f.iter().map(|p| p[0]).sum::<f64>() / 4.0,
                    f.iter().map(|p| p[1]).sum::<f64>() / 4.0,
                ];
                let q = quads
                    .iter()
                    .min_by(|a, b| {
                        let da = (a.centroid[0] - c[0]).hypot(a.centroid[1] - c[1]);
                        let db = (b.centroid[0] - c[0]).hypot(b.centroid[1] - c[1]);
                        da.total_cmp(&db)
                    })
                    .unwrap_or_else(|| panic!("{scenario} frame {i}: no quads"));
                let d = (q.centroid[0] - c[0]).hypot(q.centroid[1] - c[1]);
                assert!(d < 3.0, "{scenario} frame {i}: fiducial at {c:?} not found");
                *se += best_match_sq(q, f);
            }
        }
        n += truth.len();
    }
    let rms = |se: f64| (se / n as f64).sqrt();
    (rms(se_counts), rms(se_temp))
}

#[test]
fn tunnel_dark_fiducials_on_counts_within_target() {
    let (on_counts, on_temp) = corner_rms("tunnel", 1024, 2, None);
    eprintln!("tunnel 1024²: corner RMS {on_counts:.4} px on counts, {on_temp:.4} px on °C");
    assert!(on_counts <= TARGET_RMS_PX, "tunnel: {on_counts} px");
}

#[test]
fn flight_on_counts_within_target() {
    let (on_counts, on_temp) = corner_rms("flight", 512, 2, Some(Nuisance::MILD));
    eprintln!(
        "flight 512², mild wing: corner RMS {on_counts:.4} px on counts, {on_temp:.4} px on °C"
    );
    assert!(on_counts <= TARGET_RMS_PX, "flight: {on_counts} px");
}

#[test]
fn flight_wing_nuisances_cost_some_corner_accuracy() {
    let (on_counts, on_temp) = corner_rms("flight", 512, 2, None);
    eprintln!(
        "flight 512², flight wing: corner RMS {on_counts:.4} px on counts, {on_temp:.4} px on °C"
    );
    assert!(
        on_counts <= FLIGHT_WING_RMS_PX,
        "flight wing: {on_counts} px"
    );
}
