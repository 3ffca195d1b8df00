//! The model surface `Y(x, z)`: bilinear between the knots of `[model.surface]`, holding
//! its edge values beyond them (FORMAT.md §2); the plane Y = 0 without a table.

use crate::rig::SurfaceSpec;

/// A bilinear surface height table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Surface {
    x: Vec<f64>,
    z: Vec<f64>,
    /// `y[iz * nx + ix]`.
    y: Vec<f64>,
}

fn bracket(knots: &[f64], v: f64) -> (usize, usize, f64) {
    let n = knots.len();
    if n == 1 || v <= knots[0] {
        return (0, 0, 0.0);
    }
    if v >= knots[n - 1] {
        return (n - 1, n - 1, 0.0);
    }
    // Knot tables are short: a partition point is both simple and fast.
    let hi = knots.partition_point(|&k| k <= v).min(n - 1);
    let lo = hi - 1;
    let f = (v - knots[lo]) / (knots[hi] - knots[lo]);
    (lo, hi, f)
}

impl Surface {
    /// The plane Y = 0.
    pub fn plane() -> Self {
        Self::default()
    }

    /// From a validated `[model.surface]` table (or the plane for `None`).
    pub fn from_spec(spec: Option<&SurfaceSpec>) -> Self {
        match spec {
            None => Self::plane(),
            Some(s) => Self {
                x: s.x_mm.clone(),
                z: s.z_mm.clone(),
                y: s.y_mm.iter().flatten().copied().collect(),
            },
        }
    }

    /// Whether this is the plane Y = 0.
    pub fn is_plane(&self) -> bool {
        self.y.is_empty()
    }

    /// Height Y at (x, z), mm.
    pub fn y(&self, x: f64, z: f64) -> f64 {
        if self.y.is_empty() {
            return 0.0;
        }
        let nx = self.x.len();
        let (x0, x1, fx) = bracket(&self.x, x);
        let (z0, z1, fz) = bracket(&self.z, z);
        let a = self.y[z0 * nx + x0] * (1.0 - fx) + self.y[z0 * nx + x1] * fx;
        let b = self.y[z1 * nx + x0] * (1.0 - fx) + self.y[z1 * nx + x1] * fx;
        a * (1.0 - fz) + b * fz
    }

    /// The 3-D model point on the surface at (x, z).
    pub fn point(&self, x: f64, z: f64) -> [f64; 3] {
        [x, self.y(x, z), z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_and_clamped() {
        let s = Surface::from_spec(Some(&SurfaceSpec {
            x_mm: vec![0.0, 700.0, 1400.0],
            z_mm: vec![-300.0, 300.0],
            y_mm: vec![vec![0.0, -4.0, 0.0], vec![0.0, -8.0, 0.0]],
        }));
        assert_eq!(s.y(700.0, -300.0), -4.0);
        assert_eq!(s.y(700.0, 0.0), -6.0);
        assert_eq!(s.y(350.0, -300.0), -2.0);
        assert_eq!(s.y(700.0, 900.0), -8.0);
        assert_eq!(s.y(-50.0, 0.0), 0.0);
        assert_eq!(Surface::plane().y(3.0, 4.0), 0.0);
    }
}
