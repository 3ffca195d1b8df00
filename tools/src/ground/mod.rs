//! `irfront-ground`: the ground crew's live receiver (FORMAT.md §3–4).
//!
//! A reader thread ([`link`]) owns the telemetry radio (serial) or UDP socket, reopens
//! it when it drops and parses MAVLink 2 with the `mavlink` crate (frames with a bad
//! CRC, garbage and cut frames are skipped by the parser). Its events feed the
//! [`state::GroundState`]: per-burst groups ([`group`]) assembled from the
//! `NAMED_VALUE_FLOAT`s of one `time_boot_ms`, warnings, heartbeat age and packets lost
//! from the sequence numbers. Each completed burst is appended to the CSV ([`csv`]);
//! the terminal view ([`ui`]) draws the state with ratatui.

pub mod ask;
pub mod csv;
pub mod group;
pub mod link;
pub mod resend;
pub mod state;
pub mod ui;
