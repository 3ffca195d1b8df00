//! # irfront-core
//!
//! The pipeline of Crawford, Duncan, West & Saric (Exp. Fluids 2015) for automated
//! infrared-thermography boundary-layer transition measurement, as a set of stages that
//! do no I/O and allocate only when they are built.
//!
//! Every stage follows one shape: `Stage::new(config, size)` sizes its scratch once;
//! `stage.process(input, &mut output)` runs on caller-owned buffers and never allocates.
//!
//! Coordinates, units and the camera model are those of `shared/spec/FORMAT.md` §1.
#![deny(missing_docs)]

pub mod burst;
pub mod camera;
pub mod error;
pub mod faults;
pub mod fiducial;
pub mod front;
pub mod grid;
pub mod image;
pub mod kernels;
pub mod pipeline;
pub mod pose;
pub mod quad;
pub mod radiometry;
pub mod records;
pub mod resample;
pub mod rig;
pub mod stats;
pub mod surface;
pub mod transform;

pub use error::CoreError;
pub use image::Image;
pub use rig::{Rig, ValidRig};
