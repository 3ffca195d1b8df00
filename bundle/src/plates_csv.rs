//! `calibration/plates.csv` (FORMAT.md §2): header `file,temp_c`, uniform-plate frames
//! at known temperatures.

use std::fmt::Write as _;
use std::path::Path;

use crate::csv;
use crate::error::BundleError;

/// The `calibration/plates.csv` header.
pub const PLATES_HEADER: [&str; 2] = ["file", "temp_c"];

/// One row of `calibration/plates.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateRow {
    /// Path relative to the bundle.
    pub file: String,
    /// Plate temperature, °C.
    pub temp_c: f64,
}

/// Parses `plates.csv` text; each row comes with its 1-based line number. `path` is only
/// used in error messages.
pub fn parse_plates_csv(text: &str, path: &Path) -> Result<Vec<(usize, PlateRow)>, BundleError> {
    csv::parse(text, path, PLATES_HEADER)?
        .into_iter()
        .map(|(line, [file, temp_c])| {
            let temp_c = csv::number(temp_c, path, line, "temp_c")?;
            if temp_c < -273.15 {
                return Err(BundleError::CsvField {
                    path: path.to_path_buf(),
                    line,
                    field: "temp_c",
                    reason: format!("{temp_c} °C is below absolute zero"),
                });
            }
            Ok((
                line,
                PlateRow {
                    file: csv::relative_file(file, path, line, "file")?,
                    temp_c,
                },
            ))
        })
        .collect()
}

/// Reads `calibration/plates.csv`.
pub fn read_plates_csv(path: &Path) -> Result<Vec<PlateRow>, BundleError> {
    Ok(read_plates_named(path, path)?
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}

/// Reads `fs_path`, naming it `shown` in errors.
pub(crate) fn read_plates_named(
    fs_path: &Path,
    shown: &Path,
) -> Result<Vec<(usize, PlateRow)>, BundleError> {
    parse_plates_csv(&csv::read_text(fs_path, shown)?, shown)
}

/// The text of a `plates.csv` holding `rows`; `path` is only used in error messages.
pub fn plates_csv_text(rows: &[PlateRow], path: &Path) -> Result<String, BundleError> {
    let mut s = PLATES_HEADER.join(",");
    s.push('\n');
    for (i, r) in rows.iter().enumerate() {
        csv::check_writable_file(&r.file, path, i)?;
        csv::check_writable_number(r.temp_c, "temp_c", path, i)?;
        // Writing into a String cannot fail.
        let _ = writeln!(s, "{},{}", r.file, r.temp_c);
    }
    Ok(s)
}

/// Writes `calibration/plates.csv`.
pub fn write_plates_csv(path: &Path, rows: &[PlateRow]) -> Result<(), BundleError> {
    csv::write_text(path, &plates_csv_text(rows, path)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_dir::TestDir;
    use irfront_testkit::fixtures::p;

    #[test]
    fn round_trip() {
        let rows: Vec<PlateRow> = (0..24)
            .map(|i| PlateRow {
                file: format!("calibration/p{i:03}.pgm"),
                temp_c: [-30.0, 0.1, 25.125][i / 8],
            })
            .collect();
        let dir = TestDir::new("plates_csv");
        let path = dir.path().join("plates.csv");
        write_plates_csv(&path, &rows).unwrap();
        assert_eq!(read_plates_csv(&path).unwrap(), rows);
    }

    #[test]
    fn bad_rows() {
        let e = parse_plates_csv("file,temp_c\na.pgm,warm\n", p("calibration/plates.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "calibration/plates.csv line 2: field temp_c: \"warm\" is not a number"
        );
        let e = parse_plates_csv("file,temp_c\na.pgm,-300\n", p("calibration/plates.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("below absolute zero"), "{e}");
        let e = parse_plates_csv("file,t_s\na.pgm,1\n", p("calibration/plates.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "calibration/plates.csv line 1: header must be `file,temp_c`, found `file,t_s`"
        );
    }
}
