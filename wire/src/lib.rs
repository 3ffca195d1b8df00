//! # irfront-wire
//!
//! What irfront writes and sends, in one place for both ends: the aircraft
//! (`irfront`) writes and sends it, the ground tools (`irfront-log`, `irfront-ground`)
//! read and receive it.
//!
//! - [`topics`]: the MCAP topic names (FORMAT.md, docs/mcap.md);
//! - [`foxglove`]: the Foxglove well-known messages the log carries, with their schema
//!   data;
//! - [`transport`]: the byte streams under MAVLink (a serial device, UDP datagrams).
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod foxglove;
pub mod topics;
pub mod transport;
