//! NPY v1.0 writers for the OpenCV side's inputs (`f4`, `f8`, `u2`, any rank).
//! `irfront_calib::npy` covers only 2-D `f4`/`u1`; the map needs rank 3, the corners
//! `f8` and the raw frame `u2`, and the format is a dozen lines.

/// Encodes a little-endian NPY v1.0 array of `shape` from `descr` (`<f4`, `<f8`, `<u2`)
/// and its raw little-endian element bytes.
pub fn encode(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_txt = if shape.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // magic (6) + version (2) + length (2) + dict + '\n' is a multiple of 64.
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.extend_from_slice(data);
    out
}

/// `f32` values as an NPY of `shape`.
pub fn f32_array(shape: &[usize], v: &[f32]) -> Vec<u8> {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    encode("<f4", shape, &bytes)
}

/// `f64` values as an NPY of `shape`.
pub fn f64_array(shape: &[usize], v: &[f64]) -> Vec<u8> {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    encode("<f8", shape, &bytes)
}

/// `u16` values as an NPY of `shape`.
pub fn u16_array(shape: &[usize], v: &[u16]) -> Vec<u8> {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    encode("<u2", shape, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_matches_calib_writer() {
        let v = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let ours = f32_array(&[2, 3], &v);
        assert_eq!(ours, irfront_calib::npy::encode_f32(2, 3, &v));
        let m = f64_array(&[2, 2, 2], &[0.0; 8]);
        let hl = u16::from_le_bytes([m[8], m[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(m.len(), 10 + hl + 64);
        assert!(String::from_utf8_lossy(&m[10..10 + hl]).contains("(2, 2, 2)"));
    }
}
