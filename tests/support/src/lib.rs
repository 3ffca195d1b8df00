//! Test support shared by the irfront crates' tests and benches.
//!
//! Only std, so that `irfront-core`, `-bundle`, `-tools`, `irfront` and the
//! integration tests can all take it as a dev-dependency without a cycle.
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
mod counting;

pub use counting::{CountingAllocator, RECORDED_SIZES};
