//! Counter-based random numbers: every draw is a pure function of
//! `(seed, stream, index)`.
//!
//! A stateless hash (SplitMix64's finaliser) lets every pixel of every frame draw its
//! noise independently, so a frame renders identically whatever the order of frames
//! and however rayon splits the rows; a sequential RNG would need one seeded state per
//! row and still couple the rows to the chunking. The generator is the workspace's one
//! copy in [`irfront_testkit::rng`]; this module names the simulator's streams and keys
//! it by them (the numbers are the ones this module produced before it moved there).

use irfront_testkit::rng::{self as kit, Generator, SplitMix64};

pub use irfront_testkit::rng::{normal_from, unit};

/// Streams: distinct purposes never share random numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Per-pixel sensor non-uniformity and bad-pixel map.
    Sensor = 1,
    /// Temporal noise of scene frames.
    FrameNoise = 2,
    /// Temporal noise of calibration plates.
    PlateNoise = 3,
    /// Per-frame vibration jitter of the pose.
    Jitter = 4,
    /// Per-burst scene (front teeth, wedges, freestream).
    Burst = 5,
    /// Flickering-pixel jumps.
    Flicker = 6,
    /// Truth sample pixel positions.
    Samples = 7,
}

/// A 64-bit hash of `(seed, stream, a, b)`.
#[inline]
pub fn hash(seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    kit::hash(seed, stream as u64, a, b)
}

/// A standard normal keyed by `(seed, stream, a, b)`.
#[inline]
pub fn normal(seed: u64, stream: Stream, a: u64, b: u64) -> f64 {
    kit::normal(seed, stream as u64, a, b)
}

/// A small sequential generator for setup code (scene layout): a [`SplitMix64`] seeded
/// by a hash, so still a pure function of its key.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// A generator keyed by `(seed, stream, a)`.
    pub fn new(seed: u64, stream: Stream, a: u64) -> Self {
        Self(SplitMix64::new(hash(seed, stream, a, 0x5eed)))
    }

    /// Next raw 64 bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        self.0.uniform()
    }

    /// Uniform in [lo, hi).
    #[inline]
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.range(lo, hi)
    }

    /// Standard normal (Box–Muller).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        self.0.normal()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Streams key distinct numbers, and the simulator's draws are testkit's for the
    /// stream's id (whose moments `irfront_testkit::rng`'s own tests check).
    #[test]
    fn streams_are_distinct_and_draws_are_testkits() {
        assert_ne!(
            hash(3, Stream::FrameNoise, 7, 9),
            hash(3, Stream::PlateNoise, 7, 9)
        );
        for i in 0..1000 {
            let s = Stream::FrameNoise;
            assert_eq!(hash(1, s, i, 2), kit::hash(1, s as u64, i, 2));
            assert_eq!(
                normal(1, s, i, 0).to_bits(),
                kit::normal(1, s as u64, i, 0).to_bits()
            );
        }
    }

    /// The numbers of the hand-written generator this module had before the move (its
    /// first draws, pinned): the simulator's renders do not change.
    #[test]
    fn same_numbers_as_before_the_move() {
        let mix = |mut z: u64| {
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        let old_hash = |seed: u64, stream: u64, a: u64, b: u64| {
            let mut h = mix(seed ^ 0x9e37_79b9_7f4a_7c15);
            h = mix(h ^ stream.wrapping_mul(0x9e37_79b9_7f4a_7c15));
            h = mix(h ^ a.wrapping_mul(0xd1b5_4a32_d192_ed03));
            mix(h ^ b.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7))
        };
        assert_eq!(hash(5, Stream::Burst, 3, 8), old_hash(5, 5, 3, 8));
        let mut state = old_hash(5, 7, 2, 0x5eed);
        let mut r = Rng::new(5, Stream::Samples, 2);
        for _ in 0..50 {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            assert_eq!(r.next_u64(), mix(state));
        }
    }
}
