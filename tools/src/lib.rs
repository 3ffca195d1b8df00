//! # irfront-tools
//!
//! The truth-rendering simulator and ground tools.
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod bench;
pub mod ground;
pub mod log;
pub mod preview;
pub mod sim;
