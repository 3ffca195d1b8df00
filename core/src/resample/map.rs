//! The per-frame map from grid cells to sensor positions.
//!
//! [`GridMap::build`] projects every cell exactly. Along a row the camera-frame point
//! is affine in the column, so each cell costs one step add, one division for the
//! perspective and one for the rational distortion (none without k4..k6), in
//! branch-free blocks that vectorise (`RowProjector`), compiled per instruction set
//! ([`crate::kernels::dispatch`]; the copies give the same bits).
//!
//! [`GridMap::build_interpolated`] (what the pipeline runs, on a plane) projects exactly
//! only on an adaptive lattice and fills the rest bilinearly, within a stated bound of
//! the exact map ([`super::lattice`]). A curved surface table is only piecewise
//! bilinear, and its kinks could hide between the check points, so there the exact
//! build runs. Figures: `docs/bench.md`.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::CoreError;
use crate::camera::CameraModel;
use crate::grid::Grid;
use crate::kernels::dispatch::{Detected, Isa};
use crate::rig::Rig;
use crate::surface::Surface;
use crate::transform::Pose;

/// Grid rows per rayon task when building the map. 8 rows of 1649 cells ≈ 13 k
/// projections ≈ 0.15 ms: large enough that scheduling is noise, small enough to balance
/// two cores.
const ROWS_PER_TASK: usize = 8;

/// Cells per block of [`RowProjector::row`]: 64 × 5 f64 arrays = 2.5 KiB of stack, in L1.
const BLOCK: usize = 64;

/// For every grid cell, the distorted sensor position `(u, v)` of its model point, or
/// NaN where the point is behind the camera or off the sensor.
#[derive(Debug, Clone)]
pub struct GridMap {
    grid: Grid,
    /// `pos[i * width + j] = [u, v]`, pixels; `[NaN, NaN]` = invalid.
    pos: Vec<[f32; 2]>,
    valid: usize,
    /// Per row, the columns from its first valid cell to one past its last
    /// (`[0, 0]`: no valid cell): what the remap visits.
    spans: Vec<[u32; 2]>,
    /// The compiled copy of the projection loop that runs ([`Isa::detect`] unless set).
    isa: Detected,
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
            spans: vec![[0, 0]; grid.height],
            isa: Isa::detect(),
        }
    }

    /// The instruction set whose copy of the projection loop runs.
    pub fn isa(&self) -> Isa {
        self.isa.isa()
    }

    /// Forces the instruction set (tests, benches); an error if this CPU cannot run it.
    pub fn set_isa(&mut self, isa: Isa) -> Result<(), CoreError> {
        self.isa = isa.require()?;
        Ok(())
    }

    /// The grid this map covers.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.pos.capacity() * std::mem::size_of::<[f32; 2]>() + self.spans.capacity() * 8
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
        self.find_spans();
    }

    /// The columns of row `i` from its first valid cell to one past its last (empty
    /// when the row has none). Cells outside are invalid; inside, some may be too (a
    /// hole): the remap visits only the span.
    pub fn span(&self, i: usize) -> std::ops::Range<usize> {
        let [a, b] = self.spans[i];
        a as usize..b as usize
    }

    /// Finds every row's span: from each end inward to the first valid cell, so a map
    /// valid to its edges costs two reads per row.
    fn find_spans(&mut self) {
        let w = self.grid.width;
        for (row, span) in self.pos.chunks(w.max(1)).zip(self.spans.iter_mut()) {
            let first = row.iter().position(|p| p[0].is_finite());
            *span = match first {
                Some(a) => {
                    let b = row.iter().rposition(|p| p[0].is_finite()).map_or(a, |b| b) + 1;
                    [a as u32, b as u32]
                }
                None => [0, 0],
            };
        }
    }

    /// Projects every grid point `(x, Y(x, z), z)` through `pose` and the camera's
    /// distortion. Cells behind the camera or outside the sensor (pixel centres at
    /// integers, the sensor spanning [−½, w − ½]) are marked invalid. Does not allocate.
    pub fn build(&mut self, camera: &CameraModel, pose: &Pose, surface: &Surface) {
        let job = RowsJob::new(self.grid, camera, pose, surface);
        let isa = self.isa;
        let w = self.grid.width;
        self.valid = self
            .pos
            .par_chunks_mut(w * ROWS_PER_TASK)
            .enumerate()
            .map(|(chunk, rows)| job.fill_with(isa, chunk * ROWS_PER_TASK, rows))
            .sum();
        self.find_spans();
    }

    /// [`Self::build`], but exact only on an adaptive lattice and bilinear in between,
    /// within `tol_px` of the exact map (see [`super::lattice`] for the bound and its
    /// proof). Tiles of [`super::lattice::TILE`] cells are refined where the check
    /// fails, down to exact rows. On a curved surface table (piecewise bilinear, with
    /// kinks the check points can miss) this is [`Self::build`]. Does not allocate.
    pub fn build_interpolated(
        &mut self,
        camera: &CameraModel,
        pose: &Pose,
        surface: &Surface,
        tol_px: f64,
    ) {
        if !surface.is_plane() || tol_px.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return self.build(camera, pose, surface);
        }
        let grid = self.grid;
        let job = RowsJob::new(grid, camera, pose, surface);
        debug_assert!(job.plane);
        let (w, h) = (grid.width, grid.height);
        let tile = super::lattice::TILE;
        self.valid = self
            .pos
            .par_chunks_mut(w * tile)
            .enumerate()
            .map(|(band, rows)| {
                let i0 = band * tile;
                let nrows = rows.len() / w;
                let mut lat = super::lattice::Lattice {
                    job: &job,
                    rows,
                    first_row: i0,
                    tol: tol_px,
                };
                let mut n = 0;
                let mut j0 = 0;
                while j0 < w {
                    let j1 = (j0 + tile).min(w) - 1;
                    n += lat.tile(j0, j1, 0, nrows - 1);
                    j0 = j1 + 1;
                }
                debug_assert!(i0 + nrows <= h);
                n
            })
            .sum();
        self.find_spans();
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

/// Exact sensor positions of single grid cells under one pose: what
/// [`GridMap::build`] stores for those cells (same formulas, same bits), without a map.
/// For the few cells a stage needs after the frame's map has been rebuilt for the next
/// frame (the burst quality's contrast samples, [`crate::stats::QualityStats`]).
pub struct CellProjector<'a> {
    job: RowsJob<'a>,
}

impl<'a> CellProjector<'a> {
    /// The projector of `pose` on `grid` and `surface` through `camera`.
    pub fn new(grid: Grid, camera: &CameraModel, pose: &Pose, surface: &'a Surface) -> Self {
        Self {
            job: RowsJob::new(grid, camera, pose, surface),
        }
    }

    /// Sensor position of cell (column j, row i), `None` if invalid (behind the camera
    /// or off the sensor): [`GridMap::at`] after [`GridMap::build`].
    pub fn at(&self, j: usize, i: usize) -> Option<[f32; 2]> {
        self.job.cell(j, i).map(|[u, v]| [u as f32, v as f32])
    }
}

impl std::fmt::Debug for CellProjector<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CellProjector")
            .field("grid", &self.job.grid)
            .finish_non_exhaustive()
    }
}

/// What [`GridMap::build`] needs to fill a run of grid rows.
pub(super) struct RowsJob<'a> {
    grid: Grid,
    proj: RowProjector,
    surface: &'a Surface,
    plane: bool,
    step: Vector3<f64>,
    rx: Vector3<f64>,
    ry: Vector3<f64>,
    rz: Vector3<f64>,
    t: Vector3<f64>,
}

impl<'a> RowsJob<'a> {
    /// The job of `pose` on `grid` and `surface`.
    fn new(grid: Grid, camera: &CameraModel, pose: &Pose, surface: &'a Surface) -> Self {
        let r = pose.rotation();
        Self {
            grid,
            proj: RowProjector::new(camera),
            surface,
            plane: surface.is_plane(),
            // Camera-frame step per column: pitch·R[:,0] (x is affine in j).
            step: r.column(0) * grid.pitch,
            rx: r.column(0).into_owned(),
            ry: r.column(1).into_owned(),
            rz: r.column(2).into_owned(),
            t: pose.t,
        }
    }

    /// The exact position of cell (j, i) on any surface, `None` if invalid: the bits
    /// [`GridMap::build`] stores, before the f32 rounding.
    fn cell(&self, j: usize, i: usize) -> Option<[f64; 2]> {
        if self.plane {
            return self.plane_cell(j, i);
        }
        let z = self.grid.z(i);
        let origin = self.rz * z + self.t + self.rx * self.grid.x_min;
        let p = origin + self.step * j as f64 + self.ry * self.surface.y(self.grid.x(j), z);
        self.proj.point(p)
    }

    /// Fills `rows` (whole grid rows from `first_row`) with the chosen instruction
    /// set's copy of the code; returns the valid count.
    #[allow(unsafe_code)]
    pub(super) fn fill_with(
        &self,
        isa: Detected,
        first_row: usize,
        rows: &mut [[f32; 2]],
    ) -> usize {
        match isa.isa() {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                // SAFETY: a `Detected` of `Avx2` is only made by `Isa::check` after
                // `is_x86_feature_detected!` found avx2 and fma, all this copy enables.
                unsafe { self.fill_avx2(first_row, rows) }
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                // SAFETY: a `Detected` of `Avx512` is only made by `Isa::check` after
                // avx512f, avx512bw, avx2 and fma were detected, all this copy enables.
                unsafe { self.fill_avx512(first_row, rows) }
            }
            _ => self.fill(first_row, rows),
        }
    }

    /// [`Self::fill_body`] for the target's baseline (SSE2 / NEON).
    #[inline(never)]
    fn fill(&self, first_row: usize, rows: &mut [[f32; 2]]) -> usize {
        self.fill_body(first_row, rows)
    }

    /// [`Self::fill_body`] compiled with AVX2 + FMA (4 f64 lanes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn fill_avx2(&self, first_row: usize, rows: &mut [[f32; 2]]) -> usize {
        self.fill_body(first_row, rows)
    }

    /// [`Self::fill_body`] compiled with AVX-512 F/BW (8 f64 lanes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
    fn fill_avx512(&self, first_row: usize, rows: &mut [[f32; 2]]) -> usize {
        self.fill_body(first_row, rows)
    }

    /// Grid columns.
    pub(super) fn grid_width(&self) -> usize {
        self.grid.width
    }

    /// The camera-frame point of cell (j, i) on a plane, as [`Self::fill_body`]
    /// computes it (same operations, same bits).
    #[inline(always)]
    fn plane_point(&self, j: usize, i: usize) -> Vector3<f64> {
        let origin = self.rz * self.grid.z(i) + self.t + self.rx * self.grid.x_min;
        origin + self.step * j as f64
    }

    /// The exact position of cell (j, i) on a plane, `None` if invalid: the bits
    /// [`GridMap::build`] stores, before the f32 rounding.
    pub(super) fn plane_cell(&self, j: usize, i: usize) -> Option<[f64; 2]> {
        self.proj.point(self.plane_point(j, i))
    }

    /// Cells `j0..=j1` of row `i` (`row` is that row's `j0..=j1`) exactly, on a
    /// plane (the baseline copy; every copy gives the same bits); returns the valid count.
    pub(super) fn plane_segment(&self, i: usize, j0: usize, row: &mut [[f32; 2]]) -> usize {
        let origin = self.rz * self.grid.z(i) + self.t + self.rx * self.grid.x_min;
        let step = self.step;
        self.proj.row(row, |k| origin + step * (j0 + k) as f64)
    }

    #[inline(always)]
    fn fill_body(&self, first_row: usize, rows: &mut [[f32; 2]]) -> usize {
        let grid = self.grid;
        let (step, ry) = (self.step, self.ry);
        let mut n = 0usize;
        for (ri, row) in rows.chunks_mut(grid.width).enumerate() {
            let z = grid.z(first_row + ri);
            // pc(j) = R·(x_j, Y, z) + t = origin + j·step (+ Y·R[:,1]).
            let origin = self.rz * z + self.t + self.rx * grid.x_min;
            n += if self.plane {
                self.proj.row(row, |j| origin + step * j as f64)
            } else {
                let surface = self.surface;
                self.proj.row(row, |j| {
                    origin + step * j as f64 + ry * surface.y(grid.x(j), z)
                })
            };
        }
        n
    }
}

/// [`CameraModel::project_camera`] + [`CameraModel::contains`] flattened for the map's
/// inner loop: the constants unpacked once, no `Option`, and a branch-free select of
/// the result (the behind-camera and off-sensor tests become masks), which let LLVM
/// schedule the two divisions of neighbouring cells together. Same formulas in the
/// same order as the camera model, so results agree to f64 rounding (tested).
///
/// Without the rational terms (k4 = k5 = k6 = 0: the 5-coefficient model, the flight
/// camera's) the radial denominator is `1 + 0·r² + 0·r⁴ + 0·r⁶ = 1` exactly for every
/// finite r², and `num / 1 = num` exactly, so that division (one of the two per cell)
/// is skipped: the same bits. (A non-finite r² makes the result non-finite, hence
/// invalid, both ways.)
struct RowProjector {
    d: [f64; 8],
    f: [f64; 2],
    c: [f64; 2],
    hi: [f64; 2],
    rational: bool,
}

impl RowProjector {
    fn new(cam: &CameraModel) -> Self {
        Self {
            d: cam.dist,
            f: [cam.fx, cam.fy],
            c: [cam.cx, cam.cy],
            hi: [cam.width as f64 - 0.5, cam.height as f64 - 0.5],
            rational: cam.dist[5..].iter().any(|&k| k != 0.0),
        }
    }

    /// The position of one camera-frame point, `None` if invalid: the same formulas
    /// in the same order as [`Self::row_impl`], so the same f64 result.
    fn point(&self, p: Vector3<f64>) -> Option<[f64; 2]> {
        let [k1, k2, p1, p2, k3, k4, k5, k6] = self.d;
        let [hu, hv] = self.hi;
        let iz = 1.0 / p.z;
        let (x, y) = (p.x * iz, p.y * iz);
        let r2 = x * x + y * y;
        let r4 = r2 * r2;
        let r6 = r4 * r2;
        let num = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
        let radial = if self.rational {
            num / (1.0 + k4 * r2 + k5 * r4 + k6 * r6)
        } else {
            num
        };
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let u = self.f[0] * xd + self.c[0];
        let v = self.f[1] * yd + self.c[1];
        let ok = (p.z > 1e-9) & (u >= -0.5) & (v >= -0.5) & (u <= hu) & (v <= hv);
        ok.then_some([u, v])
    }

    /// Fills `row[j]` from the camera-frame points `pc(j)`; returns the valid count.
    /// Works in blocks of [`BLOCK`] cells through stack arrays, in three branch-free
    /// passes (points; division + distortion; mask + store) so the middle one, all the
    /// arithmetic, vectorises over cells (2 f64 lanes on SSE2 / NEON).
    #[inline(always)]
    fn row(&self, row: &mut [[f32; 2]], pc: impl Fn(usize) -> Vector3<f64>) -> usize {
        if self.rational {
            self.row_impl::<true>(row, pc)
        } else {
            self.row_impl::<false>(row, pc)
        }
    }

    /// [`Self::row`] with (`RATIONAL`) or without the rational denominator.
    #[inline(always)]
    fn row_impl<const RATIONAL: bool>(
        &self,
        row: &mut [[f32; 2]],
        pc: impl Fn(usize) -> Vector3<f64>,
    ) -> usize {
        let [k1, k2, p1, p2, k3, k4, k5, k6] = self.d;
        let [hu, hv] = self.hi;
        let mut n = 0usize;
        for (b, out) in row.chunks_mut(BLOCK).enumerate() {
            let mut px = [0.0f64; BLOCK];
            let mut py = [0.0f64; BLOCK];
            // Unused tail lanes stay at z = 1 (finite, ignored).
            let mut pz = [1.0f64; BLOCK];
            for k in 0..out.len() {
                let p = pc(b * BLOCK + k);
                (px[k], py[k], pz[k]) = (p.x, p.y, p.z);
            }
            let mut us = [0.0f64; BLOCK];
            let mut vs = [0.0f64; BLOCK];
            for k in 0..BLOCK {
                let iz = 1.0 / pz[k];
                let (x, y) = (px[k] * iz, py[k] * iz);
                let r2 = x * x + y * y;
                let r4 = r2 * r2;
                let r6 = r4 * r2;
                let num = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
                let radial = if RATIONAL {
                    num / (1.0 + k4 * r2 + k5 * r4 + k6 * r6)
                } else {
                    num
                };
                let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
                let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
                us[k] = self.f[0] * xd + self.c[0];
                vs[k] = self.f[1] * yd + self.c[1];
            }
            for (k, o) in out.iter_mut().enumerate() {
                let (u, v) = (us[k], vs[k]);
                // `&`, not `&&`: five compares and a select on vectors rather than five
                // early-exit branches per cell (seen in `perf annotate`); same result.
                let ok = (pz[k] > 1e-9) & (u >= -0.5) & (v >= -0.5) & (u <= hu) & (v <= hv);
                n += ok as usize;
                *o = if ok {
                    [u as f32, v as f32]
                } else {
                    [f32::NAN; 2]
                };
            }
        }
        n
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

    /// Max |map − exact per-cell projection| over the valid cells, and whether the
    /// validity masks agree (mismatches only allowed within 1e-6 px of the sensor edge).
    fn worst_vs_exact(cam: &CameraModel, pose: &Pose, surface: &Surface, grid: Grid) -> f64 {
        let mut m = GridMap::for_grid(grid);
        m.build(cam, pose, surface);
        let mut worst = 0.0f64;
        let mut valid = 0;
        for i in 0..grid.height {
            for j in 0..grid.width {
                let (x, z) = (grid.x(j), grid.z(i));
                let pm = Vector3::new(x, surface.y(x, z), z);
                let exact = cam.project(pose, &pm).filter(|uv| cam.contains(*uv, 0.0));
                match (m.at(j, i), exact) {
                    (Some(p), Some(e)) => {
                        valid += 1;
                        worst = worst
                            .max((p[0] as f64 - e[0]).abs())
                            .max((p[1] as f64 - e[1]).abs());
                    }
                    (None, None) => {}
                    (_, e) => {
                        let e = e.unwrap_or([f64::NAN; 2]);
                        panic!("mask mismatch at ({j}, {i}): {e:?}");
                    }
                }
            }
        }
        assert_eq!(valid, m.valid_count());
        assert!(valid > grid.width * grid.height / 10, "{valid}");
        worst
    }

    /// The flight rig's 1024² camera with mild distortion (the map tests' camera).
    fn flight_camera() -> CameraModel {
        CameraModel {
            fx: 2800.0,
            fy: 2800.0,
            cx: 511.5,
            cy: 511.5,
            dist: [-0.05, 0.01, 0.0005, -0.0003, 0.0, 0.0, 0.0, 0.0],
            width: 1024,
            height: 1024,
        }
    }

    #[test]
    fn flight_map_matches_exact_projection() {
        let cam = flight_camera();
        let base = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        let r = nalgebra::Rotation3::from_euler_angles(0.02, -0.03, 0.05).into_inner() * base;
        let t = Vector3::new(0.0, 0.0, 2800.0) - r * Vector3::new(617.0, 0.0, 0.0);
        let grid = Grid::from(&GridSpec {
            x_min_mm: 205.0,
            x_max_mm: 1029.0,
            z_min_mm: -203.0,
            z_max_mm: 203.0,
            pitch_mm: 2.0,
        });
        let w = worst_vs_exact(&cam, &Pose::from_rt(&r, t), &Surface::plane(), grid);
        // f32 storage of ~1000 px positions: ulp/2 = 3e-5 px.
        assert!(w < 1e-4, "worst {w}");
    }

    #[test]
    fn distorted_tunnel_map_on_curved_surface_matches_exact_projection() {
        // Short focal length, strong rational distortion, oblique view, part of the
        // grid off the sensor, and a curved bilinear surface table.
        let cam = CameraModel {
            fx: 700.0,
            fy: 690.0,
            cx: 330.0,
            cy: 250.0,
            dist: [-0.32, 0.12, 0.001, -0.002, -0.02, 0.05, 0.01, 0.002],
            width: 640,
            height: 512,
        };
        let base = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        let r = nalgebra::Rotation3::from_euler_angles(0.35, -0.4, 0.1).into_inner() * base;
        let t = Vector3::new(0.0, 0.0, 600.0) - r * Vector3::new(300.0, 0.0, 0.0);
        let surface = Surface::from_spec(Some(&crate::rig::SurfaceSpec {
            x_mm: vec![0.0, 150.0, 300.0, 450.0, 600.0],
            z_mm: vec![-200.0, 0.0, 200.0],
            y_mm: vec![
                vec![0.0, 12.0, 20.0, 14.0, 2.0],
                vec![0.0, 15.0, 25.0, 17.0, 3.0],
                vec![0.0, 11.0, 19.0, 13.0, 1.0],
            ],
        }));
        let grid = Grid::from(&GridSpec {
            x_min_mm: -50.0,
            x_max_mm: 650.0,
            z_min_mm: -250.0,
            z_max_mm: 250.0,
            pitch_mm: 2.5,
        });
        let w = worst_vs_exact(&cam, &Pose::from_rt(&r, t), &surface, grid);
        assert!(w < 1e-4, "worst {w}");
    }

    /// The path without the rational denominator (k4 = k5 = k6 = 0) gives the same bits
    /// and the same valid count as the general one on the same camera, over rows that
    /// run partly off the sensor and behind the camera.
    #[test]
    fn non_rational_path_is_bit_identical_to_general_path() {
        let cam = CameraModel {
            fx: 900.0,
            fy: 880.0,
            cx: 320.0,
            cy: 250.0,
            dist: [-0.2, 0.05, 0.001, -0.002, 0.01, 0.0, 0.0, 0.0],
            width: 640,
            height: 512,
        };
        let fast = RowProjector::new(&cam);
        assert!(!fast.rational);
        let general = RowProjector {
            rational: true,
            ..RowProjector::new(&cam)
        };
        let bits = |r: &[[f32; 2]]| -> Vec<u64> {
            r.iter()
                .map(|p| (p[0].to_bits() as u64) << 32 | p[1].to_bits() as u64)
                .collect()
        };
        let (mut a, mut b) = (vec![[0.0f32; 2]; 203], vec![[0.0f32; 2]; 203]);
        let mut valid = 0;
        for i in 0..40 {
            let z = -0.25 + 0.0125 * i as f64;
            let pc = |j: usize| {
                let j = j as f64;
                Vector3::new(-0.35 + 0.0035 * j, z, 1.0 - 0.0055 * j)
            };
            let (na, nb) = (fast.row(&mut a, pc), general.row(&mut b, pc));
            assert_eq!(na, nb, "row {i}");
            assert_eq!(bits(&a), bits(&b), "row {i}");
            valid += na;
        }
        assert!(valid > 2000 && valid < 40 * 180, "{valid}");
    }

    #[test]
    fn parallel_build_is_deterministic() {
        let (cam, pose) = fronto_camera();
        let grid = Grid::from(&GridSpec {
            x_min_mm: -120.0,
            x_max_mm: 120.0,
            z_min_mm: -90.0,
            z_max_mm: 90.0,
            pitch_mm: 0.7,
        });
        let mut a = GridMap::for_grid(grid);
        a.build(&cam, &pose, &Surface::plane());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("test");
        let mut b = GridMap::for_grid(grid);
        pool.install(|| b.build(&cam, &pose, &Surface::plane()));
        let bits = |m: &GridMap| -> Vec<u64> {
            m.positions()
                .iter()
                .map(|p| (p[0].to_bits() as u64) << 32 | p[1].to_bits() as u64)
                .collect()
        };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a.valid_count(), b.valid_count());
    }

    /// Max |interpolated − exact| over the cells valid in both, after checking the
    /// masks: every exactly valid cell is valid, and a cell valid only in the
    /// interpolated map lies within `tol` of the sensor edge.
    fn interpolated_vs_exact(cam: &CameraModel, pose: &Pose, grid: Grid, tol: f64) -> f64 {
        let surface = Surface::plane();
        let (mut exact, mut fast) = (GridMap::for_grid(grid), GridMap::for_grid(grid));
        exact.build(cam, pose, &surface);
        fast.build_interpolated(cam, pose, &surface, tol);
        let mut worst = 0.0f64;
        let mut extra = 0;
        for i in 0..grid.height {
            for j in 0..grid.width {
                match (exact.at(j, i), fast.at(j, i)) {
                    (Some(e), Some(f)) => {
                        worst = worst
                            .max((e[0] - f[0]).abs() as f64)
                            .max((e[1] - f[1]).abs() as f64);
                    }
                    (Some(e), None) => panic!("({j}, {i}) valid at {e:?} but dropped"),
                    (None, Some(f)) => {
                        let pm = Vector3::new(grid.x(j), 0.0, grid.z(i));
                        let uv = cam.project(pose, &pm).expect("in front");
                        assert!(cam.contains(uv, -tol), "({j}, {i}): {uv:?} vs {f:?}");
                        extra += 1;
                    }
                    (None, None) => {}
                }
            }
        }
        assert_eq!(fast.valid_count(), exact.valid_count() + extra);
        assert!(
            extra <= grid.width + grid.height,
            "{extra} cells past the edge"
        );
        worst
    }

    /// The flight rig (1024² sensor, f = 2800 px, the real 1649 × 813 grid at 0.5 mm),
    /// posed so the grid runs off two sensor edges, and the tunnel-like camera with
    /// strong rational distortion viewing a plane obliquely (its corners, where the
    /// distortion is strongest, on the sensor): every cell within 0.01 px of exact.
    #[test]
    fn interpolated_map_is_within_tolerance_of_exact() {
        let tol = 0.01;
        let flight = flight_camera();
        let base = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        let grid = Grid::from(&GridSpec {
            x_min_mm: 205.0,
            x_max_mm: 1029.0,
            z_min_mm: -203.0,
            z_max_mm: 203.0,
            pitch_mm: 0.5,
        });
        for (angles, centre) in [((0.02, -0.03, 0.05), 617.0), ((0.05, 0.1, -0.2), 800.0)] {
            let r = nalgebra::Rotation3::from_euler_angles(angles.0, angles.1, angles.2)
                .into_inner()
                * base;
            let t = Vector3::new(0.0, 0.0, 2800.0) - r * Vector3::new(centre, 0.0, 0.0);
            let w = interpolated_vs_exact(&flight, &Pose::from_rt(&r, t), grid, tol);
            assert!(w <= tol, "flight {angles:?}: worst {w}");
        }
        let tunnel = CameraModel {
            fx: 700.0,
            fy: 690.0,
            cx: 330.0,
            cy: 250.0,
            dist: [-0.32, 0.12, 0.001, -0.002, -0.02, 0.05, 0.01, 0.002],
            width: 640,
            height: 512,
        };
        let r = nalgebra::Rotation3::from_euler_angles(0.35, -0.4, 0.1).into_inner() * base;
        let t = Vector3::new(0.0, 0.0, 600.0) - r * Vector3::new(300.0, 0.0, 0.0);
        let grid = Grid::from(&GridSpec {
            x_min_mm: -300.0,
            x_max_mm: 900.0,
            z_min_mm: -500.0,
            z_max_mm: 500.0,
            pitch_mm: 1.0,
        });
        let w = interpolated_vs_exact(&tunnel, &Pose::from_rt(&r, t), grid, tol);
        assert!(w <= tol, "tunnel: worst {w}");
    }

    /// Every compiled copy of the exact build gives the same bits (here scalar, SSE2,
    /// AVX2, AVX-512; NEON under the aarch64 qemu run), also through the interpolated
    /// build, and on a curved surface.
    #[test]
    fn every_isa_builds_the_same_map() {
        let (cam, pose) = fronto_camera();
        let grid = Grid::from(&GridSpec {
            x_min_mm: -150.0,
            x_max_mm: 150.0,
            z_min_mm: -90.0,
            z_max_mm: 90.0,
            pitch_mm: 0.7,
        });
        let curved = Surface::from_spec(Some(&crate::rig::SurfaceSpec {
            x_mm: vec![-150.0, 0.0, 150.0],
            z_mm: vec![-90.0, 90.0],
            y_mm: vec![vec![0.0, 12.0, 3.0], vec![1.0, 15.0, 2.0]],
        }));
        let bits = |m: &GridMap| -> Vec<u64> {
            m.positions()
                .iter()
                .map(|p| (p[0].to_bits() as u64) << 32 | p[1].to_bits() as u64)
                .collect()
        };
        for surface in [Surface::plane(), curved] {
            let mut want = GridMap::for_grid(grid);
            want.set_isa(Isa::Scalar).expect("test");
            want.build(&cam, &pose, &surface);
            let mut want_i = GridMap::for_grid(grid);
            want_i.set_isa(Isa::Scalar).expect("test");
            want_i.build_interpolated(&cam, &pose, &surface, 0.01);
            for isa in Isa::available() {
                let mut m = GridMap::for_grid(grid);
                m.set_isa(isa.isa()).expect("test");
                m.build(&cam, &pose, &surface);
                assert_eq!(bits(&m), bits(&want), "{isa:?}");
                assert_eq!(m.valid_count(), want.valid_count());
                m.build_interpolated(&cam, &pose, &surface, 0.01);
                assert_eq!(bits(&m), bits(&want_i), "{isa:?} interpolated");
            }
        }
    }
}
