//! Seeded pseudo-random numbers for the tests, the benches and the simulator: the one
//! copy of each generator the workspace uses.
//!
//! Hand-written instead of `rand` (std only, so every crate can take this crate, and the
//! numbers never change under a dependency update). Two kinds:
//!
//! * **Counter-based**: [`hash`] of `(seed, stream, a, b)` through SplitMix64's
//!   finaliser ([`splitmix64`]). Every draw is a pure function of its key, so the
//!   simulator's pixels draw their noise independently and a frame renders identically
//!   whatever the order of frames and however rayon splits the rows.
//! * **Sequential** generators behind one trait, [`Generator`] (uniform, range, normal,
//!   index helpers over `next_u64`):
//!   - [`SplitMix64`]: the default for new code (a Weyl sequence through
//!     [`splitmix64`]; the simulator's setup code, the bundle property tests, the
//!     fiducial scene's noise).
//!   - [`Fmix64Weyl`]: the same structure through MurmurHash3's finaliser ([`fmix64`];
//!     the synthetic front field).
//!   - [`Lcg`]: Knuth's MMIX linear congruential generator (resample, burst and
//!     detection test data).
//!   - [`XorShift64`]: Marsaglia's 13/7/17 xorshift (kernel, front-selection, motion and
//!     statistics test data; calib's synthetic chessboards and calibration tests).
//!   - [`XorShift64Star`]: Vigna's xorshift64* (the pose tests).
//!
//!   The older generators are kept, not replaced by [`SplitMix64`], because tests are
//!   tuned on their exact numbers (the generators' own tests pin them to the inline
//!   forms they replaced). None is cryptographic; all are for test data only.
//!
//! ```
//! use irfront_testkit::rng::{Generator, SplitMix64, hash, unit};
//!
//! let mut rng = SplitMix64::new(7);
//! let x = rng.range(-1.0, 1.0);
//! assert!((-1.0..1.0).contains(&x));
//! assert!(rng.below(10) < 10);
//! // Counter-based: the same key gives the same number, in any order.
//! assert_eq!(unit(hash(1, 2, 3, 4)), unit(hash(1, 2, 3, 4)));
//! ```

/// 2⁶⁴ / φ, odd: the Weyl increment of [`SplitMix64`] and [`Fmix64Weyl`].
pub const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// SplitMix64's output function (Stafford's "Mix13" variant of MurmurHash3's
/// finaliser): a bijective 64-bit mix.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// MurmurHash3's 64-bit finaliser `fmix64`: a bijective 64-bit mix.
#[inline]
pub fn fmix64(mut x: u64) -> u64 {
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    x ^ (x >> 33)
}

/// A 64-bit hash of `(seed, stream, a, b)` (counter-based draws: distinct `stream`s
/// for distinct purposes never share numbers).
#[inline]
pub fn hash(seed: u64, stream: u64, a: u64, b: u64) -> u64 {
    let mut h = splitmix64(seed ^ GOLDEN_GAMMA);
    h = splitmix64(h ^ stream.wrapping_mul(GOLDEN_GAMMA));
    h = splitmix64(h ^ a.wrapping_mul(0xd1b5_4a32_d192_ed03));
    splitmix64(h ^ b.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7))
}

/// Uniform in [0, 1) from the top 53 bits of `h`.
#[inline]
pub fn unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform in [0, 1) as `f32`, from the top 24 bits of `h`.
#[inline]
pub fn unit_f32(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// A standard normal from two 64-bit draws (Box–Muller, cosine branch; the first draw
/// is clamped away from 0).
#[inline]
pub fn normal_from(h1: u64, h2: u64) -> f64 {
    let u1 = unit(h1).max(1e-300);
    let u2 = unit(h2);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A standard normal keyed by `(seed, stream, a, b)` (counter-based).
#[inline]
pub fn normal(seed: u64, stream: u64, a: u64, b: u64) -> f64 {
    let h = hash(seed, stream, a, b);
    normal_from(h, splitmix64(h ^ 0xa5a5_a5a5_a5a5_a5a5))
}

/// A sequential generator: [`Generator::next_u64`] plus helpers built on it, the same
/// for every generator.
pub trait Generator {
    /// Next raw 64 bits.
    fn next_u64(&mut self) -> u64;

    /// Uniform in [0, 1) (top 53 bits, [`unit()`]).
    #[inline]
    fn uniform(&mut self) -> f64 {
        unit(self.next_u64())
    }

    /// Uniform in [0, 1) as `f32` (top 24 bits, [`unit_f32`]).
    #[inline]
    fn uniform_f32(&mut self) -> f32 {
        unit_f32(self.next_u64())
    }

    /// Uniform in [lo, hi) (`lo + (hi − lo) · uniform`).
    #[inline]
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box–Muller over two draws, [`normal_from`]).
    #[inline]
    fn normal(&mut self) -> f64 {
        let h1 = self.next_u64();
        normal_from(h1, self.next_u64())
    }

    /// An index in `0..n` (`⌊uniform · n⌋`; `n` must be positive).
    #[inline]
    fn below(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n - 1)
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a Weyl sequence (`+`[`GOLDEN_GAMMA`])
/// through [`splitmix64`]. Any seed, including 0.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose state starts at `seed` (the first draw is
    /// `splitmix64(seed + GOLDEN_GAMMA)`).
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }
}

impl Generator for SplitMix64 {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        splitmix64(self.state)
    }
}

/// A Weyl sequence (`+`[`GOLDEN_GAMMA`]) through MurmurHash3's [`fmix64`]: SplitMix64's
/// structure with the older finaliser. Any seed.
#[derive(Debug, Clone)]
pub struct Fmix64Weyl {
    state: u64,
}

impl Fmix64Weyl {
    /// A generator whose state starts at `seed` (the first draw is
    /// `fmix64(seed + GOLDEN_GAMMA)`).
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }
}

impl Generator for Fmix64Weyl {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        fmix64(self.state)
    }
}

/// Knuth's MMIX linear congruential generator, `s ← 6364136223846793005 · s +
/// 1442695040888963407 (mod 2⁶⁴)`, returning the new state. Its low bits are weak: use
/// the top bits ([`Generator::uniform`], [`Generator::uniform_f32`], or a right shift).
/// Any seed.
#[derive(Debug, Clone)]
pub struct Lcg {
    state: u64,
}

impl Lcg {
    /// A generator whose state starts at `seed` (the first draw is one step from it).
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }
}

impl Generator for Lcg {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self
            .state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        self.state
    }
}

/// Marsaglia's xorshift64 with shifts 13, 7, 17, returning the new state. The seed must
/// be non-zero (0 is a fixed point).
#[derive(Debug, Clone)]
pub struct XorShift64 {
    state: u64,
}

impl XorShift64 {
    /// A generator whose state starts at `seed` (non-zero).
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }
}

impl Generator for XorShift64 {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state ^= self.state << 13;
        self.state ^= self.state >> 7;
        self.state ^= self.state << 17;
        self.state
    }
}

/// Vigna's xorshift64* (shifts 12, 25, 27, output multiplied by
/// `0x2545F4914F6CDD1D`). Any seed: the state starts at `seed · GOLDEN_GAMMA | 1`.
#[derive(Debug, Clone)]
pub struct XorShift64Star {
    state: u64,
}

impl XorShift64Star {
    /// A generator keyed by `seed` (state `seed · GOLDEN_GAMMA | 1`, never 0).
    pub const fn new(seed: u64) -> Self {
        Self {
            state: seed.wrapping_mul(GOLDEN_GAMMA) | 1,
        }
    }
}

impl Generator for XorShift64Star {
    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        self.state.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The first draws of each generator, against the inline form it replaced in the
    /// workspace's tests (same numbers, so the tuned tests see the same data).
    #[test]
    fn generators_match_the_inline_forms_they_replaced() {
        // SplitMix64 (bundle props, fiducial synth, the simulator's Rng).
        let mut s = 1u64;
        let mut g = SplitMix64::new(1);
        for _ in 0..100 {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            assert_eq!(g.next_u64(), z ^ (z >> 31));
        }
        // The MMIX LCG (lanczos, burst average, detect, model image tests).
        let mut s = 12345u64;
        let mut g = Lcg::new(12345);
        for _ in 0..100 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let want = (s >> 40) as f32 / (1u64 << 24) as f32;
            assert_eq!(g.uniform_f32().to_bits(), want.to_bits());
        }
        // xorshift64 13/7/17 (kernels, select, motion, quality tests).
        let mut s = 99u64;
        let mut g = XorShift64::new(99);
        for _ in 0..100 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let want = (s >> 11) as f64 / (1u64 << 53) as f64;
            assert_eq!(g.uniform().to_bits(), want.to_bits());
        }
        // xorshift64* with Box–Muller normals and indices (pose tests).
        let mut s = 7u64.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut uni = || {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut g = XorShift64Star::new(7);
        for k in 1..100 {
            let u = uni().max(1e-300);
            let v = uni();
            let want = (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos();
            assert_eq!(g.normal().to_bits(), want.to_bits());
            let want = ((uni() * k as f64) as usize).min(k - 1);
            assert_eq!(g.below(k), want);
        }
        // fmix64 over a Weyl sequence (front synth), Box–Muller.
        let f = |mut x: u64| {
            x ^= x >> 33;
            x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
            x ^= x >> 33;
            x = x.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
            x ^= x >> 33;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut s = 11u64.wrapping_add(0x1234_5678);
        let mut g = Fmix64Weyl::new(11u64.wrapping_add(0x1234_5678));
        for _ in 0..100 {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let u1 = f(s).max(1e-300);
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let u2 = f(s);
            let want = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
            assert_eq!(g.normal().to_bits(), want.to_bits());
        }
    }

    #[test]
    fn counter_based_is_deterministic_and_roughly_normal() {
        assert_eq!(hash(3, 2, 7, 9), hash(3, 2, 7, 9));
        assert_ne!(hash(3, 2, 7, 9), hash(3, 3, 7, 9));
        let n = 20000;
        let (mut s, mut s2) = (0.0, 0.0);
        for i in 0..n {
            let x = normal(1, 2, i, 0);
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn helpers_stay_in_range() {
        let mut g = SplitMix64::new(0);
        for n in 1..200 {
            assert!(g.below(n) < n);
            let x = g.range(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&x));
            let u = g.uniform_f32();
            assert!((0.0..1.0).contains(&u));
        }
        let below_half = (0..1000).filter(|_| g.uniform() < 0.5).count();
        assert!((400..600).contains(&below_half), "{below_half}");
    }
}
