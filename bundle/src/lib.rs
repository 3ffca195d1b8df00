//! # irfront-bundle
//!
//! Reading and writing flight-data bundles exactly as `shared/spec/FORMAT.md` §2 gives
//! them. Every error names the file, the line or field, and the reason, on one line.
//!
//! - [`rig_toml`]: `rig.toml` ↔ [`Rig`](irfront_core::Rig), validated.
//! - [`frames_csv`], [`plates_csv`]: the two CSVs.
//! - [`pgm`], [`tiff`]: 16-bit frame codecs on byte slices; [`frame_reader`] reads
//!   files into caller-owned images (magic bytes decide the format).
//! - [`model_image`]: images already on the model (8/16-bit PGM, PNG, TIFF, grey or
//!   colour) as grey levels, for `irfront detect`.
//! - [`bundle`]: [`Bundle::open`]; [`bundle_writer`]: [`BundleWriter`].
//!
//! ```
//! # fn main() -> Result<(), irfront_bundle::BundleError> {
//! use irfront_bundle::{Bundle, FrameReader};
//! use irfront_core::Image;
//! # let root = std::path::Path::new("/nonexistent");
//! # if !root.exists() { return Ok(()); }
//! let bundle = Bundle::open(root)?;
//! let (w, h) = (bundle.rig.camera.width, bundle.rig.camera.height);
//! let mut reader = FrameReader::new();
//! let mut frame = Image::new(w, h, 0u16);
//! for i in 0..bundle.frames.len() {
//!     reader.read_frame(&bundle, i, &mut frame)?; // allocates nothing
//! }
//! # Ok(()) }
//! ```
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod bundle;
pub mod bundle_writer;
mod csv;
pub mod error;
pub mod frame_reader;
pub mod frames_csv;
pub mod model_image;
pub mod pgm;
mod pgm_stream;
pub mod plates_csv;
#[cfg(test)]
mod props;
pub mod rig_toml;
#[cfg(test)]
mod test_dir;
#[cfg(test)]
mod test_image;
pub mod tiff;
pub mod tiff_guard;

pub use bundle::{
    Bundle, BurstSpan, FRAMES_FILE, MIN_FRAMES_PER_PLATE, MIN_PLATE_TEMPERATURES, PLATES_FILE,
    PlateGroup, RIG_FILE,
};
pub use bundle_writer::BundleWriter;
pub use error::BundleError;
pub use frame_reader::{FrameReader, MAX_PIXELS, read_frame, read_frame_into, read_frame_sized};
pub use frames_csv::{FrameRow, parse_frames_csv, read_frames_csv, write_frames_csv};
pub use model_image::{decode_model_image, read_model_image};
pub use pgm::{decode_pgm16_into, encode_pgm16, parse_pgm_header, write_pgm16};
pub use plates_csv::{PlateRow, parse_plates_csv, read_plates_csv, write_plates_csv};
pub use rig_toml::{parse_rig, read_rig, rig_to_toml, write_rig};
pub use tiff::{decode_tiff16_into, encode_tiff16, write_tiff16};
