//! Counter-based random numbers: every draw is a pure function of
//! `(seed, stream, index)`.
//!
//! Hand-written instead of `rand`: a stateless hash (SplitMix64's finaliser) lets every
//! pixel of every frame draw its noise independently, so a frame renders identically
//! whatever the order of frames and however rayon splits the rows; a sequential RNG
//! would need one seeded state per row and still couple the rows to the chunking.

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

#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A 64-bit hash of `(seed, stream, a, b)`.
#[inline]
pub fn hash(seed: u64, stream: Stream, a: u64, b: u64) -> u64 {
    let mut h = mix(seed ^ 0x9e37_79b9_7f4a_7c15);
    h = mix(h ^ (stream as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    h = mix(h ^ a.wrapping_mul(0xd1b5_4a32_d192_ed03));
    mix(h ^ b.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7))
}

/// Uniform in [0, 1) from a hash.
#[inline]
pub fn unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A small sequential generator for setup code (scene layout): seeded by a hash, so
/// still a pure function of its key.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// A generator keyed by `(seed, stream, a)`.
    pub fn new(seed: u64, stream: Stream, a: u64) -> Self {
        Self {
            state: hash(seed, stream, a, 0x5eed),
        }
    }

    /// Next raw 64 bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix(self.state)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        unit(self.next_u64())
    }

    /// Uniform in [lo, hi).
    #[inline]
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box–Muller).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        normal_from(self.next_u64(), self.next_u64())
    }
}

/// A standard normal from two hashes (Box–Muller).
#[inline]
pub fn normal_from(h1: u64, h2: u64) -> f64 {
    let u1 = unit(h1).max(1e-300);
    let u2 = unit(h2);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A standard normal keyed by `(seed, stream, a, b)`.
#[inline]
pub fn normal(seed: u64, stream: Stream, a: u64, b: u64) -> f64 {
    let h = hash(seed, stream, a, b);
    normal_from(h, mix(h ^ 0xa5a5_a5a5_a5a5_a5a5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_roughly_normal() {
        assert_eq!(
            hash(3, Stream::FrameNoise, 7, 9),
            hash(3, Stream::FrameNoise, 7, 9)
        );
        assert_ne!(
            hash(3, Stream::FrameNoise, 7, 9),
            hash(3, Stream::PlateNoise, 7, 9)
        );
        let n = 20000;
        let (mut s, mut s2) = (0.0, 0.0);
        for i in 0..n {
            let x = normal(1, Stream::FrameNoise, i, 0);
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }
}
