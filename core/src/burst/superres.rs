//! Super-resolved burst average (paper §7): each frame is Lanczos-remapped from the
//! sensor image onto a finer grid (`Grid::refined(2)` by default) with its own pose,
//! and the remapped frames are averaged. Sub-sensor-pixel registration differences
//! between frames then resolve features finer than a sensor pixel.

use super::average::BurstAverager;
use crate::CoreError;
use crate::camera::CameraModel;
use crate::grid::Grid;
use crate::image::Image;
use crate::resample::{GridMap, Lanczos};
use crate::rig::Rig;
use crate::surface::Surface;
use crate::transform::Pose;

/// The super-resolution accumulator; owns its fine map, frame buffer and sums.
#[derive(Debug, Clone)]
pub struct SuperResolver {
    map: GridMap,
    lanczos: Lanczos,
    frame: Image<f32>,
    avg: BurstAverager,
}

impl SuperResolver {
    /// For the rig's grid refined by `factor` (2 in the paper's sense of a finer grid).
    pub fn new(rig: &Rig, factor: usize) -> Result<Self, CoreError> {
        if !(1..=8).contains(&factor) {
            return Err(CoreError::InvalidParameter {
                name: "superres factor",
                value: factor as f64,
                reason: "must be 1..=8",
            });
        }
        let fine = Grid::from(&rig.grid).refined(factor);
        Ok(Self {
            map: GridMap::for_grid(fine),
            lanczos: Lanczos::new(rig.processing.lanczos_a)?,
            frame: Image::new(fine.width, fine.height, f32::NAN),
            avg: BurstAverager::new(fine.width, fine.height),
        })
    }

    /// The fine grid.
    pub fn grid(&self) -> Grid {
        self.map.grid()
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        self.map.scratch_bytes() + self.frame.bytes() + self.avg.scratch_bytes()
    }

    /// Starts a new burst.
    pub fn reset(&mut self) {
        self.avg.reset();
    }

    /// Remaps one sensor %-variation image with its pose onto the fine grid and adds it.
    pub fn add_frame(
        &mut self,
        sensor: &Image<f32>,
        camera: &CameraModel,
        pose: &Pose,
        surface: &Surface,
    ) -> Result<(), CoreError> {
        self.map.build(camera, pose, surface);
        self.lanczos.remap(sensor, &self.map, &mut self.frame)?;
        self.avg.add(&self.frame)
    }

    /// The super-resolved average (size of [`Self::grid`]).
    pub fn average(&self, dst: &mut Image<f32>) -> Result<(), CoreError> {
        self.avg.average(dst)
    }
}
