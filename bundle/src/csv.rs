//! The bundle's tiny CSV dialect, shared by `frames.csv` and `calibration/plates.csv`.
//!
//! Hand-written on purpose: the format has no quoting, so a general CSV crate would only
//! add a dependency and accept inputs (quoted fields, embedded newlines) that the
//! contract does not allow. Rules: comma-separated, the header exactly as given, LF or
//! CRLF line ends, an optional UTF-8 BOM, whitespace around fields ignored, blank lines
//! ignored, no quotes.

use std::path::Path;

use crate::error::{BundleError, io_err};

/// One data row: its 1-based line number and its `N` trimmed fields.
pub(crate) type Row<'a, const N: usize> = (usize, [&'a str; N]);

/// Splits `text` into data rows after checking the header against `header`.
pub(crate) fn parse<'a, const N: usize>(
    text: &'a str,
    path: &Path,
    header: [&'static str; N],
) -> Result<Vec<Row<'a, N>>, BundleError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let want = header.join(",");
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let Some((hline, htext)) = lines.next() else {
        return Err(BundleError::CsvFile {
            path: path.to_path_buf(),
            reason: format!("empty file (expected the header `{want}`)"),
        });
    };
    check_no_quotes(htext, path, hline)?;
    let got: Vec<&str> = htext.split(',').map(str::trim).collect();
    if got != header {
        return Err(BundleError::CsvLine {
            path: path.to_path_buf(),
            line: hline,
            reason: format!("header must be `{want}`, found `{}`", got.join(",")),
        });
    }
    let mut rows = Vec::new();
    for (line, l) in lines {
        check_no_quotes(l, path, line)?;
        let mut fields = [""; N];
        let mut n = 0;
        for f in l.split(',') {
            if n < N {
                fields[n] = f.trim();
            }
            n += 1;
        }
        if n != N {
            return Err(BundleError::CsvLine {
                path: path.to_path_buf(),
                line,
                reason: format!("expected {N} fields ({want}), found {n}"),
            });
        }
        rows.push((line, fields));
    }
    if rows.is_empty() {
        return Err(BundleError::CsvFile {
            path: path.to_path_buf(),
            reason: "no rows after the header".into(),
        });
    }
    Ok(rows)
}

fn check_no_quotes(l: &str, path: &Path, line: usize) -> Result<(), BundleError> {
    if l.contains('"') {
        return Err(BundleError::CsvLine {
            path: path.to_path_buf(),
            line,
            reason: "quoted fields are not supported (found `\"`)".into(),
        });
    }
    Ok(())
}

/// A finite number.
pub(crate) fn number(
    s: &str,
    path: &Path,
    line: usize,
    field: &'static str,
) -> Result<f64, BundleError> {
    let bad = |what: &str| BundleError::CsvField {
        path: path.to_path_buf(),
        line,
        field,
        reason: format!("\"{s}\" is not {what}"),
    };
    let v: f64 = s.parse().map_err(|_| bad("a number"))?;
    if !v.is_finite() {
        return Err(bad("a finite number"));
    }
    Ok(v)
}

/// An integer.
pub(crate) fn integer(
    s: &str,
    path: &Path,
    line: usize,
    field: &'static str,
) -> Result<i64, BundleError> {
    s.parse().map_err(|_| BundleError::CsvField {
        path: path.to_path_buf(),
        line,
        field,
        reason: format!("\"{s}\" is not an integer"),
    })
}

/// A non-empty path relative to the bundle.
pub(crate) fn relative_file(
    s: &str,
    path: &Path,
    line: usize,
    field: &'static str,
) -> Result<String, BundleError> {
    let bad = |reason: String| BundleError::CsvField {
        path: path.to_path_buf(),
        line,
        field,
        reason,
    };
    if s.is_empty() {
        return Err(bad("is empty".into()));
    }
    if Path::new(s).has_root() {
        return Err(bad(format!("\"{s}\" must be relative to the bundle")));
    }
    Ok(s.to_string())
}

/// Reads a whole CSV file, naming it `shown` in errors.
pub(crate) fn read_text(fs_path: &Path, shown: &Path) -> Result<String, BundleError> {
    std::fs::read_to_string(fs_path).map_err(|e| io_err(shown, e))
}

/// Checks that a file name can be written in this dialect.
pub(crate) fn check_writable_file(name: &str, path: &Path, row: usize) -> Result<(), BundleError> {
    let bad = name.is_empty()
        || name.trim() != name
        || name.contains([',', '"', '\n', '\r'])
        || Path::new(name).has_root();
    if bad {
        return Err(BundleError::Unwritable {
            path: path.to_path_buf(),
            reason: format!(
                "row {row}: file name {name:?} must be non-empty, relative, without commas, quotes, line breaks or surrounding spaces"
            ),
        });
    }
    Ok(())
}

/// Checks that a number can be written (and read back).
pub(crate) fn check_writable_number(
    v: f64,
    field: &str,
    path: &Path,
    row: usize,
) -> Result<(), BundleError> {
    if !v.is_finite() {
        return Err(BundleError::Unwritable {
            path: path.to_path_buf(),
            reason: format!("row {row}: {field} = {v} is not finite"),
        });
    }
    Ok(())
}

/// Writes `text` to `path`.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), BundleError> {
    std::fs::write(path, text).map_err(|e| io_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_testkit::fixtures::p;

    const H: [&str; 2] = ["file", "temp_c"];

    #[test]
    fn tolerant_of_crlf_bom_whitespace_and_blank_lines() {
        let rows = parse(
            "\u{feff}file , temp_c\r\n a.pgm ,1\r\n\r\nb.pgm,2\r\n\n",
            p("x.csv"),
            H,
        )
        .unwrap();
        assert_eq!(rows, vec![(2, ["a.pgm", "1"]), (4, ["b.pgm", "2"])]);
    }

    #[test]
    fn strict_about_fields_and_header() {
        let e = parse("file,temp_c\na,1,2\n", p("x.csv"), H)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "x.csv line 2: expected 2 fields (file,temp_c), found 3");
        let e = parse("file,temp_c\na\n", p("x.csv"), H)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "x.csv line 2: expected 2 fields (file,temp_c), found 1");
        let e = parse("file,temp\na,1\n", p("x.csv"), H)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "x.csv line 1: header must be `file,temp_c`, found `file,temp`"
        );
        let e = parse("file,temp_c\n\"a\",1\n", p("x.csv"), H)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x.csv line 2: quoted fields"), "{e}");
        let e = parse(" \n", p("x.csv"), H).unwrap_err().to_string();
        assert!(e.starts_with("x.csv: empty file"), "{e}");
        let e = parse("file,temp_c\n", p("x.csv"), H)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "x.csv: no rows after the header");
    }

    #[test]
    fn field_parsers() {
        assert_eq!(number(" 1e3", p("x.csv"), 1, "t").ok(), None);
        assert_eq!(number("1e3", p("x.csv"), 1, "t").unwrap(), 1000.0);
        let e = number("inf", p("x.csv"), 3, "t").unwrap_err().to_string();
        assert_eq!(e, "x.csv line 3: field t: \"inf\" is not a finite number");
        let e = integer("2.5", p("x.csv"), 3, "burst")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "x.csv line 3: field burst: \"2.5\" is not an integer");
        let e = relative_file("/a.pgm", p("x.csv"), 3, "file")
            .unwrap_err()
            .to_string();
        assert!(e.contains("must be relative"), "{e}");
    }
}
