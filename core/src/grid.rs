//! The output grid of FORMAT.md §1: column j is `x = x_min + j·pitch`, row i is
//! `z = z_max − i·pitch` (row 0 on top, +Z up, flow left to right).

use crate::rig::GridSpec;

/// A validated output grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// First column's x, mm.
    pub x_min: f64,
    /// Top row's z, mm.
    pub z_max: f64,
    /// Pitch, mm.
    pub pitch: f64,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl From<&GridSpec> for Grid {
    fn from(g: &GridSpec) -> Self {
        Self {
            x_min: g.x_min_mm,
            z_max: g.z_max_mm,
            pitch: g.pitch_mm,
            width: ((g.x_max_mm - g.x_min_mm) / g.pitch_mm).round() as usize + 1,
            height: ((g.z_max_mm - g.z_min_mm) / g.pitch_mm).round() as usize + 1,
        }
    }
}

impl Grid {
    /// x of column j, mm.
    #[inline]
    pub fn x(&self, j: usize) -> f64 {
        self.x_min + j as f64 * self.pitch
    }

    /// z of row i, mm.
    #[inline]
    pub fn z(&self, i: usize) -> f64 {
        self.z_max - i as f64 * self.pitch
    }

    /// Fractional column of x.
    #[inline]
    pub fn col_of(&self, x: f64) -> f64 {
        (x - self.x_min) / self.pitch
    }

    /// Fractional row of z.
    #[inline]
    pub fn row_of(&self, z: f64) -> f64 {
        (self.z_max - z) / self.pitch
    }

    /// A grid with `factor`× finer pitch over the same extent (for super-resolution).
    pub fn refined(&self, factor: usize) -> Self {
        Self {
            x_min: self.x_min,
            z_max: self.z_max,
            pitch: self.pitch / factor as f64,
            width: (self.width - 1) * factor + 1,
            height: (self.height - 1) * factor + 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_example_grid_size() {
        let g = Grid::from(&GridSpec {
            x_min_mm: 205.0,
            x_max_mm: 1029.0,
            z_min_mm: -203.0,
            z_max_mm: 203.0,
            pitch_mm: 0.5,
        });
        assert_eq!((g.width, g.height), (1649, 813));
        assert_eq!(g.z(0), 203.0);
        assert_eq!(g.z(812), -203.0);
        assert_eq!(g.x(1648), 1029.0);
    }
}
