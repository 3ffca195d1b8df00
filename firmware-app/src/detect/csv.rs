//! The CSVs of `irfront detect` (FORMAT.md §3): `summary.csv` written by the replay's
//! own [`CsvSink`] (one row, burst 1, every column of [`SUMMARY_HEADER`]) and
//! `fronts.csv`, header [`DETECT_FRONTS_HEADER`]: `frame` is the image's zero-based
//! position on the command line, `row` the image row, `x_px` the front's column
//! position in image pixels (sub-pixel), `xc` its chord fraction through `MAP.csv`;
//! valid points only, at most one per image and row.
//!
//! [`SUMMARY_HEADER`]: crate::csv_out::SUMMARY_HEADER

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use irfront_core::grid::Grid;

use super::DetectReport;
use crate::RuntimeError;
use crate::csv_out::{CsvPaths, CsvSink};
use crate::records::BurstRecord;
use crate::sink::RecordSink;

/// Header of `irfront detect`'s `fronts.csv`.
pub const DETECT_FRONTS_HEADER: &str = "frame,row,x_px,xc";

/// Writes `summary.csv` (one row: the report's burst).
pub fn write_summary(path: &Path, report: &DetectReport) -> Result<(), RuntimeError> {
    // The record's images are not written; a minimal grid keeps them small.
    let grid = Grid {
        x_min: 0.0,
        z_max: 0.0,
        pitch: 1.0,
        width: 1,
        height: 1,
    };
    let mut sink = CsvSink::create(
        &CsvPaths {
            summary: Some(path.to_path_buf()),
            ..CsvPaths::default()
        },
        grid,
    )?;
    let mut rec = BurstRecord::new(&grid);
    rec.summary.clone_from(&report.summary);
    sink.burst(&rec)?;
    sink.finish()
}

/// Writes `fronts.csv`.
pub fn write_fronts(path: &Path, report: &DetectReport) -> Result<(), RuntimeError> {
    let io = |e| RuntimeError::io(path, e);
    let mut w = BufWriter::new(File::create(path).map_err(io)?);
    writeln!(w, "{DETECT_FRONTS_HEADER}").map_err(io)?;
    let r0 = report.window.r0;
    for (frame, front) in report.fronts.iter().enumerate() {
        for (i, (&x, &xc)) in front.x_mm.iter().zip(&front.xc).enumerate() {
            if x.is_finite() && xc.is_finite() {
                writeln!(w, "{frame},{},{x},{xc}", r0 + i).map_err(io)?;
            }
        }
    }
    w.flush().map_err(io)
}
