//! 3×3 and 5×5 median filters (reference implementations, edge pixels replicated).

use crate::CoreError;
use crate::image::{Image, check_same_size};

fn median_n<const N: usize>(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    check_same_size("median src/dst", src, dst)?;
    let (w, h) = src.size();
    let r = (N / 2) as isize;
    let mut win = [0.0f32; 25];
    for y in 0..h {
        for x in 0..w {
            let mut n = 0;
            for dy in -r..=r {
                let yy = (y as isize + dy).clamp(0, h as isize - 1) as usize;
                for dx in -r..=r {
                    let xx = (x as isize + dx).clamp(0, w as isize - 1) as usize;
                    win[n] = src.get(xx, yy);
                    n += 1;
                }
            }
            let s = &mut win[..n];
            s.sort_unstable_by(|a, b| a.total_cmp(b));
            dst.set(x, y, s[n / 2]);
        }
    }
    Ok(())
}

/// 3×3 median of `src` into `dst`.
pub fn median3(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    median_n::<3>(src, dst)
}

/// 5×5 median of `src` into `dst`.
pub fn median5(src: &Image<f32>, dst: &mut Image<f32>) -> Result<(), CoreError> {
    median_n::<5>(src, dst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_impulse() {
        let mut src = Image::new(9, 9, 1.0f32);
        src.set(4, 4, 100.0);
        let mut dst = Image::new(9, 9, 0.0f32);
        median3(&src, &mut dst).unwrap();
        assert_eq!(dst.get(4, 4), 1.0);
        median5(&src, &mut dst).unwrap();
        assert_eq!(dst.get(4, 4), 1.0);
    }
}
