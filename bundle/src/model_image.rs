//! Images already on the model (a wind tunnel's perspective-corrected IR images) for
//! `irfront detect` (FORMAT.md §3): 8- or 16-bit binary PGM, PNG or TIFF, grey or
//! colour, read as `f32` grey levels.
//!
//! - The format is told by the magic bytes, not by the file name.
//! - Samples are kept in their own units (0..=255 or 0..=65535; a PGM's maxval is not
//!   rescaled): the front detection equalises its input, so only their order matters.
//! - Colour is converted to grey with the ITU-R BT.601 luma weights
//!   `0.299 R + 0.587 G + 0.114 B`, the weights of OpenCV's `COLOR_RGB2GRAY`; an
//!   image whose three channels are equal (a grey image stored as RGB, like the
//!   InfraDet-LTT image) keeps its grey levels exactly. Alpha is ignored; a PNG palette
//!   is expanded first.
//! - TIFF: the first image of the file, chunky (interleaved) samples, unsigned 8 or 16
//!   bits or 32-bit float, grey, grey + alpha, RGB or RGBA; any other kind is refused
//!   with what it is. Tags the decoder does not know (private tags) are skipped.
//!
//! Unlike the sensor-frame readers ([`crate::frame_reader`]), this allocates: it runs
//! once per image on the ground, not in the aircraft's frame loop.

use std::io::Cursor;
use std::path::Path;

use irfront_core::Image;
use tiff::ColorType;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;

use crate::error::{BundleError, one_line};
use crate::frame_reader::load;
use crate::pgm::parse_pgm_header_any_depth;
use crate::tiff::is_tiff;

/// The largest image read: 2^26 pixels (8192 × 8192), 256 MB as `f32`. The PGM
/// path allocates only for samples the file holds; the PNG and TIFF decoders keep their
/// own default limits (64 MiB and 256 MiB of decoded bytes) besides this.
pub const MAX_MODEL_PIXELS: usize = 1 << 26;

/// ITU-R BT.601 luma weights (R, G, B), OpenCV's `COLOR_RGB2GRAY`.
pub const LUMA_BT601: [f32; 3] = [0.299, 0.587, 0.114];

/// Reads the image file `path` as grey levels (see the module docs for the kinds).
pub fn read_model_image(path: &Path) -> Result<Image<f32>, BundleError> {
    let mut bytes = Vec::new();
    load(path, &mut bytes)?;
    decode_model_image(&bytes, path)
}

/// Decodes an image held in `bytes` as grey levels. `path` is only used in errors.
pub fn decode_model_image(bytes: &[u8], path: &Path) -> Result<Image<f32>, BundleError> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(bytes, path)
    } else if is_tiff(bytes) {
        decode_tiff(bytes, path)
    } else if bytes.starts_with(b"P") {
        decode_pgm(bytes, path)
    } else {
        Err(unsupported(
            path,
            "not a PGM, PNG or TIFF image (unknown magic bytes)",
        ))
    }
}

fn unsupported(path: &Path, reason: impl Into<String>) -> BundleError {
    BundleError::UnsupportedImage {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

fn check_pixels(path: &Path, w: usize, h: usize) -> Result<(), BundleError> {
    if w == 0 || h == 0 {
        return Err(unsupported(path, format!("empty image ({w}x{h})")));
    }
    if w.saturating_mul(h) > MAX_MODEL_PIXELS {
        return Err(unsupported(
            path,
            format!("{w}x{h} pixels is larger than {MAX_MODEL_PIXELS}"),
        ));
    }
    Ok(())
}

/// Grey levels from interleaved samples: `channels` per pixel, the first `colour`
/// of them (1 or 3) are grey or R, G, B; the rest (alpha) are ignored.
fn to_grey<T: Copy + Into<f32>>(
    samples: &[T],
    w: usize,
    h: usize,
    channels: usize,
    colour: usize,
    path: &Path,
) -> Result<Image<f32>, BundleError> {
    let n = w * h;
    if samples.len() < n * channels {
        return Err(BundleError::Truncated {
            path: path.to_path_buf(),
            expected: n * channels,
            found: samples.len(),
        });
    }
    let px: Vec<f32> = samples
        .chunks_exact(channels)
        .take(n)
        .map(|p| {
            if colour == 3 {
                let (r, g, b) = (p[0].into(), p[1].into(), p[2].into());
                if r == g && g == b {
                    r
                } else {
                    LUMA_BT601[0] * r + LUMA_BT601[1] * g + LUMA_BT601[2] * b
                }
            } else {
                p[0].into()
            }
        })
        .collect();
    Image::from_vec(w, h, px).map_err(|e| unsupported(path, e.to_string()))
}

fn decode_pgm(bytes: &[u8], path: &Path) -> Result<Image<f32>, BundleError> {
    let hd = parse_pgm_header_any_depth(bytes, path)?;
    check_pixels(path, hd.width, hd.height)?;
    let bps = hd.bytes_per_sample();
    let need = hd.width * hd.height * bps;
    let data = &bytes[hd.data_offset.min(bytes.len())..];
    if data.len() < need {
        return Err(BundleError::Truncated {
            path: path.to_path_buf(),
            expected: need,
            found: data.len(),
        });
    }
    let data = &data[..need];
    if bps == 1 {
        to_grey(data, hd.width, hd.height, 1, 1, path)
    } else {
        let s: Vec<u16> = data
            .chunks_exact(2)
            .map(|b| u16::from_be_bytes([b[0], b[1]]))
            .collect();
        to_grey(&s, hd.width, hd.height, 1, 1, path)
    }
}

fn png_err(path: &Path, e: impl std::fmt::Display) -> BundleError {
    unsupported(path, format!("PNG: {}", one_line(&e.to_string())))
}

fn decode_png(bytes: &[u8], path: &Path) -> Result<Image<f32>, BundleError> {
    let mut dec = png::Decoder::new(Cursor::new(bytes));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| png_err(path, e))?;
    let (w, h) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    check_pixels(path, w, h)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| png_err(path, "image too large"))?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(|e| png_err(path, e))?;
    let channels = info.color_type.samples();
    let colour = match info.color_type {
        png::ColorType::Rgb | png::ColorType::Rgba => 3,
        _ => 1,
    };
    // Rows are packed (`line_size` = width × channels × bytes) once expanded.
    let buf = &buf[..info.buffer_size()];
    match info.bit_depth {
        png::BitDepth::Sixteen => {
            let s: Vec<u16> = buf
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
                .collect();
            to_grey(&s, w, h, channels, colour, path)
        }
        png::BitDepth::Eight => to_grey(buf, w, h, channels, colour, path),
        other => Err(png_err(
            path,
            format!("{other:?} samples left after expansion"),
        )),
    }
}

fn tiff_err(path: &Path, e: tiff::TiffError) -> BundleError {
    BundleError::Tiff {
        path: path.to_path_buf(),
        reason: one_line(&e.to_string()),
    }
}

fn decode_tiff(bytes: &[u8], path: &Path) -> Result<Image<f32>, BundleError> {
    let mut dec = Decoder::new(Cursor::new(bytes)).map_err(|e| tiff_err(path, e))?;
    let ct = dec.colortype().map_err(|e| tiff_err(path, e))?;
    let (channels, colour) = match ct {
        ColorType::Gray(8 | 16 | 32) => (1, 1),
        ColorType::GrayA(8 | 16 | 32) => (2, 1),
        ColorType::RGB(8 | 16 | 32) => (3, 3),
        ColorType::RGBA(8 | 16 | 32) => (4, 3),
        other => {
            return Err(unsupported(
                path,
                format!("{other:?} TIFF; irfront reads grey or RGB(A) of 8, 16 or 32 bits"),
            ));
        }
    };
    let planar: Option<u16> = dec
        .find_tag_unsigned(Tag::PlanarConfiguration)
        .map_err(|e| tiff_err(path, e))?;
    if channels > 1 && planar == Some(2) {
        return Err(unsupported(
            path,
            "planar (separate-plane) TIFF; irfront reads interleaved samples",
        ));
    }
    let (w, h) = dec.dimensions().map_err(|e| tiff_err(path, e))?;
    let (w, h) = (w as usize, h as usize);
    check_pixels(path, w, h)?;
    match dec.read_image().map_err(|e| tiff_err(path, e))? {
        DecodingResult::U8(s) => to_grey(&s, w, h, channels, colour, path),
        DecodingResult::U16(s) => to_grey(&s, w, h, channels, colour, path),
        DecodingResult::F32(s) => to_grey(&s, w, h, channels, colour, path),
        _ => Err(unsupported(
            path,
            format!(
                "{ct:?} TIFF with signed or 64-bit samples; irfront reads unsigned 8/16-bit or 32-bit float"
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_dir::TestDir;
    use irfront_testkit::fixtures::p;
    use irfront_testkit::rng::{Generator, Lcg};
    use tiff::encoder::{TiffEncoder, colortype};

    fn png_bytes(w: u32, h: u32, ct: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut e = png::Encoder::new(&mut out, w, h);
            e.set_color(ct);
            e.set_depth(depth);
            let mut wr = e.write_header().unwrap();
            wr.write_image_data(data).unwrap();
        }
        out
    }

    #[test]
    fn pgm_8_and_16_bit() {
        let mut b = b"P5\n3 2\n# c\n255\n".to_vec();
        b.extend([0, 1, 2, 3, 4, 255]);
        let img = decode_model_image(&b, p("a.pgm")).unwrap();
        assert_eq!(img.size(), (3, 2));
        assert_eq!(img.as_slice(), &[0.0, 1.0, 2.0, 3.0, 4.0, 255.0]);
        let mut b = b"P5 2 1 65535\n".to_vec();
        b.extend([0x12, 0x34, 0xff, 0xfe]);
        let img = decode_model_image(&b, p("b.pgm")).unwrap();
        assert_eq!(img.as_slice(), &[4660.0, 65534.0]);
        // One byte short.
        let mut b = b"P5\n3 2\n255\n".to_vec();
        b.extend([0, 1, 2, 3, 4]);
        let e = decode_model_image(&b, p("c.pgm")).unwrap_err().to_string();
        assert!(e.contains("c.pgm") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn png_grey_colour_palette_and_16_bit() {
        let g = png_bytes(
            2,
            1,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &[7, 200],
        );
        assert_eq!(
            decode_model_image(&g, p("g.png")).unwrap().as_slice(),
            &[7.0, 200.0]
        );
        let rgb = png_bytes(
            2,
            1,
            png::ColorType::Rgb,
            png::BitDepth::Eight,
            &[9, 9, 9, 255, 0, 0],
        );
        let img = decode_model_image(&rgb, p("c.png")).unwrap();
        assert_eq!(img.get(0, 0), 9.0);
        assert!((img.get(1, 0) - 0.299 * 255.0).abs() < 1e-3);
        let rgba = png_bytes(
            1,
            1,
            png::ColorType::Rgba,
            png::BitDepth::Eight,
            &[0, 100, 0, 17],
        );
        let v = decode_model_image(&rgba, p("a.png")).unwrap().get(0, 0);
        assert!((v - 58.7).abs() < 1e-3, "{v}");
        let g16 = png_bytes(
            2,
            1,
            png::ColorType::Grayscale,
            png::BitDepth::Sixteen,
            &[0x01, 0x00, 0xff, 0xff],
        );
        assert_eq!(
            decode_model_image(&g16, p("g16.png")).unwrap().as_slice(),
            &[256.0, 65535.0]
        );
        // Palette expanded to its colours.
        let mut out = Vec::new();
        {
            let mut e = png::Encoder::new(&mut out, 2, 1);
            e.set_color(png::ColorType::Indexed);
            e.set_depth(png::BitDepth::Eight);
            e.set_palette(vec![10, 10, 10, 50, 50, 50]);
            let mut wr = e.write_header().unwrap();
            wr.write_image_data(&[1, 0]).unwrap();
        }
        assert_eq!(
            decode_model_image(&out, p("i.png")).unwrap().as_slice(),
            &[50.0, 10.0]
        );
        let e = decode_model_image(&g[..g.len() - 20], p("t.png"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.png: PNG"), "{e}");
    }

    #[test]
    fn tiff_rgb8_gray16_and_refusals() {
        let dir = TestDir::new("model_image");
        let mut cur = Cursor::new(Vec::new());
        TiffEncoder::new(&mut cur)
            .unwrap()
            .write_image::<colortype::RGB8>(2, 1, &[5, 5, 5, 0, 0, 255])
            .unwrap();
        let f = dir.path().join("rgb.tiff");
        std::fs::write(&f, cur.get_ref()).unwrap();
        let img = read_model_image(&f).unwrap();
        assert_eq!(img.get(0, 0), 5.0);
        assert!((img.get(1, 0) - 0.114 * 255.0).abs() < 1e-3);
        let mut cur = Cursor::new(Vec::new());
        TiffEncoder::new(&mut cur)
            .unwrap()
            .write_image::<colortype::Gray16>(1, 2, &[3, 60000])
            .unwrap();
        let img = decode_model_image(cur.get_ref(), p("g.tif")).unwrap();
        assert_eq!(
            (img.size(), img.as_slice()),
            ((1, 2), &[3.0f32, 60000.0][..])
        );
        let mut cur = Cursor::new(Vec::new());
        TiffEncoder::new(&mut cur)
            .unwrap()
            .write_image::<colortype::GrayI16>(1, 1, &[-3])
            .unwrap();
        let e = decode_model_image(cur.get_ref(), p("s.tif"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.tif: "), "{e}");
        for (bytes, what) in [
            (&b"GIF89a"[..], "unknown magic"),
            (&b""[..], "unknown magic"),
            (&b"P6\n1 1\n255\n\0\0\0"[..], "colour PPM"),
            (&b"P5\n0 1\n255\n"[..], "width is 0"),
            (&b"II*\0\x08\0\0\0"[..], "TIFF"),
        ] {
            let e = decode_model_image(bytes, p("x.img"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("x.img: ") && e.contains(what), "{e}");
            assert!(!e.contains('\n'));
        }
        let e = read_model_image(&dir.path().join("missing.png")).unwrap_err();
        assert!(matches!(e, BundleError::Io { .. }));
    }

    /// No random corruption of a valid PGM (8 and 16 bit), PNG (grey, RGB 16-bit) or
    /// TIFF (RGB8, Gray16) makes the reader panic; errors stay on one line.
    #[test]
    fn corrupted_images_never_panic() {
        let mut rng = Lcg::new(7);
        let mut next = move || rng.next_u64() >> 17;
        let (w, h) = (11u32, 7u32);
        let px: Vec<u8> = (0..w * h * 6).map(|i| (i * 37 % 251) as u8).collect();
        let mut pgm8 = format!("P5\n{w} {h}\n255\n").into_bytes();
        pgm8.extend_from_slice(&px[..(w * h) as usize]);
        let mut pgm16 = format!("P5\n{w} {h}\n65535\n").into_bytes();
        pgm16.extend_from_slice(&px[..(w * h * 2) as usize]);
        let png_g = png_bytes(
            w,
            h,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &px[..(w * h) as usize],
        );
        let png_c = png_bytes(
            w,
            h,
            png::ColorType::Rgb,
            png::BitDepth::Sixteen,
            &px[..(w * h * 6) as usize],
        );
        let mut tif_c = Cursor::new(Vec::new());
        TiffEncoder::new(&mut tif_c)
            .unwrap()
            .write_image::<colortype::RGB8>(w, h, &px[..(w * h * 3) as usize])
            .unwrap();
        let g16: Vec<u16> = (0..w * h).map(|i| (i * 977) as u16).collect();
        let mut tif_g = Cursor::new(Vec::new());
        TiffEncoder::new(&mut tif_g)
            .unwrap()
            .write_image::<colortype::Gray16>(w, h, &g16)
            .unwrap();
        let valid = [
            pgm8,
            pgm16,
            png_g,
            png_c,
            tif_c.into_inner(),
            tif_g.into_inner(),
        ];
        for v in &valid {
            assert_eq!(decode_model_image(v, p("ok")).unwrap().size(), (11, 7));
        }
        for _ in 0..1500 {
            for v in &valid {
                let mut b = v.clone();
                match next() % 3 {
                    0 => b.truncate((next() % b.len() as u64) as usize),
                    1 => {
                        for _ in 0..1 + next() % 4 {
                            let i = (next() % b.len().min(64) as u64) as usize;
                            b[i] = next() as u8;
                        }
                    }
                    _ => {
                        let i = (next() % b.len() as u64) as usize;
                        b[i] ^= 1 << (next() % 8);
                    }
                }
                if let Err(e) = decode_model_image(&b, p("x.img")) {
                    let e = e.to_string();
                    assert!(e.starts_with("x.img: ") && !e.contains('\n'), "{e}");
                }
            }
        }
    }

    #[test]
    fn the_real_infradet_tiff_reads_as_its_grey_levels() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/infradet-ltt/aoa10_corrected.tiff");
        let img = read_model_image(&path).unwrap();
        assert_eq!(img.size(), (480, 640));
        // Row 330, columns 130..136 as OpenCV reads the file (its three channels are
        // equal): the rise just ahead of the leading-edge drop.
        let row: Vec<f32> = (130..136).map(|x| img.get(x, 330)).collect();
        assert_eq!(row, [100.0, 106.0, 113.0, 116.0, 120.0, 116.0]);
    }
}
