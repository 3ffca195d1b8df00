//! 16-bit grayscale TIFF, the bundle's second frame format (FORMAT.md §2: "16-bit TIFF
//! is also accepted"), through the `tiff` crate.
//!
//! Only single-sample unsigned 16-bit images are read (first image of a multi-page
//! file); anything else is refused with the kind it is. Unlike the PGM path, the `tiff`
//! decoder allocates small bookkeeping structures (IFD tables) per file; the pixel
//! buffer is the caller's.

use std::io::Cursor;
use std::path::Path;

use irfront_core::Image;
use tiff::ColorType;
use tiff::decoder::Decoder;
use tiff::encoder::{TiffEncoder, colortype};
use tiff::tags::Tag;

use crate::error::{BundleError, io_err, one_line};

/// Whether `bytes` start with a TIFF or BigTIFF signature (`II*\0`, `MM\0*`, `II+\0`,
/// `MM\0+`).
pub fn is_tiff(bytes: &[u8]) -> bool {
    matches!(
        bytes,
        [b'I', b'I', 42 | 43, 0, ..] | [b'M', b'M', 0, 42 | 43, ..]
    )
}

/// A `tiff` decoder over an in-memory file.
type SliceDecoder<'a> = Decoder<Cursor<&'a [u8]>>;

fn tiff_err(path: &Path, e: tiff::TiffError) -> BundleError {
    BundleError::Tiff {
        path: path.to_path_buf(),
        reason: one_line(&e.to_string()),
    }
}

/// Decoder limits for a file of `len` bytes: no value list or intermediate buffer can
/// be larger than the file, and the decoded image at most [`crate::MAX_PIXELS`] 16-bit
/// samples (it is checked against the rig's frame before decoding).
fn limits(len: usize) -> tiff::decoder::Limits {
    let mut l = tiff::decoder::Limits::default();
    l.ifd_value_size = len;
    l.intermediate_buffer_size = len;
    l.decoding_buffer_size = crate::MAX_PIXELS * 2;
    l
}

/// Opens a decoder on `bytes` and checks that the first image is 16-bit unsigned
/// grayscale; returns it with its `(width, height)`.
fn open<'a>(bytes: &'a [u8], path: &Path) -> Result<(SliceDecoder<'a>, usize, usize), BundleError> {
    // Before the decoder reads the directory with its own (256 MiB) limits.
    crate::tiff_guard::check_first_ifd(bytes, path)?;
    let len = bytes.len();
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(|e| tiff_err(path, e))?
        .with_limits(limits(len));
    let ct = dec.colortype().map_err(|e| tiff_err(path, e))?;
    if ct != ColorType::Gray(16) {
        let kind = match ct {
            ColorType::Gray(b) => format!("{b}-bit grayscale"),
            other => format!("{other:?}"),
        };
        return Err(BundleError::UnsupportedImage {
            path: path.to_path_buf(),
            reason: format!("{kind} TIFF; irfront needs 16-bit grayscale samples"),
        });
    }
    let sf: Option<u16> = dec
        .find_tag_unsigned(Tag::SampleFormat)
        .map_err(|e| tiff_err(path, e))?;
    if let Some(f) = sf.filter(|&f| f != 1) {
        return Err(BundleError::UnsupportedImage {
            path: path.to_path_buf(),
            reason: format!(
                "TIFF sample format {f} (signed or floating point); irfront needs unsigned 16-bit samples"
            ),
        });
    }
    let (w, h) = dec.dimensions().map_err(|e| tiff_err(path, e))?;
    Ok((dec, w as usize, h as usize))
}

/// `(width, height)` of a 16-bit grayscale TIFF held in `bytes`.
pub fn tiff16_dimensions(bytes: &[u8], path: &Path) -> Result<(usize, usize), BundleError> {
    open(bytes, path).map(|(_, w, h)| (w, h))
}

/// Decodes a 16-bit grayscale TIFF held in `bytes` into `dst` (which must have the
/// image's size), using `scratch` (grown once, then reused) for the decoded bytes.
pub fn decode_tiff16_into(
    bytes: &[u8],
    path: &Path,
    dst: &mut Image<u16>,
    scratch: &mut Vec<u8>,
) -> Result<(), BundleError> {
    let (mut dec, w, h) = open(bytes, path)?;
    if (w, h) != dst.size() {
        return Err(BundleError::SizeMismatch {
            path: path.to_path_buf(),
            width: w,
            height: h,
            expected_width: dst.width(),
            expected_height: dst.height(),
        });
    }
    scratch.clear();
    scratch.resize(w * h * 2, 0);
    dec.read_image_bytes(scratch)
        .map_err(|e| tiff_err(path, e))?;
    // The decoder hands samples back in native byte order.
    for (d, s) in dst.as_mut_slice().iter_mut().zip(scratch.chunks_exact(2)) {
        *d = u16::from_ne_bytes([s[0], s[1]]);
    }
    Ok(())
}

/// Encodes `img` as an uncompressed 16-bit grayscale TIFF into `out` (cleared first).
pub fn encode_tiff16(img: &Image<u16>, out: &mut Vec<u8>, path: &Path) -> Result<(), BundleError> {
    out.clear();
    let mut cur = Cursor::new(std::mem::take(out));
    let w = u32::try_from(img.width()).map_err(|_| BundleError::Unwritable {
        path: path.to_path_buf(),
        reason: "image too wide for TIFF".into(),
    })?;
    let h = u32::try_from(img.height()).map_err(|_| BundleError::Unwritable {
        path: path.to_path_buf(),
        reason: "image too tall for TIFF".into(),
    })?;
    TiffEncoder::new(&mut cur)
        .and_then(|mut enc| enc.write_image::<colortype::Gray16>(w, h, img.as_slice()))
        .map_err(|e| tiff_err(path, e))?;
    *out = cur.into_inner();
    Ok(())
}

/// Writes an uncompressed 16-bit grayscale TIFF.
pub fn write_tiff16(path: &Path, img: &Image<u16>) -> Result<(), BundleError> {
    let mut bytes = Vec::new();
    encode_tiff16(img, &mut bytes, path)?;
    std::fs::write(path, &bytes).map_err(|e| io_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_image::ramp;
    use irfront_testkit::fixtures::p;

    #[test]
    fn round_trip_bytes() {
        let img = ramp(33, 17);
        let mut bytes = Vec::new();
        encode_tiff16(&img, &mut bytes, p("frames/x.tif")).unwrap();
        assert!(is_tiff(&bytes));
        assert_eq!(
            tiff16_dimensions(&bytes, p("frames/x.tif")).unwrap(),
            (33, 17)
        );
        let mut back = Image::new(33, 17, 0u16);
        let mut scratch = Vec::new();
        decode_tiff16_into(&bytes, p("frames/x.tif"), &mut back, &mut scratch).unwrap();
        assert_eq!(back, img);
    }

    #[test]
    fn eight_bit_and_wrong_size_are_refused() {
        let mut cur = Cursor::new(Vec::new());
        TiffEncoder::new(&mut cur)
            .unwrap()
            .write_image::<colortype::Gray8>(4, 4, &[0u8; 16])
            .unwrap();
        let bytes = cur.into_inner();
        let mut dst = Image::new(4, 4, 0u16);
        let e = decode_tiff16_into(&bytes, p("frames/x.tif"), &mut dst, &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "frames/x.tif: 8-bit grayscale TIFF; irfront needs 16-bit grayscale samples"
        );

        let mut bytes = Vec::new();
        encode_tiff16(&ramp(8, 4), &mut bytes, p("frames/x.tif")).unwrap();
        let e = decode_tiff16_into(&bytes, p("frames/x.tif"), &mut dst, &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "frames/x.tif: size 8x4 does not match the rig's camera 4x4"
        );
    }

    #[test]
    fn corrupt_tiff_is_one_line() {
        let mut bytes = Vec::new();
        encode_tiff16(&ramp(8, 8), &mut bytes, p("frames/x.tif")).unwrap();
        bytes.truncate(20);
        let mut dst = Image::new(8, 8, 0u16);
        let e = decode_tiff16_into(&bytes, p("frames/x.tif"), &mut dst, &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("frames/x.tif: TIFF: "), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn magic() {
        assert!(is_tiff(b"II*\0...."));
        assert!(is_tiff(b"MM\0*...."));
        assert!(!is_tiff(b"P5\n1 1"));
        assert!(!is_tiff(b"II"));
    }
}
