//! 16-bit greyscale PNG encoding of the human-readable burst image.

use irfront_core::Image;

/// Bytes of compressed data per IDAT chunk of the streamed encoding.
const IDAT_CHUNK: usize = 256 * 1024;

/// Encodes `img` as a 16-bit greyscale PNG into `out` (cleared first), one row at a
/// time: the big-endian samples go through a one-row buffer into the PNG stream
/// writer, whose compressed output goes in 256 KiB IDAT chunks straight into
/// `out`. No image-sized intermediate is held (the whole-image encoder held a
/// big-endian copy, G × 2 B, and the whole compressed stream a second time:
/// ≈ 8 MB transient at the rig's grid; docs/memory.md).
pub fn encode_png16(img: &Image<u16>, out: &mut Vec<u8>) -> Result<(), png::EncodingError> {
    out.clear();
    let (w, h) = img.size();
    let mut enc = png::Encoder::new(&mut *out, w as u32, h as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    enc.set_compression(png::Compression::Fast);
    let mut writer = enc.write_header()?;
    let mut stream = writer.stream_writer_with_size(IDAT_CHUNK)?;
    let mut row = vec![0u8; 2 * w];
    for y in 0..h {
        for (b, &p) in row.chunks_exact_mut(2).zip(img.row(y)) {
            b.copy_from_slice(&p.to_be_bytes());
        }
        std::io::Write::write_all(&mut stream, &row)?;
    }
    stream.finish()?;
    writer.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip() {
        let mut im = Image::new(5, 3, 0u16);
        im.set(4, 2, 65_535);
        im.set(1, 0, 258);
        let mut out = Vec::new();
        encode_png16(&im, &mut out).unwrap();
        assert_eq!(&out[..8], b"\x89PNG\r\n\x1a\n");
        let dec = png::Decoder::new(std::io::Cursor::new(&out));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (5, 3));
        assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
        assert_eq!(&buf[2..4], &[1, 2]);
        assert_eq!(&buf[28..30], &[255, 255]);
    }

    /// A grid-like image (rows of a ramp, several IDAT chunks' worth of noise) decodes
    /// to the same samples.
    #[test]
    fn png_round_trip_many_rows() {
        let (w, h) = (301, 977);
        let mut im = Image::new(w, h, 0u16);
        let mut s = 0x2545_f491_4f6c_dd1du64;
        for y in 0..h {
            for x in 0..w {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                im.set(
                    x,
                    y,
                    ((x * 97 + y * 31) as u16).wrapping_add((s >> 60) as u16),
                );
            }
        }
        let mut out = Vec::new();
        encode_png16(&im, &mut out).unwrap();
        let dec = png::Decoder::new(std::io::Cursor::new(&out));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        r.next_frame(&mut buf).unwrap();
        for (i, &p) in im.as_slice().iter().enumerate() {
            assert_eq!(u16::from_be_bytes([buf[2 * i], buf[2 * i + 1]]), p, "{i}");
        }
    }
}
