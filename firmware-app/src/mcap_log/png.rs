//! 16-bit greyscale PNG encoding of the human-readable burst image.

use irfront_core::Image;

/// Encodes `img` as a 16-bit greyscale PNG into `out` (cleared first).
pub fn encode_png16(img: &Image<u16>, out: &mut Vec<u8>) -> Result<(), png::EncodingError> {
    out.clear();
    let mut enc = png::Encoder::new(&mut *out, img.width() as u32, img.height() as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    enc.set_compression(png::Compression::Fast);
    let mut w = enc.write_header()?;
    let mut be = Vec::with_capacity(img.as_slice().len() * 2);
    for &p in img.as_slice() {
        be.extend_from_slice(&p.to_be_bytes());
    }
    w.write_image_data(&be)?;
    w.finish()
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
}
