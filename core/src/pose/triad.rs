//! The TRIAD method (Black 1964): the rotation that takes two reference directions to
//! two observed ones, the first pair matched exactly and the second in its plane.
//! Used on the three fiducial centroids (model frame vs camera frame) for the rotation
//! estimate that fixes each fiducial's vertex order (paper §5.2).

use nalgebra::{Matrix3, Vector3};

/// The orthonormal triad `(v1, v1×v2, v1×(v1×v2))`, normalised; `None` if the two
/// vectors are (nearly) parallel.
fn frame(v1: &Vector3<f64>, v2: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let t1 = v1.try_normalize(1e-12)?;
    let t2 = v1.cross(v2).try_normalize(1e-12 * v1.norm() * v2.norm())?;
    let t3 = t1.cross(&t2);
    Some(Matrix3::from_columns(&[t1, t2, t3]))
}

/// The rotation `R` with `obs1 ∥ R·ref1` exactly and `obs2` in the plane of
/// `R·ref1, R·ref2`. Put the more trustworthy pair first.
pub fn triad(
    ref1: &Vector3<f64>,
    ref2: &Vector3<f64>,
    obs1: &Vector3<f64>,
    obs2: &Vector3<f64>,
) -> Option<Matrix3<f64>> {
    let m = frame(ref1, ref2)?;
    let o = frame(obs1, obs2)?;
    Some(o * m.transpose())
}

/// TRIAD on three points seen in two frames (`obs_i ≈ R·ref_i + t`): the longest edge
/// from the first point is the primary direction (its relative error is smallest).
pub fn triad_points(refs: &[Vector3<f64>; 3], obs: &[Vector3<f64>; 3]) -> Option<Matrix3<f64>> {
    let (r1, r2) = (refs[1] - refs[0], refs[2] - refs[0]);
    let (o1, o2) = (obs[1] - obs[0], obs[2] - obs[0]);
    if r1.norm_squared() >= r2.norm_squared() {
        triad(&r1, &r2, &o1, &o2)
    } else {
        triad(&r2, &r1, &o2, &o1)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn recovers_a_rotation() {
        let r = Rotation3::new(Vector3::new(-0.7, 2.1, 0.4)).into_inner();
        let t = Vector3::new(5.0, -3.0, 1000.0);
        let refs = [
            Vector3::new(145.0, 0.0, 175.0),
            Vector3::new(145.0, 0.0, -175.0),
            Vector3::new(1085.0, 0.0, 0.0),
        ];
        let obs = refs.map(|p| r * p + t);
        let est = triad_points(&refs, &obs).unwrap();
        assert!((est - r).abs().max() < 1e-12);
        assert!(triad(&refs[0], &refs[0], &obs[0], &obs[0]).is_none());
    }
}
