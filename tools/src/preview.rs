//! Human-viewable previews: a 16-bit frame contrast-stretched to 8-bit grey PNG.

use std::path::Path;

use irfront_core::Image;

use crate::sim::SimError;

/// Lower / upper stretch percentiles.
const LO_PCT: f64 = 0.005;
const HI_PCT: f64 = 0.995;

/// Maps `img` linearly from its 0.5th..99.5th percentiles onto 0..255.
pub fn stretch_to_u8(img: &Image<u16>) -> Vec<u8> {
    let mut hist = vec![0usize; 65536];
    for &p in img.as_slice() {
        hist[p as usize] += 1;
    }
    let n = img.as_slice().len();
    let pick = |q: f64| {
        let target = (q * n as f64) as usize;
        let mut acc = 0;
        for (v, &c) in hist.iter().enumerate() {
            acc += c;
            if acc > target {
                return v as f64;
            }
        }
        65535.0
    };
    let lo = pick(LO_PCT);
    let hi = pick(HI_PCT).max(lo + 1.0);
    img.as_slice()
        .iter()
        .map(|&p| (((p as f64 - lo) / (hi - lo)).clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect()
}

/// Histogram-equalises `img` to 0..255 (the paper's human-readable rendering: small
/// variations such as streaks stay visible beside strong edges).
pub fn equalize_to_u8(img: &Image<u16>) -> Vec<u8> {
    let mut hist = vec![0usize; 65536];
    for &p in img.as_slice() {
        hist[p as usize] += 1;
    }
    let n = img.as_slice().len().max(1);
    let mut cdf = vec![0u8; 65536];
    let mut acc = 0usize;
    for (v, &c) in hist.iter().enumerate() {
        acc += c;
        cdf[v] = ((acc as f64 / n as f64) * 255.0).round() as u8;
    }
    img.as_slice().iter().map(|&p| cdf[p as usize]).collect()
}

/// A raw frame with a per-pixel two-point correction `(raw − offset) / gain` applied
/// (the simulator's true gain and offset: what a perfect non-uniformity correction
/// gives), for looking at small signals such as the weak-heating front.
pub fn corrected(img: &Image<u16>, gain: &[f32], offset: &[f32]) -> Image<u16> {
    let data = img
        .as_slice()
        .iter()
        .zip(gain.iter().zip(offset))
        .map(|(&p, (&g, &o))| ((p as f32 - o) / g.max(1e-3)).round().clamp(0.0, 65535.0) as u16)
        .collect();
    Image::from_vec(img.width(), img.height(), data)
        .unwrap_or_else(|_| Image::new(img.width(), img.height(), 0))
}

/// Writes a contrast-stretched 8-bit greyscale PNG of `img` to `path`.
pub fn write_preview_png(path: &Path, img: &Image<u16>) -> Result<(), SimError> {
    write_png_u8(path, img.width(), img.height(), &stretch_to_u8(img))
}

/// Writes a histogram-equalised 8-bit greyscale PNG of `img` to `path`.
pub fn write_equalized_png(path: &Path, img: &Image<u16>) -> Result<(), SimError> {
    write_png_u8(path, img.width(), img.height(), &equalize_to_u8(img))
}

/// Writes 8-bit greyscale `bytes` (`width × height`, row-major) as a PNG.
pub fn write_png_u8(
    path: &Path,
    width: usize,
    height: usize,
    bytes: &[u8],
) -> Result<(), SimError> {
    let io = |source| SimError::Io {
        path: path.to_owned(),
        source,
    };
    let png_err = |source| SimError::Png {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(png_err)?;
    w.write_image_data(bytes).map_err(png_err)?;
    w.finish().map_err(png_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stretch_spans_full_range() {
        let data: Vec<u16> = (0..1000u16).map(|i| 1000 + i).collect();
        let img = Image::from_vec(100, 10, data).unwrap();
        let s = stretch_to_u8(&img);
        assert_eq!(*s.iter().min().unwrap(), 0);
        assert_eq!(*s.iter().max().unwrap(), 255);
    }
}
