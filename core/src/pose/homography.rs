//! Plane-to-image homographies and their decomposition into a pose.
//!
//! Image points here are *normalised undistorted* coordinates `(x_c/z_c, y_c/z_c)`, so
//! a homography `H ∝ [r1 r2 t]` maps plane coordinates `(a, b, 1)` of a planar target
//! straight to the camera (Zhang's decomposition). Two fits: the exact four-point map
//! (Heckbert's square-to-quad closed form, ~40 flops, used per fiducial) and the
//! least-squares DLT with Hartley normalisation (used for the 12-corner start).
//!
//! [`fit_dlt`] and [`decompose`] are the workspace's one copy of the normalised DLT and
//! of Zhang's decomposition: the chessboard calibration (`irfront-calib`'s Zhang start)
//! calls them with pixel coordinates and with `K⁻¹·H` respectively.

use nalgebra::{Matrix3, SMatrix, Vector3};

/// The homography taking the unit square `(0,0), (1,0), (1,1), (0,1)` to the four
/// points `q` (in that order); `None` if they are degenerate (three collinear).
pub fn unit_square_to_quad(q: &[[f64; 2]; 4]) -> Option<Matrix3<f64>> {
    let [[x0, y0], [x1, y1], [x2, y2], [x3, y3]] = *q;
    let sx = x0 - x1 + x2 - x3;
    let sy = y0 - y1 + y2 - y3;
    let (dx1, dx2, dy1, dy2) = (x1 - x2, x3 - x2, y1 - y2, y3 - y2);
    let den = dx1 * dy2 - dx2 * dy1;
    if den.abs() < 1e-300 || !den.is_finite() {
        return None;
    }
    let g = (sx * dy2 - dx2 * sy) / den;
    let h = (dx1 * sy - sx * dy1) / den;
    let m = Matrix3::new(
        x1 - x0 + g * x1,
        x3 - x0 + h * x3,
        x0,
        y1 - y0 + g * y1,
        y3 - y0 + h * y3,
        y0,
        g,
        h,
        1.0,
    );
    (m.determinant().abs() > 1e-300).then_some(m)
}

/// Applies a homography to a 2-D point.
#[inline]
pub fn apply(h: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let w = h[(2, 0)] * p[0] + h[(2, 1)] * p[1] + h[(2, 2)];
    [
        (h[(0, 0)] * p[0] + h[(0, 1)] * p[1] + h[(0, 2)]) / w,
        (h[(1, 0)] * p[0] + h[(1, 1)] * p[1] + h[(1, 2)]) / w,
    ]
}

/// Centre and isotropic scale of a point set so that the mean distance from the
/// centre becomes √2 (Hartley's normalisation), as the similarity matrix.
fn hartley(pts: &[[f64; 2]]) -> Matrix3<f64> {
    let n = pts.len() as f64;
    let (mut cx, mut cy) = (0.0, 0.0);
    for p in pts {
        cx += p[0] / n;
        cy += p[1] / n;
    }
    let mut d = 0.0;
    for p in pts {
        d += ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt() / n;
    }
    let s = if d > 0.0 {
        std::f64::consts::SQRT_2 / d
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
}

/// A Cholesky pivot of the DLT's 8×8 normal matrix below this fraction of the largest
/// means the correspondences do not determine a homography (collinear points, or all
/// but one collinear): the smallest pivot bounds the smallest eigenvalue from above,
/// so a well-posed system (eigenvalue ratio above this) is never refused, while an
/// exactly rank-deficient one leaves a pivot at rounding level (≈ 1e-16 relative).
pub const DLT_MIN_PIVOT_RATIO: f64 = 1e-12;

/// Least-squares homography `plane → image` from at least four correspondences:
/// normalised DLT with `h₃₃ = 1` (Hartley-normalised, so the plane origin is the
/// points' centroid, which is in view and keeps `h₃₃` away from 0), solved from the
/// 8×8 normal equations by Cholesky: several times cheaper than a 9×9 symmetric
/// eigen-decomposition (figures in `docs/bench.md`), and only a start for the LM.
/// `None` if the points are degenerate (see [`DLT_MIN_PIVOT_RATIO`]) or the result is
/// not finite. Any units: the normalisation makes the fit the same for pixels and
/// normalised coordinates; the returned matrix has an arbitrary scale.
pub fn fit_dlt(plane: &[[f64; 2]], image: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    if plane.len() != image.len() || plane.len() < 4 {
        return None;
    }
    let tp = hartley(plane);
    let ti = hartley(image);
    let mut ata = SMatrix::<f64, 8, 8>::zeros();
    let mut atb = SMatrix::<f64, 8, 1>::zeros();
    for (p, q) in plane.iter().zip(image) {
        let a = apply(&tp, *p);
        let b = apply(&ti, *q);
        let r1 = SMatrix::<f64, 8, 1>::from_column_slice(&[
            a[0],
            a[1],
            1.0,
            0.0,
            0.0,
            0.0,
            -b[0] * a[0],
            -b[0] * a[1],
        ]);
        let r2 = SMatrix::<f64, 8, 1>::from_column_slice(&[
            0.0,
            0.0,
            0.0,
            a[0],
            a[1],
            1.0,
            -b[1] * a[0],
            -b[1] * a[1],
        ]);
        ata += r1 * r1.transpose() + r2 * r2.transpose();
        atb += r1 * b[0] + r2 * b[1];
    }
    let chol = ata.cholesky()?;
    let (mut pmin, mut pmax) = (f64::INFINITY, 0.0f64);
    for i in 0..8 {
        let p = chol.l_dirty()[(i, i)].powi(2);
        pmin = pmin.min(p);
        pmax = pmax.max(p);
    }
    if !pmin.is_finite() || pmin <= DLT_MIN_PIVOT_RATIO * pmax {
        return None;
    }
    let h = chol.solve(&atb);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
    let ti_inv = ti.try_inverse()?;
    let m = ti_inv * hn * tp;
    m.iter().all(|v| v.is_finite()).then_some(m)
}

/// The rotation closest to the two (nearly orthonormal) columns `c1`, `c2`, completed
/// by their cross product: the pair is orthonormalised symmetrically about its
/// bisector, so neither column is preferred.
pub fn rotation_from_two_columns(c1: &Vector3<f64>, c2: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let a = c1.try_normalize(1e-300)?;
    let b = c2.try_normalize(1e-300)?;
    let s = (a + b).try_normalize(1e-300)?;
    let d = (a - b).try_normalize(1e-300)?;
    let r1 = (s + d) * std::f64::consts::FRAC_1_SQRT_2;
    let r2 = (s - d) * std::f64::consts::FRAC_1_SQRT_2;
    let r3 = r1.cross(&r2);
    Some(Matrix3::from_columns(&[r1, r2, r3]))
}

/// Decomposes a plane → normalised-image homography into the camera ← plane rotation
/// and translation (`x_c = R·(a, b, 0) + t`), choosing the sign that puts the plane
/// in front of the camera.
pub fn decompose(h: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let h1 = h.column(0).into_owned();
    let h2 = h.column(1).into_owned();
    let h3 = h.column(2).into_owned();
    let n = 0.5 * (h1.norm() + h2.norm());
    if !(n > 0.0 && n.is_finite()) {
        return None;
    }
    let mut lambda = 1.0 / n;
    if h3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let r = rotation_from_two_columns(&(h1 * lambda), &(h2 * lambda))?;
    let t = h3 * lambda;
    (t.z > 0.0).then_some((r, t))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn project(r: &Matrix3<f64>, t: &Vector3<f64>, a: f64, b: f64) -> [f64; 2] {
        let p = r * Vector3::new(a, b, 0.0) + t;
        [p.x / p.z, p.y / p.z]
    }

    #[test]
    fn four_point_and_dlt_recover_the_plane_pose() {
        let r = Rotation3::new(Vector3::new(0.4, -0.3, 0.9)).into_inner();
        let t = Vector3::new(30.0, -20.0, 900.0);
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let local = [[-25.0, -25.0], [26.0, -25.0], [26.0, 26.0], [-25.0, 26.0]];
        let img = local.map(|p| project(&r, &t, p[0], p[1]));
        let h_img = unit_square_to_quad(&img).unwrap();
        let h_loc = unit_square_to_quad(&local).unwrap();
        let h = h_img * h_loc.try_inverse().unwrap();
        for (p, q) in local.iter().zip(&img) {
            let m = apply(&h, *p);
            assert!((m[0] - q[0]).abs() < 1e-12 && (m[1] - q[1]).abs() < 1e-12);
        }
        for s in &sq {
            let _ = apply(&h_img, *s);
        }
        let (r2, t2) = decompose(&h).unwrap();
        assert!((r2 - r).abs().max() < 1e-9, "{r2} {r}");
        assert!((t2 - t).norm() < 1e-6);
        let hd = fit_dlt(&local, &img).unwrap();
        let (r3, t3) = decompose(&hd).unwrap();
        assert!((r3 - r).abs().max() < 1e-7);
        assert!((t3 - t).norm() < 1e-4);
    }

    #[test]
    fn dlt_refuses_collinear_and_nearly_collinear_points() {
        let plane: Vec<[f64; 2]> = (0..8).map(|i| [i as f64 * 10.0, 0.0]).collect();
        let image: Vec<[f64; 2]> = (0..8).map(|i| [0.1 * i as f64, 0.02]).collect();
        assert!(fit_dlt(&plane, &image).is_none());
        // All but one collinear: rank 7.
        let mut p2 = plane.clone();
        let mut i2 = image.clone();
        p2[7] = [30.0, 40.0];
        i2[7] = [0.3, 0.5];
        assert!(fit_dlt(&p2, &i2).is_none());
        // A tilted line (no exact zeros after the normalisation) is refused as well.
        let pl: Vec<[f64; 2]> = (0..8).map(|i| [i as f64 * 7.3, i as f64 * 3.1]).collect();
        let im: Vec<[f64; 2]> = (0..8)
            .map(|i| [0.05 + 0.011 * i as f64, -0.2 + 0.017 * i as f64])
            .collect();
        assert!(fit_dlt(&pl, &im).is_none());
    }

    #[test]
    fn degenerate_quad_is_rejected() {
        assert!(unit_square_to_quad(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]).is_none());
    }
}
