//! 3×3 Sobel gradients (reference implementation, edge pixels replicated). `gx` is
//! d/d(column) and `gy` d/d(row), both scaled so a unit ramp gives 1 (kernel sum / 8).

use crate::CoreError;
use crate::image::{Image, check_same_size};

/// Sobel gradient of `src` into `gx` (along columns) and `gy` (along rows).
pub fn sobel(src: &Image<f32>, gx: &mut Image<f32>, gy: &mut Image<f32>) -> Result<(), CoreError> {
    check_same_size("sobel src/gx", src, gx)?;
    check_same_size("sobel src/gy", src, gy)?;
    let (w, h) = src.size();
    let at = |x: isize, y: isize| {
        src.get(
            x.clamp(0, w as isize - 1) as usize,
            y.clamp(0, h as isize - 1) as usize,
        )
    };
    for y in 0..h as isize {
        for x in 0..w as isize {
            let dx = (at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x - 1, y) + at(x - 1, y + 1));
            let dy = (at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x, y - 1) + at(x + 1, y - 1));
            gx.set(x as usize, y as usize, dx / 8.0);
            gy.set(x as usize, y as usize, dy / 8.0);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_ramp() {
        let mut src = Image::new(8, 8, 0.0f32);
        for y in 0..8 {
            for x in 0..8 {
                src.set(x, y, x as f32 + 2.0 * y as f32);
            }
        }
        let (mut gx, mut gy) = (Image::new(8, 8, 0.0), Image::new(8, 8, 0.0));
        sobel(&src, &mut gx, &mut gy).unwrap();
        assert!((gx.get(4, 4) - 1.0).abs() < 1e-6);
        assert!((gy.get(4, 4) - 2.0).abs() < 1e-6);
    }
}
