//! The closed-form start for non-coplanar targets: the direct linear transform of the
//! 3×4 projection `[R | t]` from normalised image points (Hartley-normalised, the
//! 12×12 normal matrix accumulated in place), then the nearest rotation.
//!
//! Only used when the corners are clearly not coplanar: for (nearly) coplanar points
//! the DLT is rank-deficient and the plane homography of [`super::homography`] is the
//! right start.

use nalgebra::{Matrix3, Matrix4, SMatrix, SymmetricEigen, Vector3};

/// `[R | t]` from at least six model ↔ normalised-image correspondences; `None` if the
/// system is degenerate or the result puts the points behind the camera.
pub fn fit_pose_dlt(
    model: &[Vector3<f64>],
    image: &[[f64; 2]],
) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let n = model.len();
    if n != image.len() || n < 6 {
        return None;
    }
    // Normalise the model points: centre and isotropic scale to mean distance √3.
    let mut c = Vector3::zeros();
    for p in model {
        c += p / n as f64;
    }
    let mut d = 0.0;
    for p in model {
        d += (p - c).norm() / n as f64;
    }
    if d <= 0.0 {
        return None;
    }
    let s = 3f64.sqrt() / d;
    let mut tm = Matrix4::identity() * s;
    tm[(3, 3)] = 1.0;
    for k in 0..3 {
        tm[(k, 3)] = -s * c[k];
    }
    let mut ata = SMatrix::<f64, 12, 12>::zeros();
    for (p, q) in model.iter().zip(image) {
        let x = (p - c) * s;
        let (u, v) = (q[0], q[1]);
        let mut r1 = SMatrix::<f64, 12, 1>::zeros();
        let mut r2 = SMatrix::<f64, 12, 1>::zeros();
        for k in 0..3 {
            r1[k] = x[k];
            r1[8 + k] = -u * x[k];
            r2[4 + k] = x[k];
            r2[8 + k] = -v * x[k];
        }
        r1[3] = 1.0;
        r1[11] = -u;
        r2[7] = 1.0;
        r2[11] = -v;
        ata += r1 * r1.transpose() + r2 * r2.transpose();
    }
    let eig = SymmetricEigen::new(ata);
    let h = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
    let mut pn = SMatrix::<f64, 3, 4>::zeros();
    for r in 0..3 {
        for k in 0..4 {
            pn[(r, k)] = h[4 * r + k];
        }
    }
    let p = pn * tm;
    let mut m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let mut t: Vector3<f64> = p.column(3).into_owned();
    let det = m.determinant();
    if !(det.abs() > 1e-300 && det.is_finite()) {
        return None;
    }
    let scale = det.cbrt();
    m /= scale;
    t /= scale;
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let r = u * vt;
    if r.determinant() < 0.0 {
        return None;
    }
    // Re-orthonormalisation changes the scale a little: take it from the singular values.
    let mean_sv = svd.singular_values.mean();
    t /= mean_sv;
    let in_front = model.iter().all(|x| (r * x + t).z > 0.0);
    in_front.then_some((r, t))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn recovers_a_non_planar_pose() {
        let r = Rotation3::new(Vector3::new(1.3, 0.2, -0.4)).into_inner();
        let t = Vector3::new(-400.0, 150.0, 2500.0);
        let model: Vec<Vector3<f64>> = (0..12)
            .map(|i| {
                let f = i as f64;
                Vector3::new(
                    100.0 * f,
                    40.0 * (f * 1.7).sin() + 80.0 * (i % 3) as f64,
                    300.0 * (f * 0.9).cos(),
                )
            })
            .collect();
        let image: Vec<[f64; 2]> = model
            .iter()
            .map(|x| {
                let p = r * x + t;
                [p.x / p.z, p.y / p.z]
            })
            .collect();
        let (r2, t2) = fit_pose_dlt(&model, &image).unwrap();
        assert!((r2 - r).abs().max() < 1e-8, "{r2} {r}");
        assert!((t2 - t).norm() < 1e-5);
    }
}
