//! The per-frame map from grid cells to sensor positions.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::camera::CameraModel;
use crate::grid::Grid;
use crate::rig::Rig;
use crate::surface::Surface;
use crate::transform::Pose;

/// Grid rows per rayon task when building the map. 8 rows of 1649 cells ≈ 13 k
/// projections ≈ 0.15 ms: large enough that scheduling is noise, small enough to balance
/// two cores.
const ROWS_PER_TASK: usize = 8;

/// For every grid cell, the distorted sensor position `(u, v)` of its model point, or
/// NaN where the point is behind the camera or off the sensor.
#[derive(Debug, Clone)]
pub struct GridMap {
    grid: Grid,
    /// `pos[i * width + j] = [u, v]`, pixels; `[NaN, NaN]` = invalid.
    pos: Vec<[f32; 2]>,
    valid: usize,
}

impl GridMap {
    /// A map for the rig's output grid (all cells invalid until [`GridMap::build`]).
    pub fn new(rig: &Rig) -> Self {
        Self::for_grid(Grid::from(&rig.grid))
    }

    /// A map for any grid (e.g. a refined one for super-resolution).
    pub fn for_grid(grid: Grid) -> Self {
        Self {
            grid,
            pos: vec![[f32::NAN; 2]; grid.width * grid.height],
            valid: 0,
        }
    }

    /// The grid this map covers.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.pos.capacity() * std::mem::size_of::<[f32; 2]>()
    }

    /// Sensor positions, row-major over the grid.
    #[inline]
    pub fn positions(&self) -> &[[f32; 2]] {
        &self.pos
    }

    /// Row `i` of sensor positions.
    #[inline]
    pub fn row(&self, i: usize) -> &[[f32; 2]] {
        &self.pos[i * self.grid.width..(i + 1) * self.grid.width]
    }

    /// Sensor position of cell (column j, row i), `None` if invalid.
    pub fn at(&self, j: usize, i: usize) -> Option<[f32; 2]> {
        let p = self.pos[i * self.grid.width + j];
        p[0].is_finite().then_some(p)
    }

    /// How many cells map onto the sensor.
    pub fn valid_count(&self) -> usize {
        self.valid
    }

    /// Sets every position from `f(column, row)` (tests only).
    #[cfg(test)]
    pub(crate) fn set_positions_for_test(&mut self, f: impl Fn(usize, usize) -> [f32; 2]) {
        let w = self.grid.width;
        for (n, p) in self.pos.iter_mut().enumerate() {
            *p = f(n % w, n / w);
        }
        self.valid = self.pos.iter().filter(|p| p[0].is_finite()).count();
    }

    /// Projects every grid point `(x, Y(x, z), z)` through `pose` and the camera's
    /// distortion. Cells behind the camera or outside the sensor (pixel centres at
    /// integers, the sensor spanning [−½, w − ½]) are marked invalid. Does not allocate.
    pub fn build(&mut self, camera: &CameraModel, pose: &Pose, surface: &Surface) {
        let grid = self.grid;
        let r = pose.rotation();
        let t = pose.t;
        let plane = surface.is_plane();
        let w = grid.width;
        self.valid = self
            .pos
            .par_chunks_mut(w * ROWS_PER_TASK)
            .enumerate()
            .map(|(chunk, rows)| {
                let mut n = 0usize;
                for (ri, row) in rows.chunks_mut(w).enumerate() {
                    let i = chunk * ROWS_PER_TASK + ri;
                    let z = grid.z(i);
                    // The camera-frame point is affine in x at fixed z on the plane:
                    // pc = base + x·R[:,0] (+ Y·R[:,1]).
                    let base = r.column(2) * z + t;
                    for (j, p) in row.iter_mut().enumerate() {
                        let x = grid.x(j);
                        let y = if plane { 0.0 } else { surface.y(x, z) };
                        let pc: Vector3<f64> = base + r.column(0) * x + r.column(1) * y;
                        *p = match camera.project_camera(&pc) {
                            Some(uv) if camera.contains(uv, 0.0) => {
                                n += 1;
                                [uv[0] as f32, uv[1] as f32]
                            }
                            _ => [f32::NAN; 2],
                        };
                    }
                }
                n
            })
            .sum();
    }

    /// Median sensor-pixel size on the model, in grid pixels per sensor pixel, from the
    /// map's local Jacobian (central differences) at a sparse set of valid cells; `None`
    /// if too few cells are valid. Used to convert sensor-pixel filter widths to grid
    /// pixels. Allocation-free (fixed sample of ≤ 255 cells).
    pub fn grid_px_per_sensor_px(&self) -> Option<f64> {
        let (w, h) = (self.grid.width, self.grid.height);
        let mut s: heapless::Vec<f64, 256> = heapless::Vec::new();
        for si in 1..16 {
            for sj in 1..16 {
                let (i, j) = (si * h / 16, sj * w / 16);
                if i == 0 || j == 0 || i + 1 >= h || j + 1 >= w {
                    continue;
                }
                let (Some(a), Some(b), Some(c), Some(d)) = (
                    self.at(j + 1, i),
                    self.at(j - 1, i),
                    self.at(j, i + 1),
                    self.at(j, i - 1),
                ) else {
                    continue;
                };
                let dux = (a[0] - b[0]) as f64 * 0.5;
                let dvx = (a[1] - b[1]) as f64 * 0.5;
                let duz = (c[0] - d[0]) as f64 * 0.5;
                let dvz = (c[1] - d[1]) as f64 * 0.5;
                let det = (dux * dvz - dvx * duz).abs();
                if det > 0.0 {
                    // sensor px² per grid px² → grid px per sensor px.
                    let _ = s.push(1.0 / det.sqrt());
                }
            }
        }
        if s.len() < 4 {
            return None;
        }
        s.sort_unstable_by(f64::total_cmp);
        Some(s[s.len() / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::GridSpec;

    pub(crate) fn fronto_camera() -> (CameraModel, Pose) {
        let cam = CameraModel {
            fx: 1000.0,
            fy: 1000.0,
            cx: 99.5,
            cy: 79.5,
            dist: [0.0; 8],
            width: 200,
            height: 160,
        };
        // Camera 1000 mm in front of the plane, looking along +Y, image v down = −Z.
        let r = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        let pose = Pose::from_rt(&r, Vector3::new(0.0, 0.0, 1000.0));
        (cam, pose)
    }

    #[test]
    fn fronto_parallel_map_is_affine() {
        let (cam, pose) = fronto_camera();
        let grid = Grid::from(&GridSpec {
            x_min_mm: -50.0,
            x_max_mm: 50.0,
            z_min_mm: -40.0,
            z_max_mm: 40.0,
            pitch_mm: 0.5,
        });
        let mut m = GridMap::for_grid(grid);
        m.build(&cam, &pose, &Surface::plane());
        // 1 mm = 1 px: u = x + 99.5, v = −z + 79.5.
        let p = m.at(100, 80).expect("test");
        assert!(
            (p[0] - 99.5).abs() < 1e-4 && (p[1] - 79.5).abs() < 1e-4,
            "{p:?}"
        );
        let p = m.at(0, 0).expect("test");
        assert!(
            (p[0] - 49.5).abs() < 1e-4 && (p[1] - 39.5).abs() < 1e-4,
            "{p:?}"
        );
        assert_eq!(m.valid_count(), grid.width * grid.height);
        assert!((m.grid_px_per_sensor_px().expect("test") - 2.0).abs() < 1e-6);
    }

    #[test]
    fn off_sensor_and_behind_are_invalid() {
        let (cam, pose) = fronto_camera();
        let grid = Grid::from(&GridSpec {
            x_min_mm: -150.0,
            x_max_mm: 150.0,
            z_min_mm: -10.0,
            z_max_mm: 10.0,
            pitch_mm: 1.0,
        });
        let mut m = GridMap::for_grid(grid);
        m.build(&cam, &pose, &Surface::plane());
        assert!(m.at(0, 10).is_none());
        assert!(m.at(150, 10).is_some());
        assert_eq!(m.valid_count(), 201 * 21);
        let behind = Pose::from_rt(&pose.rotation(), Vector3::new(0.0, 0.0, -1000.0));
        m.build(&cam, &behind, &Surface::plane());
        assert_eq!(m.valid_count(), 0);
    }
}
