//! NPY writers for the OpenCV side's inputs: the calibration crate's (one copy).

pub use irfront_calib::npy::{f32_array, f64_array, u16_array};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_matches_the_2d_writer() {
        let v = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let ours = f32_array(&[2, 3], &v);
        assert_eq!(ours, irfront_calib::npy::encode_f32(2, 3, &v));
        assert_eq!((ours.len() - 24) % 64, 0, "data starts at a multiple of 64");
        let m = f64_array(&[2, 2, 2], &[0.0; 8]);
        let hl = u16::from_le_bytes([m[8], m[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(m.len(), 10 + hl + 64);
        assert!(String::from_utf8_lossy(&m[10..10 + hl]).contains("(2, 2, 2)"));
        let r1 = u16_array(&[3], &[1, 2, 3]);
        assert!(String::from_utf8_lossy(&r1).contains("(3,)"));
    }
}
