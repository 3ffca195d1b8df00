//! NPY v1.0 arrays, written and read by hand (the format is a magic, a little-endian
//! header length and a Python-dict header; see numpy's `format.py`). Only what the
//! calibration reads: 2-D C-order `<f4` and `|u1`; written also `<f8` and `<u2` of any
//! rank (the bench's inputs for the OpenCV side).

/// The element types used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    /// Little-endian f32, `'<f4'`.
    F4,
    /// Bytes, `'|u1'`.
    U1,
}

impl Dtype {
    fn descr(self) -> &'static str {
        match self {
            Dtype::F4 => "<f4",
            Dtype::U1 => "|u1",
        }
    }
    fn size(self) -> usize {
        match self {
            Dtype::F4 => 4,
            Dtype::U1 => 1,
        }
    }
}

const MAGIC: &[u8] = b"\x93NUMPY";

/// The NPY v1.0 header of a C-order array of `descr` (`<f4`, `<f8`, `<u2`, `|u1`) and
/// `shape` (any rank), padded so the data starts at a multiple of 64 bytes.
pub fn header_of(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_txt = if shape.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // Pad with spaces so magic + version + length + header (ending '\n') is a multiple of 64.
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

fn header(dtype: Dtype, h: usize, w: usize) -> Vec<u8> {
    header_of(dtype.descr(), &[h, w])
}

/// `f32` values as a `<f4` array of `shape`.
pub fn f32_array(shape: &[usize], v: &[f32]) -> Vec<u8> {
    let mut out = header_of("<f4", shape);
    out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    out
}

/// `f64` values as a `<f8` array of `shape`.
pub fn f64_array(shape: &[usize], v: &[f64]) -> Vec<u8> {
    let mut out = header_of("<f8", shape);
    out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    out
}

/// `u16` values as a `<u2` array of `shape`.
pub fn u16_array(shape: &[usize], v: &[u16]) -> Vec<u8> {
    let mut out = header_of("<u2", shape);
    out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    out
}

/// An `h × w` `<f4` array.
pub fn encode_f32(h: usize, w: usize, data: &[f32]) -> Vec<u8> {
    let mut out = header(Dtype::F4, h, w);
    out.reserve(data.len() * 4);
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// An `h × w` `|u1` array.
pub fn encode_u8(h: usize, w: usize, data: &[u8]) -> Vec<u8> {
    let mut out = header(Dtype::U1, h, w);
    out.extend_from_slice(data);
    out
}

/// A decoded array: element type, `(height, width)`, and its data bytes.
pub type Decoded<'a> = (Dtype, (usize, usize), &'a [u8]);

/// Parses the header: `(dtype, (h, w), data)`.
pub fn decode(bytes: &[u8]) -> Result<Decoded<'_>, String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("not an NPY file (bad magic)".into());
    }
    if bytes[6] != 1 {
        return Err(format!(
            "NPY version {}.{} (only 1.0 is read)",
            bytes[6], bytes[7]
        ));
    }
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let dict = bytes
        .get(10..10 + hlen)
        .and_then(|d| std::str::from_utf8(d).ok())
        .ok_or("truncated or non-UTF-8 NPY header")?;
    let field = |key: &str| -> Result<&str, String> {
        let k = format!("'{key}':");
        let at = dict.find(&k).ok_or(format!("header lacks {key}"))? + k.len();
        Ok(dict[at..].trim_start())
    };
    let descr = field("descr")?;
    let dtype = if descr.starts_with("'<f4'") {
        Dtype::F4
    } else if descr.starts_with("'|u1'") || descr.starts_with("'u1'") {
        Dtype::U1
    } else {
        return Err(format!(
            "unsupported dtype {}",
            &descr[..descr.len().min(8)]
        ));
    };
    if !field("fortran_order")?.starts_with("False") {
        return Err("Fortran-order arrays are not read".into());
    }
    let shape = field("shape")?;
    let close = shape.find(')').ok_or("bad shape")?;
    let dims: Vec<usize> = shape[1..close]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|e| format!("bad shape: {e}")))
        .collect::<Result<_, _>>()?;
    let [h, w] = dims[..] else {
        return Err(format!("expected a 2-D array, got shape {dims:?}"));
    };
    let data = &bytes[10 + hlen..];
    if data.len() != h * w * dtype.size() {
        return Err(format!(
            "{} data bytes for a {h}×{w} {} array",
            data.len(),
            dtype.descr()
        ));
    }
    Ok((dtype, (h, w), data))
}

/// The f32 values of an `<f4` array's data.
pub fn f32_values(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_header_alignment() {
        let v = [1.5f32, -2.0, 3.25, 0.0, 7.0, 8.0];
        let b = encode_f32(2, 3, &v);
        assert_eq!((10 + u16::from_le_bytes([b[8], b[9]]) as usize) % 64, 0);
        let (d, shape, data) = decode(&b).unwrap();
        assert_eq!((d, shape), (Dtype::F4, (2, 3)));
        assert_eq!(f32_values(data), v);
        let b = encode_u8(1, 2, &[3, 4]);
        assert_eq!(decode(&b).unwrap(), (Dtype::U1, (1, 2), &[3u8, 4][..]));
        assert!(decode(&b[..b.len() - 1]).is_err());
        assert!(decode(b"hello").is_err());
    }
}
