//! # irfront-bundle
//!
//! Reading and writing flight-data bundles exactly as `shared/spec/FORMAT.md` §2 gives
//! them. Every error names the file, the line or field, and the reason.
#![deny(missing_docs)]

use std::path::{Path, PathBuf};

use irfront_core::{Image, Rig};

/// Errors reading or writing a bundle. (Stub: the bundle issue fills this in.)
#[derive(Debug, thiserror::Error)]
pub enum BundleError {
    /// Placeholder.
    #[error("{path}: {reason}")]
    Other {
        /// File.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// One row of `frames.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRow {
    /// Path relative to the bundle.
    pub file: String,
    /// Acquisition time, s.
    pub t_s: f64,
    /// Burst number.
    pub burst: i64,
    /// Freestream probe temperature, °C.
    pub freestream_c: f64,
}

/// One row of `calibration/plates.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateRow {
    /// Path relative to the bundle.
    pub file: String,
    /// Plate temperature, °C.
    pub temp_c: f64,
}

/// Parses and validates `rig.toml` text; `path` is only used in error messages.
pub fn parse_rig(_text: &str, _path: &Path) -> Result<Rig, BundleError> {
    todo!()
}
/// Reads and validates a `rig.toml`.
pub fn read_rig(_path: &Path) -> Result<Rig, BundleError> {
    todo!()
}
/// Writes a `rig.toml` that `read_rig` reads back to the same value.
pub fn write_rig(_path: &Path, _rig: &Rig) -> Result<(), BundleError> {
    todo!()
}
/// Reads `frames.csv`.
pub fn read_frames_csv(_path: &Path) -> Result<Vec<FrameRow>, BundleError> {
    todo!()
}
/// Writes `frames.csv`.
pub fn write_frames_csv(_path: &Path, _rows: &[FrameRow]) -> Result<(), BundleError> {
    todo!()
}
/// Reads `calibration/plates.csv`.
pub fn read_plates_csv(_path: &Path) -> Result<Vec<PlateRow>, BundleError> {
    todo!()
}
/// Writes `calibration/plates.csv`.
pub fn write_plates_csv(_path: &Path, _rows: &[PlateRow]) -> Result<(), BundleError> {
    todo!()
}
/// Reads a 16-bit frame (PGM P5 maxval 65535, or 16-bit TIFF) into a new image.
pub fn read_frame(_path: &Path) -> Result<Image<u16>, BundleError> {
    todo!()
}
/// Reads a 16-bit frame into an existing image of the expected size (no allocation for
/// the pixels: the fixed-memory path).
pub fn read_frame_into(_path: &Path, _dst: &mut Image<u16>) -> Result<(), BundleError> {
    todo!()
}
/// Writes a 16-bit binary PGM (P5, maxval 65535, big-endian).
pub fn write_pgm16(_path: &Path, _img: &Image<u16>) -> Result<(), BundleError> {
    todo!()
}

/// An opened bundle directory.
#[derive(Debug, Clone)]
pub struct Bundle {
    /// The bundle directory.
    pub root: PathBuf,
    /// Its validated rig.
    pub rig: Rig,
    /// `frames.csv`, in acquisition order.
    pub frames: Vec<FrameRow>,
    /// `calibration/plates.csv`.
    pub plates: Vec<PlateRow>,
}

impl Bundle {
    /// Opens and validates a bundle directory (rig, frames.csv, plates.csv; frames are
    /// read later, one by one).
    pub fn open(_root: &Path) -> Result<Self, BundleError> {
        todo!()
    }
    /// Absolute path of frame `i`.
    pub fn frame_path(&self, i: usize) -> PathBuf {
        self.root.join(&self.frames[i].file)
    }
    /// Absolute path of plate `i`.
    pub fn plate_path(&self, i: usize) -> PathBuf {
        self.root.join(&self.plates[i].file)
    }
}
