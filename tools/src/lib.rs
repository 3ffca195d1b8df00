//! # irfront-tools
//!
//! The ground tools (`irfront-log`, `irfront-ground`), the `irfront-sim` command and
//! the bench harness (`irfront-bench`). None of it flies: the aircraft binary `irfront`
//! does not depend on this crate.
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod bench;
pub mod ground;
pub mod log;
pub mod preview;

/// The simulator, its own crate (`irfront-sim`); re-exported for the bench, the
/// `irfront-sim` command and tests written against `irfront_tools::sim`.
pub use irfront_sim as sim;
