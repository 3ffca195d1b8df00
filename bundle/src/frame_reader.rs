//! Reading frames (16-bit PGM or TIFF, told apart by their magic bytes, not by the file
//! name) into caller-owned images.
//!
//! The PGM path streams the file through a fixed 32 KiB stack buffer straight into the
//! destination image: no heap allocation, and cache-friendly (it measured faster than
//! reading the whole file into a reused 2 MB buffer first: `docs/bench.md`, § Figures
//! moved from source comments).
//!
//! [`FrameReader`] is what the replay loop holds: it adds a reusable joined-path buffer
//! (so errors and opens can use the bundle-relative name without allocating) and
//! reusable TIFF buffers. [`read_frame_into`] is the same PGM path with no state at all;
//! [`read_frame`] allocates a new image (start-up, tools, tests).

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use irfront_core::Image;

use crate::bundle::Bundle;
use crate::error::{BundleError, io_err};
use crate::pgm::{decode_pgm16_into, parse_pgm_header};
use crate::pgm_stream::{read_head, stream_pgm16_into};
use crate::tiff::{decode_tiff16_into, is_tiff, tiff16_dimensions};

/// Frame files larger than this are refused rather than read whole (1 GiB).
const MAX_FILE_BYTES: u64 = 1 << 30;
/// The largest image [`read_frame`] allocates: 16384 × 16384, the largest sensor
/// `Rig::validate` accepts.
pub const MAX_PIXELS: usize = 1 << 28;
/// Capacity reserved for the joined bundle path, bytes.
const PATH_CAPACITY: usize = 4096;

/// Reads frames into caller-owned images, reusing its buffers.
#[derive(Debug)]
pub struct FrameReader {
    /// Whole-file bytes, for TIFF frames only (grown on the first TIFF, then reused).
    bytes: Vec<u8>,
    /// Decoded TIFF sample bytes (likewise).
    tiff_scratch: Vec<u8>,
    /// The joined bundle path.
    path: PathBuf,
}

impl Default for FrameReader {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameReader {
    /// A reader; reserves its path buffer once. PGM frames need no other heap memory;
    /// TIFF buffers are grown on the first TIFF frame and reused after.
    pub fn new() -> Self {
        Self {
            bytes: Vec::new(),
            tiff_scratch: Vec::new(),
            path: PathBuf::with_capacity(PATH_CAPACITY),
        }
    }

    /// Bytes of heap scratch this reader holds.
    pub fn scratch_bytes(&self) -> usize {
        self.bytes.capacity() + self.tiff_scratch.capacity() + self.path.capacity()
    }

    /// Reads the frame at `path` into `dst`, whose size must be the frame's. Errors name
    /// `path` as given.
    pub fn read_into(&mut self, path: &Path, dst: &mut Image<u16>) -> Result<(), BundleError> {
        read_file(path, path, dst, &mut self.bytes, &mut self.tiff_scratch)
    }

    /// Reads the frame at `fs_path` into `dst`, naming it `shown` in errors (e.g. its
    /// path relative to the bundle).
    pub fn read_named(
        &mut self,
        fs_path: &Path,
        shown: &Path,
        dst: &mut Image<u16>,
    ) -> Result<(), BundleError> {
        read_file(fs_path, shown, dst, &mut self.bytes, &mut self.tiff_scratch)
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
        read_file(
            &self.path,
            Path::new(file),
            dst,
            &mut self.bytes,
            &mut self.tiff_scratch,
        )
    }
}

/// Reads `fs_path` (named `shown` in errors) into `dst`: PGM streamed, TIFF through the
/// two reusable buffers.
fn read_file(
    fs_path: &Path,
    shown: &Path,
    dst: &mut Image<u16>,
    bytes: &mut Vec<u8>,
    tiff_scratch: &mut Vec<u8>,
) -> Result<(), BundleError> {
    let mut f = File::open(fs_path).map_err(|e| io_err(shown, e))?;
    let mut head = read_head(&mut f, shown)?;
    if is_tiff(&head.buf[..head.len]) {
        bytes.clear();
        bytes.extend_from_slice(&head.buf[..head.len]);
        (&mut f)
            .take(MAX_FILE_BYTES)
            .read_to_end(bytes)
            .map_err(|e| io_err(shown, e))?;
        decode_tiff16_into(bytes, shown, dst, tiff_scratch)
    } else {
        stream_pgm16_into(&mut head, &mut f, shown, dst)
    }
}

/// Reads the whole file `path` into `buf` (at most 1 GiB).
pub(crate) fn load(path: &Path, buf: &mut Vec<u8>) -> Result<(), BundleError> {
    let f = File::open(path).map_err(|e| io_err(path, e))?;
    buf.clear();
    f.take(MAX_FILE_BYTES)
        .read_to_end(buf)
        .map_err(|e| io_err(path, e))?;
    Ok(())
}

/// Reads a 16-bit frame (PGM P5 maxval 65535, or 16-bit TIFF) into a new image.
///
/// The image is allocated only after the header has been checked against the file (a
/// PGM must hold all its samples; a TIFF at most [`MAX_PIXELS`]), so a corrupt header
/// cannot ask for an absurd allocation.
pub fn read_frame(path: &Path) -> Result<Image<u16>, BundleError> {
    let mut bytes = Vec::new();
    load(path, &mut bytes)?;
    let (w, h) = if is_tiff(&bytes) {
        let (w, h) = tiff16_dimensions(&bytes, path)?;
        if w.saturating_mul(h) > MAX_PIXELS {
            return Err(BundleError::UnsupportedImage {
                path: path.to_path_buf(),
                reason: format!("{w}x{h} pixels is larger than any supported sensor"),
            });
        }
        (w, h)
    } else {
        let hd = parse_pgm_header(&bytes, path)?;
        let found = bytes.len().saturating_sub(hd.data_offset);
        if found < hd.sample_bytes() {
            return Err(BundleError::Truncated {
                path: path.to_path_buf(),
                expected: hd.sample_bytes(),
                found,
            });
        }
        (hd.width, hd.height)
    };
    let mut img = Image::new(w, h, 0u16);
    if is_tiff(&bytes) {
        decode_tiff16_into(&bytes, path, &mut img, &mut Vec::new())?;
    } else {
        decode_pgm16_into(&bytes, path, &mut img)?;
    }
    Ok(img)
}

/// Reads a 16-bit frame of the rig's `size` `(width, height)` into a new image. The
/// header is checked against `size` before anything is allocated for the pixels, so a
/// corrupt or hostile header costs at most the rig's frame.
pub fn read_frame_sized(path: &Path, size: (usize, usize)) -> Result<Image<u16>, BundleError> {
    let mut f = File::open(path).map_err(|e| io_err(path, e))?;
    let head = read_head(&mut f, path)?;
    let (w, h) = if is_tiff(&head.buf[..head.len]) {
        // The TIFF directory may sit anywhere in the file: the file is read (bounded
        // by MAX_FILE_BYTES), the image is not allocated yet.
        let mut bytes = Vec::new();
        load(path, &mut bytes)?;
        tiff16_dimensions(&bytes, path)?
    } else {
        let hd = parse_pgm_header(&head.buf[..head.len], path)?;
        (hd.width, hd.height)
    };
    if (w, h) != size {
        return Err(BundleError::SizeMismatch {
            path: path.to_path_buf(),
            width: w,
            height: h,
            expected_width: size.0,
            expected_height: size.1,
        });
    }
    let mut img = Image::new(w, h, 0u16);
    read_frame_into(path, &mut img)?;
    Ok(img)
}

/// Reads a 16-bit frame into an existing image of the expected size (no allocation for
/// the pixels: the fixed-memory path).
///
/// A PGM is streamed through a fixed stack buffer, so this allocates nothing at all and
/// keeps no state: it can sit in a frame loop as it is. A TIFF is read whole (the
/// `tiff` decoder allocates). Errors name `path` as given; to get names relative to the
/// bundle, use [`FrameReader::read_frame`].
pub fn read_frame_into(path: &Path, dst: &mut Image<u16>) -> Result<(), BundleError> {
    read_file(path, path, dst, &mut Vec::new(), &mut Vec::new())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pgm::write_pgm16;
    use crate::test_dir::TestDir;
    use crate::test_image::ramp;
    use crate::tiff::write_tiff16;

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
        let mut r = FrameReader::new();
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
        let t = dir.path().join("f.tif");
        crate::tiff::write_tiff16(&t, &img).unwrap();
        let mut r = FrameReader::new();
        let mut dst = Image::new(64, 48, 0u16);
        r.read_into(&p, &mut dst).unwrap();
        let s = r.scratch_bytes();
        for _ in 0..5 {
            r.read_into(&p, &mut dst).unwrap();
        }
        assert_eq!(
            r.scratch_bytes(),
            s,
            "PGM frames need no scratch beyond the path"
        );
        r.read_into(&t, &mut dst).unwrap();
        let s = r.scratch_bytes();
        for _ in 0..5 {
            r.read_into(&t, &mut dst).unwrap();
            r.read_into(&p, &mut dst).unwrap();
        }
        assert_eq!(r.scratch_bytes(), s, "TIFF buffers are grown once");
        assert_eq!(dst, img);
    }

    #[test]
    fn absurd_headers_do_not_allocate() {
        let dir = TestDir::new("frame_reader_absurd");
        let p = dir.path().join("big.pgm");
        std::fs::write(&p, b"P5\n1048576 1048576\n65535\n\0\0\0\0").unwrap();
        let e = read_frame(&p).unwrap_err().to_string();
        assert!(
            e.contains("truncated: expected 2199023255552 bytes of samples, found 4"),
            "{e}"
        );
    }

    #[test]
    fn sized_read_checks_the_header_against_the_rig_first() {
        let dir = TestDir::new("frame_reader_sized");
        let img = ramp(40, 30);
        let pgm = dir.path().join("a.pgm");
        let tif = dir.path().join("b.tif");
        write_pgm16(&pgm, &img).unwrap();
        write_tiff16(&tif, &img).unwrap();
        assert_eq!(read_frame_sized(&pgm, (40, 30)).unwrap(), img);
        assert_eq!(read_frame_sized(&tif, (40, 30)).unwrap(), img);
        for p in [&pgm, &tif] {
            let e = read_frame_sized(p, (64, 48)).unwrap_err().to_string();
            assert!(e.contains("40x30") || e.contains("40"), "{e}");
        }
        // A header asking for 2^32 pixels is refused by size, not by allocation.
        let big = dir.path().join("big.pgm");
        std::fs::write(&big, b"P5\n65536 65536\n65535\n\0\0").unwrap();
        let e = read_frame_sized(&big, (64, 48)).unwrap_err().to_string();
        assert!(e.contains("65536"), "{e}");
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

/// Timing of the fixed-memory path on a full-size frame; run on demand:
/// `cargo test -p irfront-bundle --release measure_ -- --ignored --nocapture`.
#[cfg(test)]
mod measure {
    use super::*;
    use crate::test_dir::TestDir;

    #[test]
    #[ignore = "timing, run on demand"]
    fn measure_frame_read_1024() {
        let dir = TestDir::new("measure");
        let img =
            Image::from_vec(1024, 1024, (0..1024 * 1024).map(|i| i as u16).collect()).unwrap();
        let pgm = dir.path().join("f.pgm");
        let tif = dir.path().join("f.tif");
        crate::pgm::write_pgm16(&pgm, &img).unwrap();
        crate::tiff::write_tiff16(&tif, &img).unwrap();
        let mut r = FrameReader::new();
        let mut dst = Image::new(1024, 1024, 0u16);
        for (name, p) in [("pgm", &pgm), ("tiff", &tif)] {
            r.read_into(p, &mut dst).unwrap();
            let n = 200;
            let t = std::time::Instant::now();
            for _ in 0..n {
                r.read_into(p, &mut dst).unwrap();
            }
            let ms = t.elapsed().as_secs_f64() * 1e3 / n as f64;
            println!("{name}: FrameReader {ms:.3} ms per 1024x1024 frame (page cache warm)");
            assert_eq!(dst, img);
            let t = std::time::Instant::now();
            for _ in 0..n {
                read_frame_into(p, &mut dst).unwrap();
            }
            let ms = t.elapsed().as_secs_f64() * 1e3 / n as f64;
            println!("{name}: read_frame_into {ms:.3} ms per 1024x1024 frame (page cache warm)");
            assert_eq!(dst, img);
        }
    }
}
