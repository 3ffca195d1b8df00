//! Writing a flight-data bundle directory (FORMAT.md §2) frame by frame.

use std::path::{Path, PathBuf};

use irfront_core::{Image, Rig};

use crate::bundle::{FRAMES_FILE, PLATES_FILE, RIG_FILE};
use crate::error::{BundleError, io_err};
use crate::frames_csv::{FrameRow, write_frames_csv};
use crate::pgm::write_pgm16;
use crate::plates_csv::{PlateRow, write_plates_csv};
use crate::rig_toml::write_rig;

/// Writes a bundle directory: `rig.toml` at creation, then frames and plates one by one
/// (`frames/<name>`, `calibration/<name>` as 16-bit PGM), and the two CSVs at
/// [`finish`](Self::finish).
#[derive(Debug)]
pub struct BundleWriter {
    root: PathBuf,
    width: usize,
    height: usize,
    frames: Vec<FrameRow>,
    plates: Vec<PlateRow>,
}

impl BundleWriter {
    /// Creates `root` (and `frames/`, `calibration/`) and writes the validated `rig.toml`.
    pub fn create(root: &Path, rig: &Rig) -> Result<Self, BundleError> {
        for d in [
            root.to_path_buf(),
            root.join("frames"),
            root.join("calibration"),
        ] {
            std::fs::create_dir_all(&d).map_err(|e| io_err(&d, e))?;
        }
        write_rig(&root.join(RIG_FILE), rig)?;
        Ok(Self {
            root: root.to_path_buf(),
            width: rig.camera.width,
            height: rig.camera.height,
            frames: Vec::new(),
            plates: Vec::new(),
        })
    }

    /// The bundle directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    fn check_size(&self, file: &str, img: &Image<u16>) -> Result<(), BundleError> {
        if img.size() != (self.width, self.height) {
            return Err(BundleError::SizeMismatch {
                path: file.into(),
                width: img.width(),
                height: img.height(),
                expected_width: self.width,
                expected_height: self.height,
            });
        }
        Ok(())
    }

    /// Writes `frames/<name>` and appends its row to `frames.csv`. Rows must come in
    /// acquisition order.
    pub fn add_frame(
        &mut self,
        name: &str,
        img: &Image<u16>,
        t_s: f64,
        burst: i64,
        freestream_c: f64,
    ) -> Result<(), BundleError> {
        let file = format!("frames/{name}");
        self.check_size(&file, img)?;
        write_pgm16(&self.root.join(&file), img)?;
        self.frames.push(FrameRow {
            file,
            t_s,
            burst,
            freestream_c,
        });
        Ok(())
    }

    /// Writes `calibration/<name>` and appends its row to `plates.csv`.
    pub fn add_plate(
        &mut self,
        name: &str,
        img: &Image<u16>,
        temp_c: f64,
    ) -> Result<(), BundleError> {
        let file = format!("calibration/{name}");
        self.check_size(&file, img)?;
        write_pgm16(&self.root.join(&file), img)?;
        self.plates.push(PlateRow { file, temp_c });
        Ok(())
    }

    /// Writes `frames.csv` and `calibration/plates.csv`; returns the bundle directory.
    pub fn finish(self) -> Result<PathBuf, BundleError> {
        write_frames_csv(&self.root.join(FRAMES_FILE), &self.frames)?;
        write_plates_csv(&self.root.join(PLATES_FILE), &self.plates)?;
        Ok(self.root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bundle::Bundle;
    use crate::bundle::tests::small_rig;
    use crate::test_dir::TestDir;

    #[test]
    fn writer_refuses_wrong_size_and_open_refuses_non_directory() {
        let dir = TestDir::new("bundle_writer_size");
        let rig = small_rig();
        let mut w = BundleWriter::create(dir.path(), &rig).unwrap();
        let e = w
            .add_frame("x.pgm", &Image::new(8, 8, 0u16), 0.0, 0, 0.0)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "frames/x.pgm: size 8x8 does not match the rig's camera 64x48"
        );
        let e = Bundle::open(&dir.path().join("nope"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope: not a bundle directory"), "{e}");
    }
}
