//! A dense, row-major, single-channel image that owns its pixels.
//!
//! Images are allocated once (by a stage's `new`) and then reused: nothing in the frame
//! loop creates one.

use crate::CoreError;

/// A row-major single-channel image of `width × height` pixels of `T`.
#[derive(Debug, Clone, PartialEq)]
pub struct Image<T> {
    width: usize,
    height: usize,
    data: Vec<T>,
}

impl<T: Copy> Image<T> {
    /// A new image filled with `fill`. This allocates; call it at start-up only.
    pub fn new(width: usize, height: usize, fill: T) -> Self {
        Self {
            width,
            height,
            data: vec![fill; width * height],
        }
    }

    /// Wraps an existing vector; it must hold exactly `width × height` pixels.
    pub fn from_vec(width: usize, height: usize, data: Vec<T>) -> Result<Self, CoreError> {
        if data.len() != width * height {
            return Err(CoreError::SizeMismatch {
                what: "Image::from_vec",
                expected_w: width,
                expected_h: height,
                got_w: data.len(),
                got_h: 1,
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Width in pixels (columns).
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels (rows).
    #[inline]
    pub fn height(&self) -> usize {
        self.height
    }

    /// `(width, height)`.
    #[inline]
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// All pixels, row-major.
    #[inline]
    pub fn as_slice(&self) -> &[T] {
        &self.data
    }

    /// All pixels, row-major, mutable.
    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Consumes the image, returning its pixels.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }

    /// Row `y`.
    #[inline]
    pub fn row(&self, y: usize) -> &[T] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Row `y`, mutable.
    #[inline]
    pub fn row_mut(&mut self, y: usize) -> &mut [T] {
        &mut self.data[y * self.width..(y + 1) * self.width]
    }

    /// Pixel at column `x`, row `y`.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> T {
        self.data[y * self.width + x]
    }

    /// Sets the pixel at column `x`, row `y`.
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, v: T) {
        self.data[y * self.width + x] = v;
    }

    /// Sets every pixel to `v`.
    pub fn fill(&mut self, v: T) {
        self.data.fill(v);
    }

    /// Copies `other` into `self`; both must have the same size.
    pub fn copy_from(&mut self, other: &Image<T>) -> Result<(), CoreError> {
        check_same_size("Image::copy_from", self, other)?;
        self.data.copy_from_slice(&other.data);
        Ok(())
    }

    /// Bytes held by the pixel buffer (for `scratch_bytes()` reports).
    pub fn bytes(&self) -> usize {
        self.data.capacity() * core::mem::size_of::<T>()
    }
}

/// Checks that two images have the same size.
pub fn check_same_size<A: Copy, B: Copy>(
    what: &'static str,
    a: &Image<A>,
    b: &Image<B>,
) -> Result<(), CoreError> {
    if a.size() != b.size() {
        return Err(CoreError::SizeMismatch {
            what,
            expected_w: a.width(),
            expected_h: a.height(),
            got_w: b.width(),
            got_h: b.height(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_and_pixels() {
        let mut im = Image::new(3, 2, 0u16);
        im.set(2, 1, 7);
        assert_eq!(im.row(1), &[0, 0, 7]);
        assert_eq!(im.get(2, 1), 7);
        assert!(Image::from_vec(2, 2, vec![0u8; 3]).is_err());
    }
}
