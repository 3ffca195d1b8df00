//! Closed-form initialisation (Zhang 2000): a normalised-DLT homography per view,
//! the intrinsics from the homographies' orthogonality constraints (zero skew), and
//! each view's pose from its homography. When the closed form is ill-posed (near
//! fronto-parallel views) the principal point is taken at the image centre and only
//! the focal lengths are solved for, as OpenCV's `initIntrinsicParams2D` does.
//!
//! The homography fit (Hartley-normalised DLT) and its decomposition into a pose are
//! core's ([`irfront_core::pose::homography`]), shared with the flight pose's start.

use irfront_core::pose::homography::{decompose, fit_dlt};
use irfront_core::transform::Pose;
use nalgebra::{DMatrix, Matrix3};

/// The homography `img ∝ H · [obj; 1]` scaled to `h₃₃ = 1`, `None` if degenerate:
/// core's normalised DLT ([`fit_dlt`], the one copy in the workspace).
pub(crate) fn homography(obj: &[[f64; 2]], img: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    let h = fit_dlt(obj, img)?;
    let s = h[(2, 2)];
    (s.abs() > 1e-300).then(|| h / s)
}

fn vij(h: &Matrix3<f64>, i: usize, j: usize) -> [f64; 6] {
    let (a, b) = (h.column(i), h.column(j));
    [
        a[0] * b[0],
        a[0] * b[1] + a[1] * b[0],
        a[1] * b[1],
        a[2] * b[0] + a[0] * b[2],
        a[2] * b[1] + a[1] * b[2],
        a[2] * b[2],
    ]
}

/// Zhang's closed form with zero skew: `[fx, fy, cx, cy]`, `None` if ill-posed.
pub(crate) fn intrinsics_closed_form(hs: &[Matrix3<f64>]) -> Option<[f64; 4]> {
    let mut v = DMatrix::zeros(2 * hs.len() + 1, 6);
    for (k, h) in hs.iter().enumerate() {
        // Scale each homography so that the rows are comparable.
        let h = h / h.column(0).norm().max(h.column(1).norm());
        let (v12, v11, v22) = (vij(&h, 0, 1), vij(&h, 0, 0), vij(&h, 1, 1));
        for c in 0..6 {
            v[(2 * k, c)] = v12[c];
            v[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    // Zero skew: B12 = 0, weighted strongly.
    v[(2 * hs.len(), 1)] = 1e3;
    let svd = v.svd(false, true);
    let vt = svd.v_t?;
    let imin = svd
        .singular_values
        .iter()
        .enumerate()
        .fold((0, f64::MAX), |b, (i, &s)| if s < b.1 { (i, s) } else { b })
        .0;
    let b = vt.row(imin);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    if den.abs() < 1e-300 || b11.abs() < 1e-300 {
        return None;
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let (a2, be2) = (lambda / b11, lambda * b11 / den);
    if !(a2 > 0.0 && be2 > 0.0) {
        return None;
    }
    let (alpha, beta) = (a2.sqrt(), be2.sqrt());
    let gamma = -b12 * alpha * alpha * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha * alpha / lambda;
    let k = [alpha, beta, u0, v0];
    k.iter().all(|x| x.is_finite()).then_some(k)
}

/// Focal lengths with the principal point fixed at `(cx, cy)`; `None` if ill-posed.
pub(crate) fn focal_with_centre(hs: &[Matrix3<f64>], cx: f64, cy: f64) -> Option<[f64; 4]> {
    let tinv = Matrix3::new(1.0, 0.0, -cx, 0.0, 1.0, -cy, 0.0, 0.0, 1.0);
    let mut a = DMatrix::zeros(2 * hs.len(), 2);
    let mut b = nalgebra::DVector::zeros(2 * hs.len());
    for (k, h) in hs.iter().enumerate() {
        let h = tinv * h;
        let h = h / h[(2, 2)].abs().max(1e-300);
        let (h1, h2) = (h.column(0), h.column(1));
        a[(2 * k, 0)] = h1[0] * h2[0];
        a[(2 * k, 1)] = h1[1] * h2[1];
        b[2 * k] = -h1[2] * h2[2];
        a[(2 * k + 1, 0)] = h1[0] * h1[0] - h2[0] * h2[0];
        a[(2 * k + 1, 1)] = h1[1] * h1[1] - h2[1] * h2[1];
        b[2 * k + 1] = -(h1[2] * h1[2] - h2[2] * h2[2]);
    }
    let x = a.svd(true, true).solve(&b, 1e-15).ok()?;
    if !(x[0] > 0.0 && x[1] > 0.0) {
        return None;
    }
    Some([1.0 / x[0].sqrt(), 1.0 / x[1].sqrt(), cx, cy])
}

/// The board pose from its homography and `K = [fx, fy, cx, cy]`: core's
/// decomposition ([`decompose`]) of the normalised-image homography `K⁻¹·H`.
pub(crate) fn pose_from_homography(h: &Matrix3<f64>, k: [f64; 4]) -> Option<Pose> {
    let kinv = Matrix3::new(
        1.0 / k[0],
        0.0,
        -k[2] / k[0],
        0.0,
        1.0 / k[1],
        -k[3] / k[1],
        0.0,
        0.0,
        1.0,
    );
    let (rot, t) = decompose(&(kinv * h))?;
    Some(Pose::from_rt(&rot, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_core::pose::homography::apply;
    use nalgebra::{Rotation3, Vector3};

    fn views() -> (Vec<[f64; 2]>, Vec<Matrix3<f64>>, [f64; 4]) {
        let k = [800.0, 790.0, 330.0, 245.0];
        let obj: Vec<[f64; 2]> = (0..5)
            .flat_map(|r| (0..7).map(move |c| [c as f64 * 20.0, r as f64 * 20.0]))
            .collect();
        let km = Matrix3::new(k[0], 0.0, k[2], 0.0, k[1], k[3], 0.0, 0.0, 1.0);
        let hs = [(0.3, -0.2, 0.4), (-0.35, 0.1, 2.0), (0.1, 0.4, -1.0)]
            .iter()
            .map(|&(a, b, c)| {
                let r = Rotation3::from_euler_angles(a, b, c).into_inner();
                let t = Vector3::new(-60.0, -40.0, 700.0);
                km * Matrix3::from_columns(&[r.column(0).into(), r.column(1).into(), t])
            })
            .collect();
        (obj, hs, k)
    }

    #[test]
    fn homography_and_closed_form_are_exact_on_exact_data() {
        let (obj, hs, k) = views();
        let mut est = Vec::new();
        for h in &hs {
            let img: Vec<[f64; 2]> = obj.iter().map(|&o| apply(h, o)).collect();
            let he = homography(&obj, &img).unwrap();
            for (o, i) in obj.iter().zip(&img) {
                let p = apply(&he, *o);
                assert!((p[0] - i[0]).abs() < 1e-8 && (p[1] - i[1]).abs() < 1e-8);
            }
            est.push(he);
        }
        let ke = intrinsics_closed_form(&est).unwrap();
        for (a, b) in ke.iter().zip(k) {
            assert!((a - b).abs() < 1e-5, "{ke:?}");
        }
        let kf = focal_with_centre(&est, k[2], k[3]).unwrap();
        assert!(
            (kf[0] - k[0]).abs() < 1e-5 && (kf[1] - k[1]).abs() < 1e-5,
            "{kf:?}"
        );
        let pose = pose_from_homography(&est[0], k).unwrap();
        assert!((pose.t - Vector3::new(-60.0, -40.0, 700.0)).norm() < 1e-6);
    }

    #[test]
    fn collinear_points_have_no_homography() {
        let obj: Vec<[f64; 2]> = (0..6).map(|i| [i as f64, 0.0]).collect();
        let img: Vec<[f64; 2]> = (0..6).map(|i| [2.0 * i as f64, 1.0]).collect();
        assert!(homography(&obj, &img).is_none());
    }
}
