//! Reading frames (16-bit PGM or TIFF, told apart by their magic bytes, not by the file
//! name) into caller-owned images.
//!
//! [`FrameReader`] is the fixed-memory path the replay loop uses: it owns one byte
//! buffer sized at construction and reuses it, so reading a PGM frame allocates nothing
//! (a counting-allocator test checks it). The free functions [`read_frame`] and
//! [`read_frame_into`] are conveniences for tools and tests.

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use irfront_core::Image;

use crate::bundle::Bundle;
use crate::error::{BundleError, io_err};
use crate::pgm::{decode_pgm16_into, parse_pgm_header};
use crate::tiff::{decode_tiff16_into, is_tiff, tiff16_dimensions};

/// Room for the PGM header (and comments) beyond the samples, bytes.
const HEADER_SLACK: usize = 64 * 1024;
/// Frame files larger than this are refused rather than read (1 GiB).
const MAX_FILE_BYTES: u64 = 1 << 30;
/// Capacity reserved for the joined bundle path, bytes.
const PATH_CAPACITY: usize = 4096;

/// Reads frames into caller-owned images with one reusable file buffer.
#[derive(Debug)]
pub struct FrameReader {
    bytes: Vec<u8>,
    tiff_scratch: Vec<u8>,
    path: PathBuf,
}

impl FrameReader {
    /// A reader for frames of `width × height`; reserves the file buffer once. (A TIFF
    /// frame grows a second, decoded-bytes buffer on first use.)
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            bytes: Vec::with_capacity(width * height * 2 + HEADER_SLACK),
            tiff_scratch: Vec::new(),
            path: PathBuf::with_capacity(PATH_CAPACITY),
        }
    }

    /// A reader sized for `bundle`'s camera.
    pub fn for_bundle(bundle: &Bundle) -> Self {
        Self::new(bundle.rig.camera.width, bundle.rig.camera.height)
    }

    /// Bytes of scratch this reader holds.
    pub fn scratch_bytes(&self) -> usize {
        self.bytes.capacity() + self.tiff_scratch.capacity() + self.path.capacity()
    }

    /// Reads the frame at `path` into `dst`, whose size must be the frame's. Errors name
    /// `path` as given. Allocates nothing for a PGM whose file fits the reserved buffer.
    pub fn read_into(&mut self, path: &Path, dst: &mut Image<u16>) -> Result<(), BundleError> {
        load(path, path, &mut self.bytes)?;
        decode(&self.bytes, path, dst, &mut self.tiff_scratch)
    }

    /// Reads frame `i` of `bundle` (row `i` of `frames.csv`) into `dst`; errors name the
    /// file relative to the bundle, e.g. `frames/f0003.pgm: truncated: ...`.
    ///
    /// # Panics
    /// If `i` is not a row of `frames.csv`.
    pub fn read_frame(
        &mut self,
        bundle: &Bundle,
        i: usize,
        dst: &mut Image<u16>,
    ) -> Result<(), BundleError> {
        self.read_relative(&bundle.root, &bundle.frames[i].file, dst)
    }

    /// Reads plate frame `i` of `bundle` (row `i` of `calibration/plates.csv`) into
    /// `dst`; errors name the file relative to the bundle.
    ///
    /// # Panics
    /// If `i` is not a row of `plates.csv`.
    pub fn read_plate(
        &mut self,
        bundle: &Bundle,
        i: usize,
        dst: &mut Image<u16>,
    ) -> Result<(), BundleError> {
        self.read_relative(&bundle.root, &bundle.plates[i].file, dst)
    }

    fn read_relative(
        &mut self,
        root: &Path,
        file: &str,
        dst: &mut Image<u16>,
    ) -> Result<(), BundleError> {
        // Join into the reserved path buffer: no allocation for ordinary path lengths.
        self.path.as_mut_os_string().clear();
        self.path.push(root);
        self.path.push(file);
        let shown = Path::new(file);
        load(&self.path, shown, &mut self.bytes)?;
        decode(&self.bytes, shown, dst, &mut self.tiff_scratch)
    }
}

/// Reads the whole file `fs_path` into `buf` (reusing its capacity); errors name `shown`.
fn load(fs_path: &Path, shown: &Path, buf: &mut Vec<u8>) -> Result<(), BundleError> {
    let mut f = File::open(fs_path).map_err(|e| io_err(shown, e))?;
    let len = f.metadata().map_err(|e| io_err(shown, e))?.len();
    if len > MAX_FILE_BYTES {
        return Err(BundleError::UnsupportedImage {
            path: shown.to_path_buf(),
            reason: format!("file of {len} bytes is too large for a frame"),
        });
    }
    buf.clear();
    // `len` <= 1 GiB fits usize on every target irfront runs on.
    buf.resize(len as usize, 0);
    f.read_exact(buf).map_err(|e| io_err(shown, e))
}

/// Decodes PGM or TIFF bytes (by magic) into `dst`.
fn decode(
    bytes: &[u8],
    shown: &Path,
    dst: &mut Image<u16>,
    tiff_scratch: &mut Vec<u8>,
) -> Result<(), BundleError> {
    if is_tiff(bytes) {
        decode_tiff16_into(bytes, shown, dst, tiff_scratch)
    } else {
        decode_pgm16_into(bytes, shown, dst)
    }
}

/// Reads a 16-bit frame (PGM P5 maxval 65535, or 16-bit TIFF) into a new image.
pub fn read_frame(path: &Path) -> Result<Image<u16>, BundleError> {
    let mut bytes = Vec::new();
    load(path, path, &mut bytes)?;
    let (w, h) = if is_tiff(&bytes) {
        tiff16_dimensions(&bytes, path)?
    } else {
        let h = parse_pgm_header(&bytes, path)?;
        (h.width, h.height)
    };
    let mut img = Image::new(w, h, 0u16);
    decode(&bytes, path, &mut img, &mut Vec::new())?;
    Ok(img)
}

/// Reads a 16-bit frame into an existing image of the expected size (no allocation for
/// the pixels: the fixed-memory path). This convenience allocates a file buffer per
/// call; a frame loop should hold a [`FrameReader`] instead.
pub fn read_frame_into(path: &Path, dst: &mut Image<u16>) -> Result<(), BundleError> {
    let mut r = FrameReader {
        bytes: Vec::new(),
        tiff_scratch: Vec::new(),
        path: PathBuf::new(),
    };
    r.read_into(path, dst)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pgm::write_pgm16;
    use crate::test_dir::TestDir;
    use crate::tiff::write_tiff16;

    fn ramp(w: usize, h: usize) -> Image<u16> {
        let data = (0..w * h).map(|i| (i * 31 % 65536) as u16).collect();
        Image::from_vec(w, h, data).unwrap()
    }

    #[test]
    fn pgm_and_tiff_round_trip_detected_by_magic() {
        let dir = TestDir::new("frame_reader");
        let img = ramp(40, 30);
        // Misleading extensions on purpose: the magic bytes decide.
        let pgm = dir.path().join("a.tif");
        let tif = dir.path().join("b.pgm");
        write_pgm16(&pgm, &img).unwrap();
        write_tiff16(&tif, &img).unwrap();
        assert_eq!(read_frame(&pgm).unwrap(), img);
        assert_eq!(read_frame(&tif).unwrap(), img);
        let mut dst = Image::new(40, 30, 0u16);
        read_frame_into(&tif, &mut dst).unwrap();
        assert_eq!(dst, img);
        let mut r = FrameReader::new(40, 30);
        dst.fill(0);
        r.read_into(&pgm, &mut dst).unwrap();
        assert_eq!(dst, img);
        r.read_into(&tif, &mut dst).unwrap();
        assert_eq!(dst, img);
    }

    #[test]
    fn scratch_is_stable_after_first_frame() {
        let dir = TestDir::new("frame_reader_scratch");
        let img = ramp(64, 48);
        let p = dir.path().join("f.pgm");
        write_pgm16(&p, &img).unwrap();
        let mut r = FrameReader::new(64, 48);
        let mut dst = Image::new(64, 48, 0u16);
        r.read_into(&p, &mut dst).unwrap();
        let s = r.scratch_bytes();
        for _ in 0..5 {
            r.read_into(&p, &mut dst).unwrap();
        }
        assert_eq!(r.scratch_bytes(), s);
    }

    #[test]
    fn missing_file_names_it() {
        let mut dst = Image::new(4, 4, 0u16);
        let e = read_frame_into(Path::new("/nonexistent/irfront/x.pgm"), &mut dst)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/nonexistent/irfront/x.pgm: "), "{e}");
        assert!(!e.contains('\n'));
    }
}
