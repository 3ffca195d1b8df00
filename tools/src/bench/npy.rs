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
        let r3 = f64_array(&[1, 2, 3], &[0.0; 6]);
        assert!(
            std::str::from_utf8(&r3[10..60])
                .unwrap()
                .contains("(1, 2, 3)")
        );
        let r1 = u16_array(&[3], &[1, 2, 3]);
        assert!(std::str::from_utf8(&r1[10..60]).unwrap().contains("(3,)"));
    }
}
