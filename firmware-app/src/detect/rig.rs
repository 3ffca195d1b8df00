//! The rig `irfront detect` synthesises so that the project's own
//! [`FrontDetector`](irfront_core::front::FrontDetector) and statistics run unchanged on
//! an image that is already on the model.
//!
//! The grid *is* the searched part of the image: grid column j is image column
//! `c0 + j` (`x_min_mm = c0`, pitch 1, so "mm" are image pixels) and grid row i is
//! image row `r0 + i` (`z_max_mm = −r0`, z = −row). The detector's own x/c (affine in x)
//! is not used: detect maps the front's column through `MAP.csv` instead. Camera and
//! fiducials are placeholders that only satisfy [`Rig::validate`]; nothing is projected.

use irfront_core::Rig;
use irfront_core::rig::{
    CameraSpec, DetectionSpec, FiducialSpec, FiducialsSpec, GridSpec, ModelSpec, ProcessingSpec,
};

/// Fewest grid columns or rows the detector accepts (as [`Rig::validate`]).
pub const MIN_CELLS: usize = 8;

/// The searched window of the image: columns `c0..=c1`, rows `r0..r1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First searched column.
    pub c0: usize,
    /// Last searched column (inclusive).
    pub c1: usize,
    /// First searched row.
    pub r0: usize,
    /// One past the last searched row.
    pub r1: usize,
}

impl Window {
    /// Columns searched.
    pub fn width(&self) -> usize {
        self.c1 + 1 - self.c0
    }

    /// Rows searched.
    pub fn height(&self) -> usize {
        self.r1 - self.r0
    }
}

fn square(x: f64, z: f64) -> FiducialSpec {
    FiducialSpec {
        corners_mm: vec![
            [x, 0.0, z],
            [x + 1.0, 0.0, z],
            [x + 1.0, 0.0, z + 1.0],
            [x, 0.0, z + 1.0],
        ],
    }
}

/// The rig whose grid is `win` of an image `image_w × image_h`, detecting along
/// `angles_deg`.
pub fn window_rig(win: Window, image_w: usize, image_h: usize, angles_deg: &[f64]) -> Rig {
    let (w, h) = (image_w.max(MIN_CELLS), image_h.max(MIN_CELLS));
    Rig {
        camera: CameraSpec {
            width: w,
            height: h,
            fx: 1000.0,
            fy: 1000.0,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
            dist: [0.0; 8],
        },
        model: ModelSpec {
            chord_mm: win.width() as f64,
            le_x0_mm: win.c0 as f64,
            le_dxdz: 0.0,
            surface: None,
        },
        fiducial: vec![square(0.0, 0.0), square(10.0, 0.0), square(5.0, 10.0)],
        fiducials: FiducialsSpec::default(),
        grid: GridSpec {
            x_min_mm: win.c0 as f64,
            x_max_mm: win.c1 as f64,
            z_min_mm: -((win.r1 - 1) as f64),
            z_max_mm: -(win.r0 as f64),
            pitch_mm: 1.0,
        },
        detection: DetectionSpec {
            angles_deg: angles_deg.to_vec(),
        },
        processing: ProcessingSpec::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_core::grid::Grid;

    #[test]
    fn grid_cells_are_the_window_pixels() {
        let win = Window {
            c0: 123,
            c1: 360,
            r0: 100,
            r1: 560,
        };
        let rig = window_rig(win, 480, 640, &[10.0, -10.0]);
        rig.validate().unwrap();
        let g = Grid::from(&rig.grid);
        assert_eq!((g.width, g.height), (238, 460));
        assert_eq!(g.x(0), 123.0);
        assert_eq!(g.x(237), 360.0);
        assert_eq!(-g.z(0), 100.0);
        assert_eq!(-g.z(459), 559.0);
    }
}
