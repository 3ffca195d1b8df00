//! Streaming a 16-bit PGM from a reader into a caller-owned image through a fixed stack
//! buffer: no heap allocation and no hidden state, so [`crate::read_frame_into`] can sit
//! in a frame loop as it is.

use std::io::{ErrorKind, Read};
use std::path::Path;

use irfront_core::Image;

use crate::error::{BundleError, io_err};
use crate::pgm::{decode_pgm16_into, header_ran_out, parse_pgm_header};

/// Stack buffer size: the first read must hold the whole header (comments included).
pub(crate) const CHUNK: usize = 32 * 1024;

/// The first bytes of a file, read into a stack buffer.
pub(crate) struct Head {
    pub(crate) buf: [u8; CHUNK],
    pub(crate) len: usize,
}

/// Fills `buf` as far as the reader allows; returns how many bytes were read (fewer
/// than `buf.len()` only at end of file).
pub(crate) fn fill(r: &mut impl Read, buf: &mut [u8], shown: &Path) -> Result<usize, BundleError> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(io_err(shown, e)),
        }
    }
    Ok(n)
}

/// Reads the first [`CHUNK`] bytes (or the whole file, if shorter).
pub(crate) fn read_head(r: &mut impl Read, shown: &Path) -> Result<Head, BundleError> {
    let mut head = Head {
        buf: [0; CHUNK],
        len: 0,
    };
    head.len = fill(r, &mut head.buf, shown)?;
    Ok(head)
}

/// Decodes a PGM whose first bytes are `head` and whose rest `r` yields, into `dst`.
pub(crate) fn stream_pgm16_into(
    head: &mut Head,
    r: &mut impl Read,
    shown: &Path,
    dst: &mut Image<u16>,
) -> Result<(), BundleError> {
    let bytes = &head.buf[..head.len];
    let h = match parse_pgm_header(bytes, shown) {
        Ok(h) => h,
        Err(e) if head.len == CHUNK && header_ran_out(&e) => {
            return Err(BundleError::BadPgmHeader {
                path: shown.to_path_buf(),
                reason: format!("header longer than {CHUNK} bytes"),
            });
        }
        Err(e) => return Err(e),
    };
    let need = h.sample_bytes();
    if head.len - h.data_offset >= need || head.len < CHUNK {
        // Everything is in the first chunk (or the file ended there): decode in one go.
        return decode_pgm16_into(bytes, shown, dst);
    }
    if (h.width, h.height) != dst.size() {
        return decode_pgm16_into(bytes, shown, dst);
    }
    let out = dst.as_mut_slice();
    let mut px = 0;
    let mut carry: Option<u8> = None;
    let mut got = 0;
    let mut start = h.data_offset;
    let mut len = head.len;
    loop {
        let mut chunk = &head.buf[start..len];
        let take = chunk.len().min(need - got);
        chunk = &chunk[..take];
        got += take;
        if let Some(hi) = carry.take() {
            if let Some((&lo, rest)) = chunk.split_first() {
                out[px] = u16::from_be_bytes([hi, lo]);
                px += 1;
                chunk = rest;
            } else {
                carry = Some(hi);
            }
        }
        let pairs = chunk.chunks_exact(2);
        if let [odd] = pairs.remainder() {
            carry = Some(*odd);
        }
        for s in pairs {
            out[px] = u16::from_be_bytes([s[0], s[1]]);
            px += 1;
        }
        if got == need {
            return Ok(());
        }
        len = fill(r, &mut head.buf, shown)?;
        start = 0;
        if len == 0 {
            return Err(BundleError::Truncated {
                path: shown.to_path_buf(),
                expected: need,
                found: got,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pgm::encode_pgm16;
    use crate::test_image::ramp;

    /// A reader that hands out at most `step` bytes per call, to exercise odd splits.
    struct Trickle<'a> {
        data: &'a [u8],
        step: usize,
    }

    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = buf.len().min(self.step).min(self.data.len());
            buf[..n].copy_from_slice(&self.data[..n]);
            self.data = &self.data[n..];
            Ok(n)
        }
    }

    fn stream(bytes: &[u8], step: usize, w: usize, h: usize) -> Result<Image<u16>, BundleError> {
        let mut r = Trickle { data: bytes, step };
        let mut head = read_head(&mut r, Path::new("f.pgm"))?;
        let mut dst = Image::new(w, h, 0u16);
        stream_pgm16_into(&mut head, &mut r, Path::new("f.pgm"), &mut dst)?;
        Ok(dst)
    }

    #[test]
    fn streams_large_frames_with_any_split() {
        let img = ramp(301, 157); // 94514 bytes of samples: several chunks
        let mut bytes = Vec::new();
        encode_pgm16(&img, &mut bytes);
        for step in [1usize, 2, 3, 7, 4096, 32767, 32768, 100_000] {
            assert_eq!(stream(&bytes, step, 301, 157).unwrap(), img, "step {step}");
        }
        // An odd-length header puts every sample across a chunk boundary.
        let mut odd = b"P5 301 157 65535\n".to_vec();
        odd.extend_from_slice(&bytes[b"P5\n301 157\n65535\n".len()..]);
        assert_eq!(stream(&odd, 5000, 301, 157).unwrap(), img);
    }

    #[test]
    fn truncated_and_wrong_size_while_streaming() {
        let img = ramp(300, 200);
        let mut bytes = Vec::new();
        encode_pgm16(&img, &mut bytes);
        let cut = bytes.len() - 1001;
        let e = stream(&bytes[..cut], 4096, 300, 200)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.pgm: truncated: expected 120000 bytes of samples, found 118999"
        );
        let e = stream(&bytes, 4096, 200, 300).unwrap_err().to_string();
        assert_eq!(
            e,
            "f.pgm: size 300x200 does not match the rig's camera 200x300"
        );
    }

    #[test]
    fn overlong_header_is_refused() {
        let mut bytes = b"P5\n#".to_vec();
        bytes.extend(std::iter::repeat_n(b'x', CHUNK));
        bytes.extend_from_slice(b"\n1 1 65535\n\0\0");
        let e = stream(&bytes, CHUNK, 1, 1).unwrap_err().to_string();
        assert_eq!(e, "f.pgm: bad PGM header: header longer than 32768 bytes");
    }
}
