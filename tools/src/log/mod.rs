//! `irfront-log`: the engineers' tools over a flight's MCAP logs (FORMAT.md §3):
//! `info`, `summary --csv`, `export`, `plot`, `recover`. The logs are read front to
//! back ([`read`]), so files cut short by a power loss read up to their last complete
//! chunk; logs written before a topic existed give a clear message where it is needed.

pub mod error;
pub mod export;
pub mod guard;
/// The Foxglove message types (one copy, shared with the aircraft).
pub use irfront_wire::foxglove;
pub mod info;
pub mod plot;
pub mod progress;
pub mod read;
pub mod records;
pub mod recover;

pub use error::LogError;
