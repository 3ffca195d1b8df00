//! A check of a TIFF's first directory before the `tiff` crate sees it.
//!
//! `tiff::decoder::Decoder::new` reads the first IFD with its default limits (up to
//! 256 MiB per value list) before any caller limits can apply, so a 258-byte file
//! whose `ImageWidth` entry claims 8 388 608 values made it allocate 256 MiB (found by
//! `fuzz/` target `tiff`). No entry of a real file can hold more bytes than the file
//! itself: entries that claim more, or a directory that runs past the end, are refused
//! here, so what the decoder allocates for the directory is bounded by the file's size.

use std::path::Path;

use crate::error::BundleError;

/// Size in bytes of one value of TIFF field type `t` (0 for an unknown type).
fn type_size(t: u16) -> u64 {
    match t {
        1 | 2 | 6 | 7 => 1,
        3 | 8 => 2,
        4 | 9 | 11 | 13 => 4,
        5 | 10 | 12 | 16 | 17 | 18 => 8,
        _ => 0,
    }
}

fn bad(path: &Path, reason: String) -> BundleError {
    BundleError::Tiff {
        path: path.to_path_buf(),
        reason,
    }
}

/// Refuses a TIFF (classic or BigTIFF) whose first directory does not fit in `bytes`
/// or has an entry whose values would be larger than the whole file.
pub fn check_first_ifd(bytes: &[u8], path: &Path) -> Result<(), BundleError> {
    let le = match bytes.get(..2) {
        Some(b"II") => true,
        Some(b"MM") => false,
        _ => return Err(bad(path, "not a TIFF (no byte-order mark)".into())),
    };
    let rd = |at: u64, n: usize| -> Option<u64> {
        let at = usize::try_from(at).ok()?;
        let b = bytes.get(at..at.checked_add(n)?)?;
        let mut v = 0u64;
        for i in 0..n {
            let byte = if le { b[n - 1 - i] } else { b[i] };
            v = (v << 8) | u64::from(byte);
        }
        Some(v)
    };
    let short = || {
        bad(
            path,
            "truncated: the image directory runs past the end of the file".into(),
        )
    };
    let len = bytes.len() as u64;
    let big = match rd(2, 2).ok_or_else(short)? {
        42 => false,
        43 => true,
        v => return Err(bad(path, format!("unknown TIFF version {v}"))),
    };
    let (ifd, count_bytes, entry_bytes, inline) = if big {
        (rd(8, 8).ok_or_else(short)?, 8, 20u64, 8u64)
    } else {
        (rd(4, 4).ok_or_else(short)?, 2, 12u64, 4u64)
    };
    let n = rd(ifd, count_bytes).ok_or_else(short)?;
    let entries_at = ifd + count_bytes as u64;
    if n.saturating_mul(entry_bytes).saturating_add(entries_at) > len {
        return Err(short());
    }
    for i in 0..n {
        let e = entries_at + i * entry_bytes;
        let (tag, typ) = (rd(e, 2).ok_or_else(short)?, rd(e + 2, 2).ok_or_else(short)?);
        let count = if big {
            rd(e + 4, 8).ok_or_else(short)?
        } else {
            rd(e + 4, 4).ok_or_else(short)?
        };
        let size = count.saturating_mul(type_size(typ as u16).max(1));
        if size > inline && size > len {
            return Err(bad(
                path,
                format!("tag {tag} claims {count} values ({size} bytes) in a {len}-byte file"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The input `fuzz/` target `tiff` found (libFuzzer OOM: a 256 MiB allocation).
    const FUZZ_OOM_IMAGE_WIDTH_COUNT: &[u8] =
        include_bytes!("../tests/fixtures/fuzz/tiff_fuzz_oom_1.tif");

    #[test]
    fn fuzz_oom_input_is_a_one_line_error() {
        let e = check_first_ifd(FUZZ_OOM_IMAGE_WIDTH_COUNT, Path::new("f.tif"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.tif: TIFF: tag 256 claims 8388608 values (16777216 bytes) in a 258-byte file"
        );
        // Through the reader, into a rig-sized frame: the same error, nothing allocated.
        let mut dst = irfront_core::Image::new(16, 12, 0u16);
        let e = crate::tiff::decode_tiff16_into(
            FUZZ_OOM_IMAGE_WIDTH_COUNT,
            Path::new("f.tif"),
            &mut dst,
            &mut Vec::new(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("tag 256 claims 8388608 values"), "{e}");
    }

    #[test]
    fn real_tiffs_pass() {
        let img = irfront_core::Image::from_vec(5, 3, (0..15u16).collect()).unwrap();
        let mut out = Vec::new();
        crate::tiff::encode_tiff16(&img, &mut out, Path::new("a.tif")).unwrap();
        check_first_ifd(&out, Path::new("a.tif")).unwrap();
        for cut in [3, 8, out.len() / 2] {
            // Cut short: refused or passed to the decoder, never a panic.
            let _ = check_first_ifd(&out[..cut], Path::new("a.tif"));
        }
    }
}
