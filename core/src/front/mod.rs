//! Front detection (paper §6).
