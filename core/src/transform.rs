//! Rigid transforms between the model frame and the camera frame:
//! `x_c = R·X + t` (FORMAT.md §1), with R stored as a Rodrigues vector.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// A camera pose: the model-to-camera transform `x_c = R·X + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rodrigues vector of R (axis × angle, radians).
    pub rvec: Vector3<f64>,
    /// Translation, mm.
    pub t: Vector3<f64>,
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

    /// Model point → camera frame.
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rotation() * x + self.t
    }

    /// Camera centre in the model frame: `−Rᵀ t`.
    pub fn camera_centre(&self) -> Vector3<f64> {
        -(self.rotation().transpose() * self.t)
    }
}

#[cfg(test)]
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
}
