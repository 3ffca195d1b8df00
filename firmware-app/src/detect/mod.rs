//! `irfront detect` (FORMAT.md §3): front detection and statistics on images that are
//! already on the model — a wind tunnel's perspective-corrected IR images — with a
//! pixel → x/c map (`MAP.csv`, [`XcMap`]).
//!
//! The searched part of the images (the columns inside the map's knots, the rows of
//! `--rows`) becomes the grid of a synthesised rig ([`rig`]) so the project's own
//! [`FrontDetector`](irfront_core::front::FrontDetector),
//! [`FrameStats`](irfront_core::stats::FrameStats) and
//! [`BurstStats`](irfront_core::stats::BurstStats) run unchanged ([`burst`]); each front
//! point's x/c comes from the map. The images of one call are one burst (burst 1).
//! Grey levels replace the %-variation image: the detector equalises its input, so only
//! their order matters; the laminar side is taken to be the brighter (warmer) one, as on
//! a heated model, unless `--laminar dark` says otherwise. `docs/detect.md` has the details and the measured accuracy.

pub mod burst;
pub mod csv;
pub mod error;
pub mod rig;
pub mod xc_map;

pub use burst::{
    DEFAULT_ANGLES_DEG, DEFAULT_LOWPASS_SIGMA_PX, DETECT_BURST, DetectOptions, DetectReport,
    Laminar, detect,
};
pub use csv::DETECT_FRONTS_HEADER;
pub use error::DetectError;
pub use xc_map::XcMap;

use crate::RuntimeError;

/// `irfront detect`: [`detect`], then the CSVs asked for.
pub fn run(opts: &DetectOptions) -> Result<DetectReport, RuntimeError> {
    let report = detect(opts)?;
    if let Some(p) = &opts.summary {
        csv::write_summary(p, &report)?;
    }
    if let Some(p) = &opts.fronts {
        csv::write_fronts(p, &report)?;
    }
    Ok(report)
}

/// Parses `--rows R0:R1` (rows R0..R1−1, zero-based, R0 < R1).
pub fn parse_rows(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("expected R0:R1 with R0 < R1 (rows R0..R1-1), got {s:?}");
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let r0: usize = a.trim().parse().map_err(|_| bad())?;
    let r1: usize = b.trim().parse().map_err(|_| bad())?;
    if r0 >= r1 {
        return Err(bad());
    }
    Ok((r0, r1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_parse() {
        assert_eq!(parse_rows("100:560"), Ok((100, 560)));
        assert_eq!(parse_rows(" 0 : 8"), Ok((0, 8)));
        for bad in ["100", "5:5", "9:3", "a:4", "-1:4", "1:2:3", ""] {
            assert!(parse_rows(bad).is_err(), "{bad}");
        }
    }
}
