//! 16-bit binary PGM (Netpbm `P5`), the bundle's frame format (FORMAT.md §2).
//!
//! The header is parsed as Netpbm defines it: the magic `P5`, whitespace (blanks, TABs,
//! CRs, LFs), width, whitespace, height, whitespace, maxval, then exactly one whitespace
//! character before the raster; a `#` up to the next CR or LF is a comment wherever
//! whitespace may stand. Samples are two bytes, big-endian (most significant first),
//! row-major from the top-left pixel.
//!
//! irfront needs 16-bit samples: maxval below 256 (one byte per sample) is refused;
//! maxval 256..=65535 is read as 16-bit counts (values are kept as stored, not rescaled).
//!
//! The codec works on byte slices (no I/O) so it can be tested byte for byte; the file
//! side is in [`crate::frame_reader`] and [`write_pgm16`].

use std::path::Path;

use irfront_core::Image;

use crate::error::{BundleError, io_err};

/// A parsed PGM header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PgmHeader {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Maximum sample value (256..=65535 for the files irfront accepts).
    pub maxval: u32,
    /// Byte offset of the first sample.
    pub data_offset: usize,
}

impl PgmHeader {
    /// Bytes of samples the header promises (`width × height × 2`).
    pub fn sample_bytes(&self) -> usize {
        self.width * self.height * 2
    }

    /// Bytes per sample: 1 when maxval is below 256 (Netpbm), else 2.
    pub fn bytes_per_sample(&self) -> usize {
        if self.maxval < 256 { 1 } else { 2 }
    }
}

fn is_ws(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\n' | 0x0b | 0x0c)
}

fn header_err(path: &Path, reason: impl Into<String>) -> BundleError {
    BundleError::BadPgmHeader {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Skips whitespace and `#` comments.
fn skip_ws(bytes: &[u8], i: &mut usize) {
    while *i < bytes.len() {
        if is_ws(bytes[*i]) {
            *i += 1;
        } else if bytes[*i] == b'#' {
            skip_comment(bytes, i);
        } else {
            break;
        }
    }
}

/// Skips a comment up to (not including) the next CR or LF.
fn skip_comment(bytes: &[u8], i: &mut usize) {
    while *i < bytes.len() && bytes[*i] != b'\n' && bytes[*i] != b'\r' {
        *i += 1;
    }
}

/// Reads an unsigned decimal number of at most `max`.
fn number(
    bytes: &[u8],
    i: &mut usize,
    what: &str,
    max: u64,
    path: &Path,
) -> Result<u64, BundleError> {
    skip_ws(bytes, i);
    let start = *i;
    let mut v: u64 = 0;
    while *i < bytes.len() && bytes[*i].is_ascii_digit() {
        v = v * 10 + u64::from(bytes[*i] - b'0');
        if v > max {
            return Err(header_err(path, format!("{what} is larger than {max}")));
        }
        *i += 1;
    }
    if *i == start {
        return Err(match bytes.get(*i) {
            None => header_err(path, format!("file ends before the {what}")),
            Some(b) => header_err(path, format!("expected the {what}, found byte 0x{b:02x}")),
        });
    }
    if *i == bytes.len() {
        // More digits might follow: the number is not complete.
        return Err(header_err(path, format!("file ends inside the {what}")));
    }
    Ok(v)
}

/// Parses the header of a 16-bit binary PGM. `path` is only used in error messages.
pub fn parse_pgm_header(bytes: &[u8], path: &Path) -> Result<PgmHeader, BundleError> {
    parse_header(bytes, path, false)
}

/// Parses the header of a binary PGM of any depth (maxval 1..=65535: one byte per
/// sample below 256, two from 256), for images that are not sensor frames
/// ([`crate::model_image`]). `path` is only used in error messages.
pub fn parse_pgm_header_any_depth(bytes: &[u8], path: &Path) -> Result<PgmHeader, BundleError> {
    parse_header(bytes, path, true)
}

fn parse_header(bytes: &[u8], path: &Path, any_depth: bool) -> Result<PgmHeader, BundleError> {
    let unsupported = |reason: &str| BundleError::UnsupportedImage {
        path: path.to_path_buf(),
        reason: reason.into(),
    };
    match bytes {
        [] => return Err(unsupported("empty file")),
        [b'P', b'5', ..] => {}
        [b'P', b'2', ..] => {
            return Err(unsupported(
                "ASCII PGM (P2); irfront needs binary 16-bit PGM (P5)",
            ));
        }
        [b'P', b'1' | b'4', ..] => {
            return Err(unsupported(
                "PBM bitmap; irfront needs binary 16-bit PGM (P5)",
            ));
        }
        [b'P', b'3' | b'6', ..] => {
            return Err(unsupported(
                "colour PPM; irfront needs binary 16-bit PGM (P5)",
            ));
        }
        [b'P', b'7', ..] => {
            return Err(unsupported("PAM; irfront needs binary 16-bit PGM (P5)"));
        }
        _ => return Err(unsupported("not a Netpbm file (no P5 magic)")),
    }
    let mut i = 2;
    match bytes.get(i) {
        Some(&b) if is_ws(b) || b == b'#' => {}
        Some(_) => return Err(header_err(path, "P5 must be followed by whitespace")),
        None => return Err(header_err(path, "file ends after the magic number")),
    }
    let field = |what: &str, max: u64, i: &mut usize| -> Result<u64, BundleError> {
        let v = number(bytes, i, what, max, path)?;
        if v == 0 {
            return Err(header_err(path, format!("{what} is 0")));
        }
        Ok(v)
    };
    // 2^20 per side keeps width × height × 2 far inside usize on 64-bit targets.
    let width = field("width", 1 << 20, &mut i)? as usize;
    check_separator(bytes, i, "width", path)?;
    let height = field("height", 1 << 20, &mut i)? as usize;
    check_separator(bytes, i, "height", path)?;
    let maxval = field("maxval", u64::from(u32::MAX), &mut i)? as u32;
    if maxval > 65535 {
        return Err(header_err(path, format!("maxval {maxval} is above 65535")));
    }
    if maxval < 256 && !any_depth {
        return Err(BundleError::EightBitPgm {
            path: path.to_path_buf(),
            maxval,
        });
    }
    // Exactly one whitespace character ends the header; a comment directly after the
    // maxval runs to the line end, and that CR or LF is the delimiter.
    match bytes.get(i) {
        Some(b'#') => {
            skip_comment(bytes, &mut i);
            if i >= bytes.len() {
                return Err(header_err(path, "file ends inside the header"));
            }
        }
        Some(&b) if is_ws(b) => {}
        Some(&b) => {
            return Err(header_err(
                path,
                format!(
                    "maxval must be followed by one whitespace character, found byte 0x{b:02x}"
                ),
            ));
        }
        None => return Err(header_err(path, "file ends after the maxval")),
    }
    Ok(PgmHeader {
        width,
        height,
        maxval,
        data_offset: i + 1,
    })
}

fn check_separator(bytes: &[u8], i: usize, what: &str, path: &Path) -> Result<(), BundleError> {
    match bytes.get(i) {
        Some(&b) if is_ws(b) || b == b'#' => Ok(()),
        Some(&b) => Err(header_err(
            path,
            format!("{what} must be followed by whitespace, found byte 0x{b:02x}"),
        )),
        None => Err(header_err(path, format!("file ends after the {what}"))),
    }
}

/// Decodes a 16-bit binary PGM held in `bytes` into `dst`, whose size must be the
/// image's (the rig camera's). Allocates nothing. Bytes after the raster (Netpbm allows
/// further images in one file) are ignored.
pub fn decode_pgm16_into(
    bytes: &[u8],
    path: &Path,
    dst: &mut Image<u16>,
) -> Result<(), BundleError> {
    let h = parse_pgm_header(bytes, path)?;
    if (h.width, h.height) != dst.size() {
        return Err(BundleError::SizeMismatch {
            path: path.to_path_buf(),
            width: h.width,
            height: h.height,
            expected_width: dst.width(),
            expected_height: dst.height(),
        });
    }
    let need = h.sample_bytes();
    let samples = &bytes[h.data_offset.min(bytes.len())..];
    if samples.len() < need {
        return Err(BundleError::Truncated {
            path: path.to_path_buf(),
            expected: need,
            found: samples.len(),
        });
    }
    for (d, s) in dst
        .as_mut_slice()
        .iter_mut()
        .zip(samples[..need].chunks_exact(2))
    {
        *d = u16::from_be_bytes([s[0], s[1]]);
    }
    Ok(())
}

/// Encodes `img` as a 16-bit binary PGM (`P5`, maxval 65535, big-endian) into `out`
/// (cleared first).
pub fn encode_pgm16(img: &Image<u16>, out: &mut Vec<u8>) {
    out.clear();
    let header = format!("P5\n{} {}\n65535\n", img.width(), img.height());
    out.reserve(header.len() + img.as_slice().len() * 2);
    out.extend_from_slice(header.as_bytes());
    for v in img.as_slice() {
        out.extend_from_slice(&v.to_be_bytes());
    }
}

/// Writes a 16-bit binary PGM (P5, maxval 65535, big-endian).
pub fn write_pgm16(path: &Path, img: &Image<u16>) -> Result<(), BundleError> {
    let mut bytes = Vec::new();
    encode_pgm16(img, &mut bytes);
    std::fs::write(path, &bytes).map_err(|e| io_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_image::ramp;
    use irfront_testkit::fixtures::p;

    fn err(bytes: &[u8], w: usize, h: usize) -> String {
        let mut dst = Image::new(w, h, 0u16);
        let e = decode_pgm16_into(bytes, p("frames/x.pgm"), &mut dst)
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n'), "{e}");
        assert!(e.starts_with("frames/x.pgm: "), "{e}");
        e
    }

    #[test]
    fn round_trip_bytes() {
        let img = ramp(7, 5);
        let mut bytes = Vec::new();
        encode_pgm16(&img, &mut bytes);
        assert!(bytes.starts_with(b"P5\n7 5\n65535\n"));
        assert_eq!(bytes.len(), 13 + 7 * 5 * 2);
        let mut back = Image::new(7, 5, 0u16);
        decode_pgm16_into(&bytes, p("frames/x.pgm"), &mut back).unwrap();
        assert_eq!(back, img);
    }

    #[test]
    fn samples_are_big_endian() {
        let bytes = b"P5 2 1 65535\n\x12\x34\xff\x00";
        let mut dst = Image::new(2, 1, 0u16);
        decode_pgm16_into(bytes, p("frames/x.pgm"), &mut dst).unwrap();
        assert_eq!(dst.as_slice(), &[0x1234, 0xff00]);
    }

    #[test]
    fn header_with_comments_and_odd_whitespace() {
        let bytes =
            b"P5#c1\n# full line\r\n\t2 # after width\n1\r\n#x\n 4095#tail\n\x00\x01\x0f\xff";
        let h = parse_pgm_header(bytes, p("frames/x.pgm")).unwrap();
        assert_eq!((h.width, h.height, h.maxval), (2, 1, 4095));
        let mut dst = Image::new(2, 1, 0u16);
        decode_pgm16_into(bytes, p("frames/x.pgm"), &mut dst).unwrap();
        assert_eq!(dst.as_slice(), &[1, 0x0fff]);
    }

    #[test]
    fn raster_starting_with_whitespace_bytes_is_not_skipped() {
        // Only ONE whitespace after maxval: the sample 0x0a20 ("\n ") must be kept.
        let bytes = b"P5\n1 1\n65535\n\n ";
        let mut dst = Image::new(1, 1, 0u16);
        decode_pgm16_into(bytes, p("frames/x.pgm"), &mut dst).unwrap();
        assert_eq!(dst.get(0, 0), 0x0a20);
    }

    #[test]
    fn eight_bit_is_refused() {
        let e = err(b"P5\n4 4\n255\n0123456789abcdef", 4, 4);
        assert_eq!(
            e,
            "frames/x.pgm: 8-bit PGM (maxval 255); irfront needs 16-bit samples (maxval 65535)"
        );
    }

    #[test]
    fn ascii_and_other_kinds_are_refused() {
        let e = err(b"P2\n2 2\n65535\n1 2 3 4\n", 2, 2);
        assert!(e.contains("ASCII PGM (P2)"), "{e}");
        assert!(err(b"P6\n2 2\n255\n", 2, 2).contains("colour PPM"));
        assert!(err(b"GIF89a", 2, 2).contains("not a Netpbm file"));
        assert!(err(b"", 2, 2).contains("empty file"));
    }

    #[test]
    fn truncated_is_refused() {
        let mut bytes = b"P5\n1024 1024\n65535\n".to_vec();
        bytes.extend(std::iter::repeat_n(7u8, 1000));
        let e = err(&bytes, 1024, 1024);
        assert_eq!(
            e,
            "frames/x.pgm: truncated: expected 2097152 bytes of samples, found 1000"
        );
        let e = err(b"P5\n2 2\n65535\n", 2, 2);
        assert!(e.ends_with("expected 8 bytes of samples, found 0"), "{e}");
    }

    #[test]
    fn wrong_size_is_refused() {
        let img = ramp(512, 512);
        let mut bytes = Vec::new();
        encode_pgm16(&img, &mut bytes);
        let e = err(&bytes, 1024, 1024);
        assert_eq!(
            e,
            "frames/x.pgm: size 512x512 does not match the rig's camera 1024x1024"
        );
    }

    #[test]
    fn malformed_headers() {
        assert!(err(b"P5", 1, 1).contains("ends after the magic"));
        assert!(err(b"P5x", 1, 1).contains("followed by whitespace"));
        assert!(err(b"P5 0 1 65535\n", 1, 1).contains("width is 0"));
        assert!(err(b"P5 1 1 70000\n\0\0", 1, 1).contains("above 65535"));
        assert!(err(b"P5 1 1 65535", 1, 1).contains("ends inside the maxval"));
        assert!(err(b"P5 1 1 65535\t", 1, 1).contains("truncated"));
        assert!(err(b"P5 1 1 65535x\0\0", 1, 1).contains("one whitespace character"));
        assert!(err(b"P5 1x 1 65535 \0\0", 1, 1).contains("width must be followed"));
        assert!(err(b"P5 -1 1 65535 \0\0", 1, 1).contains("expected the width"));
        assert!(err(b"P5 99999999999999999999 1 65535 \0\0", 1, 1).contains("larger than"));
        assert!(err(b"P5 1 1 0 \0\0", 1, 1).contains("maxval is 0"));
        assert!(err(b"P5 1 1 65535#no newline", 1, 1).contains("ends inside the header"));
    }

    #[test]
    fn trailing_bytes_are_ignored() {
        let img = ramp(3, 2);
        let mut bytes = Vec::new();
        encode_pgm16(&img, &mut bytes);
        bytes.extend_from_slice(b"P5 more");
        let mut back = Image::new(3, 2, 0u16);
        decode_pgm16_into(&bytes, p("frames/x.pgm"), &mut back).unwrap();
        assert_eq!(back, img);
    }
}

/// Whether a header error only says the bytes ran out (more bytes might fix it).
pub(crate) fn header_ran_out(e: &BundleError) -> bool {
    matches!(e, BundleError::BadPgmHeader { reason, .. } if reason.starts_with("file ends"))
}

#[cfg(test)]
mod ran_out_tests {
    use super::*;

    #[test]
    fn every_prefix_of_a_header_runs_out() {
        let h = b"P5 # c\n12\t7 # d\n65535#e\n";
        for n in 2..h.len() {
            let e = parse_pgm_header(&h[..n], Path::new("x")).unwrap_err();
            assert!(header_ran_out(&e), "{n}: {e}");
        }
        assert!(parse_pgm_header(h, Path::new("x")).is_ok());
        assert!(!header_ran_out(
            &parse_pgm_header(b"P5 x", Path::new("x")).unwrap_err()
        ));
    }
}
