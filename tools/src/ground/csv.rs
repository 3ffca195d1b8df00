//! The receiver's CSV (FORMAT.md §3): one row per burst,
//! `burst,dominant_xc,uncertainty_xc,cnr,wedges,span_lost,time_boot_ms,received_unix_s`.
//! Numbers are the 32-bit floats the aircraft sent, in Rust's shortest round-trip form
//! (they parse back to the same bits); a value lost on the link is an empty cell, one the
//! aircraft sent as NaN is `NaN`. The file is appended to (header only when new) and
//! flushed after every row.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::group::BurstRow;

/// The header.
pub const HEADER: &str =
    "burst,dominant_xc,uncertainty_xc,cnr,wedges,span_lost,time_boot_ms,received_unix_s";

/// The CSV file.
#[derive(Debug)]
pub struct BurstCsv {
    path: PathBuf,
    w: BufWriter<File>,
}

fn cell(v: Option<f32>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// One row's text (without the newline).
pub fn row(r: &BurstRow, received_unix_s: f64) -> String {
    format!(
        "{},{},{},{},{},{},{},{:.3}",
        r.burst,
        r.dominant_xc,
        cell(r.uncertainty_xc),
        cell(r.cnr),
        cell(r.wedges),
        cell(r.span_lost),
        r.time_boot_ms,
        received_unix_s
    )
}

impl BurstCsv {
    /// Opens `path` for appending; writes the header if the file is new or empty.
    pub fn open(path: &Path) -> std::io::Result<Self> {
        let f = OpenOptions::new().create(true).append(true).open(path)?;
        let empty = f.metadata()?.len() == 0;
        let mut w = BufWriter::new(f);
        if empty {
            writeln!(w, "{HEADER}")?;
            w.flush()?;
        }
        Ok(Self {
            path: path.into(),
            w,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one burst and flushes.
    pub fn append(&mut self, r: &BurstRow, received_unix_s: f64) -> std::io::Result<()> {
        writeln!(self.w, "{}", row(r, received_unix_s))?;
        self.w.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_the_floats_and_mark_lost_values_empty() {
        let r = BurstRow {
            burst: 4,
            dominant_xc: 0.354_912_3,
            uncertainty_xc: Some(0.000_4),
            cnr: Some(f32::NAN),
            wedges: None,
            span_lost: Some(0.0),
            time_boot_ms: 12_345,
        };
        let t = row(&r, 1.5);
        assert_eq!(t, "4,0.3549123,0.0004,NaN,,0,12345,1.500");
        let xc: f32 = t.split(',').nth(1).unwrap().parse().unwrap();
        assert_eq!(xc.to_bits(), 0.354_912_3f32.to_bits());
    }

    #[test]
    fn header_once_then_appends() {
        let p = std::env::temp_dir().join(format!("irfront-ground-csv-{}.csv", std::process::id()));
        let _ = std::fs::remove_file(&p);
        let r = BurstRow {
            burst: 1,
            dominant_xc: 0.3,
            uncertainty_xc: None,
            cnr: None,
            wedges: None,
            span_lost: None,
            time_boot_ms: 1,
        };
        BurstCsv::open(&p).unwrap().append(&r, 0.0).unwrap();
        BurstCsv::open(&p).unwrap().append(&r, 0.0).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 3);
        assert_eq!(text.lines().next(), Some(HEADER));
        let _ = std::fs::remove_file(&p);
    }
}
