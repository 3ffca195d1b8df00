//! Helpers shared by the chessboard tests (`intrinsics_*.rs`): board poses and the
//! check of a detection against the rendered truth.
#![allow(clippy::unwrap_used)]
#![allow(dead_code)]

use irfront_calib::intrinsics::synth::BoardRender;
use irfront_core::transform::Pose;
use nalgebra::{Rotation3, Vector3};

/// The pose that puts the centre of board `r` at camera point `at` (mm), turned in
/// its plane by `roll` and then tilted by `tilt_x`, `tilt_y` (degrees).
pub fn pose(r: &BoardRender, roll: f64, tilt_x: f64, tilt_y: f64, at: [f64; 3]) -> Pose {
    let rot = Rotation3::from_euler_angles(tilt_x.to_radians(), tilt_y.to_radians(), 0.0)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), roll.to_radians());
    let centre = Vector3::new(
        0.5 * (r.cols - 1) as f64 * r.square_mm,
        0.5 * (r.rows - 1) as f64 * r.square_mm,
        0.0,
    );
    Pose::from_rt(
        rot.matrix(),
        Vector3::new(at[0], at[1], at[2]) - rot * centre,
    )
}

/// Matches each detection to the nearest truth corner; returns (RMS in px, the truth
/// index of each detection).
pub fn match_rms(det: &[[f64; 2]], truth: &[[f64; 2]]) -> (f64, Vec<usize>) {
    let mut sum = 0.0;
    let mut idx = Vec::new();
    for d in det {
        let (k, e) = truth
            .iter()
            .enumerate()
            .map(|(k, t)| (k, (t[0] - d[0]).powi(2) + (t[1] - d[1]).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        sum += e;
        idx.push(k);
    }
    ((sum / det.len() as f64).sqrt(), idx)
}

/// The detected order (`idx`: the truth index of each detection, from [`match_rms`])
/// is the truth order up to a board symmetry, i.e. an orientation-preserving lattice
/// map, so it is a valid labelling for calibration: every truth corner matched once,
/// detection `(c, r)` at truth `o + c·ex + r·ey`, and `det(ex, ey) = +1`.
pub fn assert_lattice_order(idx: &[usize], cols: usize, rows: usize) {
    assert_eq!(idx.len(), cols * rows);
    let mut sorted = idx.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), cols * rows, "a truth corner matched twice");
    let cr = |k: usize| ((k % cols) as i64, (k / cols) as i64);
    let (o, a, b) = (cr(idx[0]), cr(idx[1]), cr(idx[cols]));
    let (ex, ey) = ((a.0 - o.0, a.1 - o.1), (b.0 - o.0, b.1 - o.1));
    for (k, &t) in idx.iter().enumerate() {
        let (c, r) = ((k % cols) as i64, (k / cols) as i64);
        let want = (o.0 + c * ex.0 + r * ey.0, o.1 + c * ex.1 + r * ey.1);
        assert_eq!(cr(t), want, "corner {k}");
    }
    // Orientation-preserving: the truth's axes are mapped with determinant +1.
    assert_eq!(ex.0 * ey.1 - ex.1 * ey.0, 1, "mirrored labelling");
}
