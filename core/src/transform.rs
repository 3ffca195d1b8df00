//! Rigid transforms between the model frame and the camera frame:
//! `x_c = R·X + t` (FORMAT.md §1), with R stored as a Rodrigues vector.
//!
//! Besides the pose itself this file holds the derivative of the Rodrigues map
//! `R(v) = exp([v]×)` with respect to `v` (Gallego & Yezzi, "A compact formula for the
//! derivative of a 3-D rotation in exponential coordinates", JMIV 2015), which the
//! projection Jacobians of [`crate::camera`] and the PnP solver build on.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Rotation3, Vector3};

/// Below this rotation angle (rad) the Rodrigues derivative uses its second-order
/// series instead of the closed form, whose `1/|v|²` would lose precision.
const SMALL_ANGLE: f64 = 1e-5;

/// A camera pose: the model-to-camera transform `x_c = R·X + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rodrigues vector of R (axis × angle, radians).
    pub rvec: Vector3<f64>,
    /// Translation, mm.
    pub t: Vector3<f64>,
}

/// A rotation matrix together with its derivatives `∂R/∂v_i` with respect to the
/// three components of its Rodrigues vector `v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationJacobian {
    /// `R(v)`.
    pub r: Matrix3<f64>,
    /// `∂R/∂v_x`, `∂R/∂v_y`, `∂R/∂v_z`.
    pub dr: [Matrix3<f64>; 3],
}

/// The skew-symmetric cross-product matrix `[w]×` (so `[w]× a = w × a`).
#[inline]
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

impl RotationJacobian {
    /// `R(v)` and `∂R/∂v` for the Rodrigues vector `v`.
    pub fn new(v: &Vector3<f64>) -> Self {
        let theta2 = v.norm_squared();
        let r = Rotation3::new(*v).into_inner();
        let mut dr = [Matrix3::zeros(); 3];
        if theta2 < SMALL_ANGLE * SMALL_ANGLE {
            // R ≈ I + [v]× + ½[v]×², so ∂R/∂v_i ≈ [e_i]× + ½([e_i]×[v]× + [v]×[e_i]×).
            let vx = skew(v);
            for (i, d) in dr.iter_mut().enumerate() {
                let ei = skew(&Vector3::ith(i, 1.0));
                *d = ei + 0.5 * (ei * vx + vx * ei);
            }
        } else {
            // Gallego & Yezzi eq. (9): ∂R/∂v_i = (v_i [v]× + [v × (I − R) e_i]×) R / |v|².
            let vx = skew(v);
            let i_minus_r = Matrix3::identity() - r;
            for (i, d) in dr.iter_mut().enumerate() {
                let col = i_minus_r.column(i).into_owned();
                *d = (v[i] * vx + skew(&v.cross(&col))) * r / theta2;
            }
        }
        Self { r, dr }
    }
}

impl Pose {
    /// The identity pose.
    pub fn identity() -> Self {
        Self {
            rvec: Vector3::zeros(),
            t: Vector3::zeros(),
        }
    }

    /// From a rotation matrix and translation.
    pub fn from_rt(r: &Matrix3<f64>, t: Vector3<f64>) -> Self {
        let rot = Rotation3::from_matrix_unchecked(*r);
        Self {
            rvec: rot.scaled_axis(),
            t,
        }
    }

    /// The rotation matrix R.
    pub fn rotation(&self) -> Matrix3<f64> {
        Rotation3::new(self.rvec).into_inner()
    }

    /// R and its derivative with respect to `rvec`.
    pub fn rotation_jacobian(&self) -> RotationJacobian {
        RotationJacobian::new(&self.rvec)
    }

    /// Model point → camera frame.
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rotation() * x + self.t
    }

    /// Camera centre in the model frame: `−Rᵀ t`.
    pub fn camera_centre(&self) -> Vector3<f64> {
        -(self.rotation().transpose() * self.t)
    }

    /// The same pose with its Rodrigues vector folded into the canonical range
    /// `|rvec| ≤ π` (a solver adding steps to `rvec` may wander past π).
    pub fn canonical(&self) -> Self {
        let theta = self.rvec.norm();
        if theta <= PI {
            return *self;
        }
        // exp([v]×) is 2π-periodic along the axis: v and v·(1 − 2πk/|v|) are the same R.
        let turns = ((theta + PI) / (2.0 * PI)).floor();
        let rvec = self.rvec * (1.0 - 2.0 * PI * turns / theta);
        Self { rvec, t: self.t }
    }

    /// The angle (rad) of the rotation taking this pose's R to `other`'s.
    pub fn rotation_angle_to(&self, other: &Pose) -> f64 {
        rotation_angle_between(&self.rotation(), &other.rotation())
    }
}

/// The angle (rad) of `Aᵀ B`, the rotation taking A to B.
pub fn rotation_angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let c = ((a.transpose() * b).trace() - 1.0) / 2.0;
    c.clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn rodrigues_round_trip() {
        let p = Pose {
            rvec: Vector3::new(0.3, -1.2, 2.0),
            t: Vector3::new(1.0, 2.0, 3.0),
        };
        let q = Pose::from_rt(&p.rotation(), p.t);
        assert!((p.rvec - q.rvec).norm() < 1e-12);
        let c = p.camera_centre();
        assert!(p.apply(&c).norm() < 1e-9);
    }

    fn fd_check(v: Vector3<f64>) {
        let j = RotationJacobian::new(&v);
        let h = 1e-6;
        for i in 0..3 {
            let mut a = v;
            let mut b = v;
            a[i] += h;
            b[i] -= h;
            let fd = (Rotation3::new(a).into_inner() - Rotation3::new(b).into_inner()) / (2.0 * h);
            let err = (fd - j.dr[i]).abs().max();
            assert!(err < 1e-8, "v={v:?} i={i} err={err}");
        }
    }

    #[test]
    fn rodrigues_derivative_matches_finite_differences() {
        fd_check(Vector3::new(0.3, -1.2, 2.0));
        fd_check(Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0));
        fd_check(Vector3::new(3.1, 0.2, -0.1));
        fd_check(Vector3::new(1e-7, -2e-7, 3e-7));
        fd_check(Vector3::new(2e-5, 1e-5, -1e-5));
        fd_check(Vector3::zeros());
    }

    #[test]
    fn canonical_keeps_the_rotation() {
        let p = Pose {
            rvec: Vector3::new(0.0, 0.0, 4.0),
            t: Vector3::zeros(),
        };
        let q = p.canonical();
        assert!(q.rvec.norm() <= PI);
        assert!(p.rotation_angle_to(&q) < 1e-7);
        assert!((q.rvec.z - (4.0 - 2.0 * PI)).abs() < 1e-12);
        let big = Pose {
            rvec: Vector3::new(9.0, 0.0, 0.0),
            t: Vector3::zeros(),
        };
        assert!(big.canonical().rvec.norm() <= PI);
        assert!(big.rotation_angle_to(&big.canonical()) < 1e-7);
    }
}
