//! The tests' image: one copy of the 16-bit ramp the codec round trips use.
//!
//! The samples are `irfront_testkit::fixtures::ramp_u16`'s; the `Image` wrapper lives
//! here because irfront-testkit cannot see core's `Image` (core depends on it).

use irfront_core::Image;
use irfront_testkit::fixtures::ramp_u16;

/// A `w × h` image whose samples vary in both bytes ([`ramp_u16`]).
pub(crate) fn ramp(w: usize, h: usize) -> Image<u16> {
    Image::from_vec(w, h, ramp_u16(w, h)).expect("w × h samples")
}
