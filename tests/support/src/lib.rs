//! Test support shared by the irfront crates' tests, benches and simulator.
//!
//! Only std, so that `irfront-core`, `-bundle`, `-tools`, `-sim`, `irfront` and the
//! integration tests can all take it without a cycle (core's synthetic scenes take it
//! through core's `test-utils` feature, the simulator as a normal dependency; neither is
//! in the aircraft build).
//!
//! * [`rng`]: the one copy of each seeded generator (counter-based SplitMix64 hash, and
//!   the sequential generators behind [`rng::Generator`]).
//! * [`mod@bench`]: [`bench::thread_cpu_ns`] for the plain-binary benches.
//! * [`fixtures`]: small test inputs ([`fixtures::p`], [`fixtures::ramp_u16`]).
//! * [`CountingAllocator`]: a counting global allocator.
//!
//! [`CountingAllocator`] proves that a steady-state frame loop does not allocate. Each
//! test binary declares it as its global allocator and measures around the loop:
//!
//! ```
//! use irfront_testkit::CountingAllocator;
//!
//! #[global_allocator]
//! static A: CountingAllocator = CountingAllocator::new();
//!
//! fn main() {
//!     let mut buf = Vec::with_capacity(16);
//!     let ((), n) = A.count_in_thread(|| {
//!         buf.clear();
//!         buf.extend_from_slice(&[1u8, 2, 3]);
//!     });
//!     assert_eq!(n, 0);
//!     let (v, n) = A.count_in_thread(|| vec![0u8; 64]);
//!     assert_eq!((v.len(), n), (64, 1));
//! }
//! ```

#![deny(missing_docs)]
pub mod bench;
mod counting;
pub mod fixtures;
pub mod rng;

pub use counting::{CountingAllocator, RECORDED_SIZES};
