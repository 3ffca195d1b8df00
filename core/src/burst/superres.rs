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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::front::synth::{FrontShape, Synth};
    use nalgebra::{Matrix3, Vector3};

    /// Two frames with poses 0.3 mm apart, each remapped onto the 2× grid from a sensor
    /// image of a smooth model-space field: the average reproduces the field.
    #[test]
    fn superres_average_of_shifted_frames() {
        let s = Synth {
            pitch: 1.0,
            x_range: (450.0, 550.0),
            z_half: 30.0,
            front: FrontShape::Straight(500.0),
            wedge: None,
            noise: 0.0,
            seed: 0,
        };
        let rig = s.rig(&[90.0]);
        let cam = CameraModel::from(&rig.camera);
        let surface = Surface::plane();
        let f = |x: f64, z: f64| ((x / 9.0).sin() * (z / 13.0).cos()) as f32;
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        let mut sr = SuperResolver::new(&rig, 2).expect("test");
        assert_eq!(sr.grid().pitch, 0.5);
        for dx in [0.0, 0.3] {
            // u = x − 500 + dx + 511.5, v = 511.5 − z (1 mm per pixel).
            let pose = Pose::from_rt(&r, Vector3::new(-500.0 + dx, 0.0, 2800.0));
            let mut sensor = Image::new(1024, 1024, f32::NAN);
            for v in 400..620 {
                for u in 400..620 {
                    let (x, z) = (u as f64 - 11.5 - dx, 511.5 - v as f64);
                    sensor.set(u, v, f(x, z));
                }
            }
            sr.add_frame(&sensor, &cam, &pose, &surface).expect("test");
        }
        let g = sr.grid();
        let mut avg = Image::new(g.width, g.height, 0.0f32);
        sr.average(&mut avg).expect("test");
        let mut worst = 0.0f32;
        for i in 0..g.height {
            for j in 0..g.width {
                worst = worst.max((avg.get(j, i) - f(g.x(j), g.z(i))).abs());
            }
        }
        assert!(worst < 2e-3, "worst {worst}");
    }
}
