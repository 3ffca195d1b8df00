//! The MCAP topics of an irfront log (docs/mcap.md).

/// Topic of the per-frame front.
pub const TOPIC_FRONT: &str = "/irfront/front";
/// Topic of the per-frame pose and fiducial corners.
pub const TOPIC_POSE: &str = "/irfront/pose";
/// Topic of the per-burst summary.
pub const TOPIC_SUMMARY: &str = "/irfront/burst/summary";
/// Topic of the burst-averaged % variation image (`foxglove.RawImage`, 32FC1).
pub const TOPIC_AVERAGE: &str = "/irfront/burst/average";
/// Topic of the super-resolved burst average (`foxglove.RawImage`, 32FC1, on the grid
/// refined by `[processing] superres_factor`; only when that is on).
pub const TOPIC_SUPERRES: &str = "/irfront/burst/superres";
/// Topic of the human-readable burst image (`foxglove.CompressedImage`, PNG).
pub const TOPIC_HUMAN: &str = "/irfront/burst/image";
/// Topic of the burst's median front.
pub const TOPIC_BURST_FRONT: &str = "/irfront/burst/front";
/// Topic of the burst's transition PDF.
pub const TOPIC_BURST_PDF: &str = "/irfront/burst/pdf";
/// Topic of the run counters.
pub const TOPIC_DIAGNOSTICS: &str = "/irfront/diagnostics";
/// Topic of log lines (`foxglove.Log`).
pub const TOPIC_LOG: &str = "/irfront/log";
