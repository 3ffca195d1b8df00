//! # irfront (runtime library)
//!
//! The on-aircraft runtime around [`irfront_core::pipeline::Pipeline`]: frame sources
//! (replay, simulator (feature `sim`), test pattern, Aravis and V4L2 behind features), the fixed ring of
//! frame slots between the acquisition, processing and writer threads, the sinks (MCAP
//! log, FORMAT.md §3 CSVs, MAVLink telemetry) and the flight configuration.
//!
//! Threads and memory (see [`runtime`]):
//!
//! ```text
//! acquisition ──Slot──▶ processing (Pipeline) ──FrameRecord/BurstRecord──▶ writer
//!      ▲   (free slots)        │   ▲        (free records)                  │
//!      └───────────────────────┘   └─────────────────────────────────────────┘
//! ```
//!
//! Every slot and record is allocated once at start; the channels are bounded; the
//! steady-state frame loop does not allocate (checked by `tests/no_alloc.rs`).
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod app;
pub mod burst;
pub mod cli;
pub mod config;
pub mod csv_out;
#[cfg(feature = "sim")]
pub mod demo;
pub mod detect;
pub mod diagnostics;
pub mod error;
pub mod malloc;
pub mod mcap_log;
pub mod processor;
pub mod records;
pub mod rig_io;
pub mod runtime;
pub mod sink;
pub mod source;
pub mod telemetry;
pub mod threads;

pub use error::RuntimeError;
