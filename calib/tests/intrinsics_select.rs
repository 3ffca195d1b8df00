//! The distortion model chosen by held-out residual ([`select_model`]): exact
//! projections of the simulated set's boards plus seeded noise.

#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::synth_set::{IrSetConfig, ir_set};
use irfront_calib::intrinsics::{DistortionModel, TIE_FRACTION, object_points, select_model};
use irfront_core::camera::CameraModel;
use irfront_testkit::rng::{Generator, XorShift64};

/// The true corners of the set's boards seen through `camera`, plus noise.
fn corners(camera: CameraModel, sigma: f64) -> Vec<Vec<[f64; 2]>> {
    let c = IrSetConfig {
        camera,
        supersample: 1,
        ..IrSetConfig::default()
    };
    let mut rng = XorShift64::new(0x2545_F491_4F6C_DD1D);
    ir_set(&c)
        .views
        .iter()
        .map(|v| {
            v.corners
                .iter()
                .map(|q| {
                    let q = q.unwrap();
                    [q[0] + sigma * rng.normal(), q[1] + sigma * rng.normal()]
                })
                .collect()
        })
        .collect()
}

#[test]
fn a_lens_without_higher_terms_gets_the_simplest_model_and_every_score_is_reported() {
    let cam = CameraModel {
        dist: [-0.3, 0.1, 5e-4, -3e-4, 0.0, 0.0, 0.0, 0.0],
        ..IrSetConfig::default().camera
    };
    let v = corners(cam, 0.03);
    let cands = DistortionModel::candidates(v.len());
    assert_eq!(cands.len(), 4);
    let (m, scores) = select_model(&object_points(9, 6, 40.0), &v, 640, 512, cands).unwrap();
    assert_eq!(m, DistortionModel::Standard4, "{scores:?}");
    assert_eq!(scores.len(), 4, "{scores:?}");
    let best = scores.iter().map(|s| s.1).fold(f64::MAX, f64::min);
    // Held-out RMS close to the noise (√2 · 0.03 per corner), none far off.
    for (model, e) in &scores {
        assert!(*e > 0.035 && *e < 0.06, "{model:?}: {e}");
    }
    let chosen = scores.iter().find(|s| s.0 == m).unwrap().1;
    assert!(chosen <= best * (1.0 + TIE_FRACTION));
}
