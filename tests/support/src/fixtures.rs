//! Small fixtures for the tests' inputs and error messages.

use std::path::Path;

/// `name` as a [`Path`]: the file name a reader is told it is reading, which its error
/// messages start with (`p("frames/x.pgm")`).
pub fn p(name: &str) -> &Path {
    Path::new(name)
}

/// `w × h` row-major 16-bit samples, both bytes spread over their range (Knuth's
/// multiplicative hash of the index, top 16 bits): a round trip through an encoder that
/// swapped bytes, dropped a row or shifted a column reads back different. Core's
/// `Image` is not visible here (core depends on this crate): bundle's tests wrap it
/// as `test_image::ramp`.
pub fn ramp_u16(w: usize, h: usize) -> Vec<u16> {
    (0..w * h)
        .map(|i| ((i as u32).wrapping_mul(2_654_435_761) >> 16) as u16)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_varies_in_both_bytes() {
        let r = ramp_u16(16, 4);
        assert_eq!(r.len(), 64);
        let hi: std::collections::HashSet<u16> = r.iter().map(|v| v >> 8).collect();
        let lo: std::collections::HashSet<u16> = r.iter().map(|v| v & 0xff).collect();
        assert!(hi.len() > 32 && lo.len() > 32, "{} {}", hi.len(), lo.len());
        assert_eq!(p("a/b.pgm"), Path::new("a/b.pgm"));
    }
}
