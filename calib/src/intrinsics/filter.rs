//! Small image filters for the corner detector: separable Gaussian blur and
//! bilinear sampling. Hand-written (a few dozen lines) because the detector needs
//! only these two, on `Image<f32>` with edge clamping.

use irfront_core::Image;

/// A normalised 1-D Gaussian kernel of radius `ceil(3σ)`.
pub(crate) fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    let r = (3.0 * sigma).ceil().max(1.0) as usize;
    let mut k: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let x = i as f64 - r as f64;
            (-0.5 * x * x / (sigma * sigma)).exp() as f32
        })
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// Separable Gaussian blur with clamped edges.
pub(crate) fn gaussian_blur(src: &Image<f32>, sigma: f64) -> Image<f32> {
    let (w, h) = src.size();
    if sigma <= 0.0 || w == 0 || h == 0 {
        return src.clone();
    }
    let k = gaussian_kernel(sigma);
    let r = (k.len() / 2) as isize;
    let mut tmp = Image::new(w, h, 0.0f32);
    for y in 0..h {
        let row = src.row(y);
        let out = tmp.row_mut(y);
        for (x, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for (i, kv) in k.iter().enumerate() {
                let xx = (x as isize + i as isize - r).clamp(0, w as isize - 1) as usize;
                acc += kv * row[xx];
            }
            *o = acc;
        }
    }
    let mut dst = Image::new(w, h, 0.0f32);
    for y in 0..h {
        let out = dst.row_mut(y);
        for (i, kv) in k.iter().enumerate() {
            let yy = (y as isize + i as isize - r).clamp(0, h as isize - 1) as usize;
            let row = tmp.row(yy);
            for (o, v) in out.iter_mut().zip(row) {
                *o += kv * v;
            }
        }
    }
    dst
}

/// Bilinear sample at `(x, y)` (pixel centres at integers), clamped to the image.
#[inline]
pub(crate) fn bilinear(img: &Image<f32>, x: f64, y: f64) -> f32 {
    let (w, h) = img.size();
    let x = x.clamp(0.0, (w - 1) as f64);
    let y = y.clamp(0.0, (h - 1) as f64);
    let x0 = (x.floor() as usize).min(w.saturating_sub(2));
    let y0 = (y.floor() as usize).min(h.saturating_sub(2));
    let fx = (x - x0 as f64) as f32;
    let fy = (y - y0 as f64) as f32;
    let x1 = (x0 + 1).min(w - 1);
    let y1 = (y0 + 1).min(h - 1);
    let a = img.get(x0, y0) * (1.0 - fx) + img.get(x1, y0) * fx;
    let b = img.get(x0, y1) * (1.0 - fx) + img.get(x1, y1) * fx;
    a * (1.0 - fy) + b * fy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_constant_and_mean() {
        let img = Image::new(20, 10, 3.0f32);
        let b = gaussian_blur(&img, 1.5);
        assert!(b.as_slice().iter().all(|v| (v - 3.0).abs() < 1e-5));
    }

    #[test]
    fn bilinear_interpolates_ramp() {
        let mut img = Image::new(8, 8, 0.0f32);
        for y in 0..8 {
            for x in 0..8 {
                img.set(x, y, x as f32 + 10.0 * y as f32);
            }
        }
        assert!((bilinear(&img, 2.25, 3.5) - 37.25).abs() < 1e-5);
        assert!((bilinear(&img, 7.0, 7.0) - 77.0).abs() < 1e-5);
    }
}
