//! `frames.csv` (FORMAT.md §2): header `file,t_s,burst,freestream_c`, one row per frame
//! in acquisition order.
//!
//! Beyond the field syntax, the reader checks what "in acquisition order" implies:
//! `t_s` never decreases, and the frames of one burst are contiguous (a burst number
//! does not come back after another burst started).

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;

use crate::csv;
use crate::error::BundleError;

/// The `frames.csv` header.
pub const FRAMES_HEADER: [&str; 4] = ["file", "t_s", "burst", "freestream_c"];

/// One row of `frames.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRow {
    /// Path relative to the bundle.
    pub file: String,
    /// Acquisition time, s.
    pub t_s: f64,
    /// Burst number.
    pub burst: i64,
    /// Freestream probe temperature, °C.
    pub freestream_c: f64,
}

/// Parses `frames.csv` text; each row comes with its 1-based line number. `path` is only
/// used in error messages.
pub fn parse_frames_csv(text: &str, path: &Path) -> Result<Vec<(usize, FrameRow)>, BundleError> {
    let rows = csv::parse(text, path, FRAMES_HEADER)?;
    let mut out: Vec<(usize, FrameRow)> = Vec::with_capacity(rows.len());
    // Bursts started so far: a new burst number must not be one of them.
    let mut seen_bursts: HashSet<i64> = HashSet::new();
    for (line, [file, t_s, burst, freestream_c]) in rows {
        let row = FrameRow {
            file: csv::relative_file(file, path, line, "file")?,
            t_s: csv::number(t_s, path, line, "t_s")?,
            burst: csv::integer(burst, path, line, "burst")?,
            freestream_c: csv::number(freestream_c, path, line, "freestream_c")?,
        };
        if let Some((_, prev)) = out.last() {
            if row.t_s < prev.t_s {
                return Err(BundleError::CsvField {
                    path: path.to_path_buf(),
                    line,
                    field: "t_s",
                    reason: format!(
                        "{} is earlier than the previous row's {} (rows must be in acquisition order)",
                        row.t_s, prev.t_s
                    ),
                });
            }
            if row.burst != prev.burst && !seen_bursts.insert(row.burst) {
                return Err(BundleError::CsvField {
                    path: path.to_path_buf(),
                    line,
                    field: "burst",
                    reason: format!(
                        "burst {} comes back after burst {} (the frames of a burst must be contiguous)",
                        row.burst, prev.burst
                    ),
                });
            }
        }
        if out.is_empty() {
            seen_bursts.insert(row.burst);
        }
        out.push((line, row));
    }
    Ok(out)
}

/// Reads `frames.csv`.
pub fn read_frames_csv(path: &Path) -> Result<Vec<FrameRow>, BundleError> {
    Ok(read_frames_named(path, path)?
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}

/// Reads `fs_path`, naming it `shown` in errors.
pub(crate) fn read_frames_named(
    fs_path: &Path,
    shown: &Path,
) -> Result<Vec<(usize, FrameRow)>, BundleError> {
    parse_frames_csv(&csv::read_text(fs_path, shown)?, shown)
}

/// The text of a `frames.csv` holding `rows`; `path` is only used in error messages.
/// Numbers are written so that they read back exactly.
pub fn frames_csv_text(rows: &[FrameRow], path: &Path) -> Result<String, BundleError> {
    let mut s = FRAMES_HEADER.join(",");
    s.push('\n');
    for (i, r) in rows.iter().enumerate() {
        csv::check_writable_file(&r.file, path, i)?;
        csv::check_writable_number(r.t_s, "t_s", path, i)?;
        csv::check_writable_number(r.freestream_c, "freestream_c", path, i)?;
        // Writing into a String cannot fail.
        let _ = writeln!(s, "{},{},{},{}", r.file, r.t_s, r.burst, r.freestream_c);
    }
    Ok(s)
}

/// Writes `frames.csv`.
pub fn write_frames_csv(path: &Path, rows: &[FrameRow]) -> Result<(), BundleError> {
    csv::write_text(path, &frames_csv_text(rows, path)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_dir::TestDir;
    use irfront_testkit::fixtures::p;

    fn err(text: &str) -> String {
        let e = parse_frames_csv(text, p("frames.csv"))
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n'), "{e}");
        e
    }

    pub(crate) fn rows() -> Vec<FrameRow> {
        (0..6)
            .map(|i| FrameRow {
                file: format!("frames/f{i:04}.pgm"),
                t_s: 0.1 * i as f64 + 1e-9,
                burst: i as i64 / 3 - 1,
                freestream_c: -21.35 + 0.01 * i as f64,
            })
            .collect()
    }

    #[test]
    fn round_trip() {
        let dir = TestDir::new("frames_csv");
        let path = dir.path().join("frames.csv");
        write_frames_csv(&path, &rows()).unwrap();
        assert_eq!(read_frames_csv(&path).unwrap(), rows());
    }

    #[test]
    fn reads_the_format_example_shape() {
        let text = "file,t_s,burst,freestream_c\r\nframes/a.pgm, 0.0 ,0,-20.5\r\nframes/b.pgm,0.04,0,-20\r\n";
        let r = parse_frames_csv(text, p("frames.csv")).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].0, 3);
        assert_eq!(r[1].1.freestream_c, -20.0);
    }

    #[test]
    fn bad_number_names_line_and_field() {
        let text =
            "file,t_s,burst,freestream_c\na,0,0,1\nb,0,0,1\nc,0,0,1\nd,0,0,1\ne,0,0,1\nf,abc,0,1\n";
        assert_eq!(
            err(text),
            "frames.csv line 7: field t_s: \"abc\" is not a number"
        );
        let text = "file,t_s,burst,freestream_c\na,0,x,1\n";
        assert_eq!(
            err(text),
            "frames.csv line 2: field burst: \"x\" is not an integer"
        );
        let text = "file,t_s,burst,freestream_c\na,0,1,\n";
        assert_eq!(
            err(text),
            "frames.csv line 2: field freestream_c: \"\" is not a number"
        );
        let text = "file,t_s,burst,freestream_c\n ,0,1,2\n";
        assert_eq!(err(text), "frames.csv line 2: field file: is empty");
    }

    #[test]
    fn wrong_header_and_columns() {
        let e = err("file,t,burst,freestream_c\na,0,0,1\n");
        assert!(
            e.starts_with("frames.csv line 1: header must be `file,t_s,burst,freestream_c`"),
            "{e}"
        );
        let e = err("file,t_s,burst\na,0,0\n");
        assert!(e.starts_with("frames.csv line 1: header"), "{e}");
        let e = err("file,t_s,burst,freestream_c,extra\na,0,0,1,2\n");
        assert!(e.starts_with("frames.csv line 1: header"), "{e}");
        let e = err("file,t_s,burst,freestream_c\na,0,0,1,2\n");
        assert_eq!(
            e,
            "frames.csv line 2: expected 4 fields (file,t_s,burst,freestream_c), found 5"
        );
        assert_eq!(
            err(""),
            "frames.csv: empty file (expected the header `file,t_s,burst,freestream_c`)"
        );
        assert_eq!(
            err("file,t_s,burst,freestream_c\n"),
            "frames.csv: no rows after the header"
        );
    }

    #[test]
    fn acquisition_order() {
        let e = err("file,t_s,burst,freestream_c\na,1,0,1\nb,0.5,0,1\n");
        assert!(
            e.starts_with("frames.csv line 3: field t_s: 0.5 is earlier"),
            "{e}"
        );
        let e = err("file,t_s,burst,freestream_c\na,0,0,1\nb,1,1,1\nc,2,0,1\n");
        assert!(
            e.starts_with("frames.csv line 4: field burst: burst 0 comes back"),
            "{e}"
        );
    }

    #[test]
    fn many_rows_parse_fast() {
        let rows: Vec<FrameRow> = (0..100_000)
            .map(|i| FrameRow {
                file: format!("frames/f{i:06}.pgm"),
                t_s: i as f64 * 0.01,
                burst: i / 10,
                freestream_c: -20.0,
            })
            .collect();
        let text = frames_csv_text(&rows, p("frames.csv")).unwrap();
        let t = std::time::Instant::now();
        let back = parse_frames_csv(&text, p("frames.csv")).unwrap();
        assert_eq!(back.len(), 100_000);
        // A guard against super-linear parsing, not a timing target (this also runs under
        // qemu and on loaded machines): 100 000 rows in well under 20 s.
        assert!(t.elapsed().as_secs_f64() < 20.0, "{:?}", t.elapsed());
    }

    #[test]
    fn unwritable_names_are_refused() {
        let mut r = rows();
        r[2].file = "a,b.pgm".into();
        let e = frames_csv_text(&r, p("frames.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("frames.csv: cannot write: row 2"), "{e}");
    }
}
