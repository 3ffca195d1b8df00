//! # irfront-tools
//!
//! The truth-rendering simulator and ground tools.
#![deny(missing_docs)]

pub mod preview;
pub mod sim;
