//! The exact Gaussian reference: separable convolution with the sampled kernel truncated
//! at 3σ (normalised to unit sum), edge pixels replicated. Cost grows with σ; the fast
//! recursive path in [`super::gaussian`] is tested against this.

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// The sampled, normalised kernel of half-width `ceil(3σ)`.
pub fn gaussian_kernel(sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil() as usize;
    let mut kernel: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let d = i as f32 - r as f32;
            (-0.5 * d * d / (sigma * sigma)).exp()
        })
        .collect();
    let s: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= s);
    kernel
}

/// Exact (3σ-truncated) Gaussian blur of `src` into `dst` using `tmp` as scratch; all
/// three images must have the same size. Scalar, single-threaded.
pub fn gaussian_reference(
    src: &Image<f32>,
    dst: &mut Image<f32>,
    tmp: &mut Image<f32>,
    kernel: &[f32],
) -> Result<(), CoreError> {
    check_same_size("gaussian_reference src/dst", src, dst)?;
    check_same_size("gaussian_reference src/tmp", src, tmp)?;
    let (w, h) = src.size();
    let r = (kernel.len() / 2) as isize;
    for y in 0..h {
        let row = src.row(y);
        let out = tmp.row_mut(y);
        for (x, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                let xx = (x as isize + k as isize - r).clamp(0, w as isize - 1) as usize;
                acc += kv * row[xx];
            }
            *o = acc;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for (k, &kv) in kernel.iter().enumerate() {
                let yy = (y as isize + k as isize - r).clamp(0, h as isize - 1) as usize;
                acc += kv * tmp.get(x, yy);
            }
            dst.set(x, y, acc);
        }
    }
    Ok(())
}
