//! The interpolated map: exact projections on an adaptive lattice, bilinear in between
//! ([`super::GridMap::build_interpolated`]).
//!
//! The grid is cut into tiles of [`TILE`] × [`TILE`] cells (the last ones smaller).
//! A tile is filled bilinearly from the exact positions of its four corner cells when
//! all four are valid and the bilinear value is within `tol / 2` of the exact
//! projection at five check cells: the centre and the four edge mid-points. Otherwise
//! it is split in four (in two when one side is at most 2 cells) and each part is
//! tried again; parts of at most `EXACT_SIDE` (2) cells a side are computed exactly per
//! cell, as [`super::GridMap::build`] does (same bits).
//!
//! **Why five checks bound the whole tile.** On a plane the map m(s, t) over a tile
//! (s, t ∈ [0, 1]) is smooth; write its Taylor expansion about the tile centre. The
//! bilinear interpolant reproduces the 1, s, t and st terms exactly, so its error is
//! e = a·s(1 − s) + b·t(1 − t) + R₃ (per coordinate), with a, b the second
//! derivatives along the axes times h²/2 and R₃ the cubic remainder. The quadratic
//! part is largest in magnitude either at the centre (|a + b|/4, a and b of one sign)
//! or at an edge mid-point (|a|/4 or |b|/4, opposite signs): exactly the five check
//! cells (to within half a cell when a side has an even number of cells). Accepting a
//! tile at `tol / 2` at those cells leaves the other half of `tol` for R₃, which is
//! O(h³) and, at the rig's scales (a 16-cell tile spans ~6 sensor pixels of a
//! 2800-px focal length map), orders of magnitude below the quadratic part. The bound
//! is not taken on trust: `tests::interpolated_map_is_within_tolerance_of_exact` checks
//! every cell against the exact map on the flight rig and on a short-focal-length
//! camera with strong rational distortion, the whole sensor (edges included) covered.
//!
//! **Validity.** A tile is interpolated only when its four corners are valid; the
//! bilinear positions then lie in the convex hull of the corners, inside the sensor
//! rectangle, and the plane is in front of the camera there (camera depth is affine
//! on a plane). So interpolation marks valid only cells whose exact position is valid
//! or within `tol` of the sensor edge; tiles touching the edge or the horizon are
//! refined to exact cells.
//!
//! The bilinear fill is two adds per cell and coordinate; the exact work is ~9
//! projections per 256-cell tile where the map is smooth.

use super::map::RowsJob;

/// Cells per side of the coarsest tile.
pub const TILE: usize = 16;

/// Parts with both sides at most this many cells are computed exactly per cell.
const EXACT_SIDE: usize = 2;

/// One band of [`TILE`] grid rows being filled.
pub(super) struct Lattice<'a, 'j> {
    /// The map's projection of one cell or one row segment.
    pub(super) job: &'a RowsJob<'j>,
    /// The band's rows, row-major, full grid width.
    pub(super) rows: &'a mut [[f32; 2]],
    /// Grid row of `rows`' first row.
    pub(super) first_row: usize,
    /// The error bound, sensor pixels.
    pub(super) tol: f64,
}

impl Lattice<'_, '_> {
    /// Fills cells `j0..=j1` × band rows `r0..=r1`; returns the valid count.
    pub(super) fn tile(&mut self, j0: usize, j1: usize, r0: usize, r1: usize) -> usize {
        let (nw, nh) = (j1 - j0 + 1, r1 - r0 + 1);
        if nw <= EXACT_SIDE && nh <= EXACT_SIDE {
            return self.exact(j0, j1, r0, r1);
        }
        if let Some(c) = self.corners_if_smooth(j0, j1, r0, r1) {
            self.bilinear(j0, j1, r0, r1, &c);
            return nw * nh;
        }
        let (jm, rm) = ((j0 + j1) / 2, (r0 + r1) / 2);
        if nw <= EXACT_SIDE {
            self.tile(j0, j1, r0, rm) + self.tile(j0, j1, rm + 1, r1)
        } else if nh <= EXACT_SIDE {
            self.tile(j0, jm, r0, r1) + self.tile(jm + 1, j1, r0, r1)
        } else {
            self.tile(j0, jm, r0, rm)
                + self.tile(jm + 1, j1, r0, rm)
                + self.tile(j0, jm, rm + 1, r1)
                + self.tile(jm + 1, j1, rm + 1, r1)
        }
    }

    /// The exact corner positions `[c00, c10, c01, c11]` (c10 = right, c01 = bottom)
    /// if all four are valid and the five check cells pass at `tol / 2`.
    fn corners_if_smooth(
        &self,
        j0: usize,
        j1: usize,
        r0: usize,
        r1: usize,
    ) -> Option<[[f64; 2]; 4]> {
        let i0 = self.first_row;
        let cell = |j: usize, r: usize| self.job.plane_cell(j, i0 + r);
        let c = [cell(j0, r0)?, cell(j1, r0)?, cell(j0, r1)?, cell(j1, r1)?];
        let (jm, rm) = ((j0 + j1) / 2, (r0 + r1) / 2);
        let half = 0.5 * self.tol;
        for (j, r) in [(jm, rm), (jm, r0), (jm, r1), (j0, rm), (j1, rm)] {
            let e = cell(j, r)?;
            let b = bilerp(&c, frac(j, j0, j1), frac(r, r0, r1));
            if (b[0] - e[0]).abs() > half || (b[1] - e[1]).abs() > half {
                return None;
            }
        }
        Some(c)
    }

    /// Bilinear fill of the part from its corners.
    fn bilinear(&mut self, j0: usize, j1: usize, r0: usize, r1: usize, c: &[[f64; 2]; 4]) {
        let w = self.job_width();
        for r in r0..=r1 {
            let t = frac(r, r0, r1);
            let left = lerp(c[0], c[2], t);
            let right = lerp(c[1], c[3], t);
            let d = [
                (right[0] - left[0]) / (j1 - j0).max(1) as f64,
                (right[1] - left[1]) / (j1 - j0).max(1) as f64,
            ];
            let row = &mut self.rows[r * w + j0..=r * w + j1];
            for (k, o) in row.iter_mut().enumerate() {
                let k = k as f64;
                *o = [(left[0] + d[0] * k) as f32, (left[1] + d[1] * k) as f32];
            }
        }
    }

    /// Exact cells, row segment by row segment.
    fn exact(&mut self, j0: usize, j1: usize, r0: usize, r1: usize) -> usize {
        let w = self.job_width();
        let i0 = self.first_row;
        let mut n = 0;
        for r in r0..=r1 {
            let row = &mut self.rows[r * w + j0..=r * w + j1];
            n += self.job.plane_segment(i0 + r, j0, row);
        }
        n
    }

    fn job_width(&self) -> usize {
        self.job.grid_width()
    }
}

/// Position of `k` in `lo..=hi` as a fraction in [0, 1].
#[inline]
fn frac(k: usize, lo: usize, hi: usize) -> f64 {
    if hi == lo {
        0.0
    } else {
        (k - lo) as f64 / (hi - lo) as f64
    }
}

#[inline]
fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

/// Bilinear value at (s, t) from `[c00, c10, c01, c11]`.
#[inline]
fn bilerp(c: &[[f64; 2]; 4], s: f64, t: f64) -> [f64; 2] {
    lerp(lerp(c[0], c[2], t), lerp(c[1], c[3], t), s)
}
