//! The error type of `irfront-bundle`.
//!
//! Every message is one line: the file (as the caller named it, or relative to the
//! bundle when read through [`crate::Bundle`]), the line or field where known, and the
//! reason, e.g. `frames.csv line 7: field t_s: "abc" is not a number`.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong reading or writing a bundle.
#[derive(Debug, Error)]
pub enum BundleError {
    /// The operating system refused to read or write a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },

    /// `rig.toml` is not valid TOML, or does not match the rig schema (unknown key,
    /// wrong type, missing table). `line`/`column` are 1-based; 0 when unknown.
    #[error("{}{}: {message}", path.display(), location(*line, *column))]
    RigSyntax {
        /// The file.
        path: PathBuf,
        /// 1-based line, 0 when the parser gave no position.
        line: usize,
        /// 1-based column (in characters), 0 when the parser gave no position.
        column: usize,
        /// The parser's message, folded onto one line.
        message: String,
    },

    /// `rig.toml` parsed but a value violates FORMAT.md §2 (see `Rig::validate`).
    #[error("{}: {key}: {reason}", path.display())]
    InvalidRig {
        /// The file.
        path: PathBuf,
        /// The dotted key, e.g. `fiducial[1].corners_mm`.
        key: String,
        /// Why.
        reason: String,
    },

    /// A CSV file as a whole is unusable (empty, no data rows).
    #[error("{}: {reason}", path.display())]
    CsvFile {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },

    /// One CSV line is malformed (wrong header, wrong number of fields, quotes).
    #[error("{} line {line}: {reason}", path.display())]
    CsvLine {
        /// The file.
        path: PathBuf,
        /// 1-based line number (the header is line 1).
        line: usize,
        /// Why.
        reason: String,
    },

    /// One CSV field holds a bad value.
    #[error("{} line {line}: field {field}: {reason}", path.display())]
    CsvField {
        /// The file.
        path: PathBuf,
        /// 1-based line number (the header is line 1).
        line: usize,
        /// The column name, e.g. `t_s`.
        field: &'static str,
        /// Why, e.g. `"abc" is not a number`.
        reason: String,
    },

    /// A file listed in a CSV does not exist (or is not a regular file).
    #[error("{} line {line}: {} does not exist", csv.display(), file.display())]
    MissingFile {
        /// The CSV that lists it.
        csv: PathBuf,
        /// Its 1-based line in that CSV.
        line: usize,
        /// The missing file, relative to the bundle.
        file: PathBuf,
    },

    /// The calibration plates do not cover enough temperatures.
    #[error("{}: {reason}", path.display())]
    NotEnoughPlates {
        /// `calibration/plates.csv`.
        path: PathBuf,
        /// Which requirement failed and what was found.
        reason: String,
    },

    /// A frame file is neither a PGM nor a TIFF, or a kind irfront cannot read
    /// (ASCII PGM, colour, 8-bit TIFF, ...).
    #[error("{}: {reason}", path.display())]
    UnsupportedImage {
        /// The file.
        path: PathBuf,
        /// What it is and what irfront needs.
        reason: String,
    },

    /// An 8-bit PGM (maxval below 256).
    #[error(
        "{}: 8-bit PGM (maxval {maxval}); irfront needs 16-bit samples (maxval 65535)",
        path.display()
    )]
    EightBitPgm {
        /// The file.
        path: PathBuf,
        /// The maxval its header gives.
        maxval: u32,
    },

    /// A PGM header that does not follow Netpbm.
    #[error("{}: bad PGM header: {reason}", path.display())]
    BadPgmHeader {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },

    /// The file ends before all samples its header promises.
    #[error(
        "{}: truncated: expected {expected} bytes of samples, found {found}",
        path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Bytes of samples the header promises.
        expected: usize,
        /// Bytes of samples present.
        found: usize,
    },

    /// The image's size is not the rig camera's.
    #[error(
        "{}: size {width}x{height} does not match the rig's camera {expected_width}x{expected_height}",
        path.display()
    )]
    SizeMismatch {
        /// The file.
        path: PathBuf,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The expected (camera) width.
        expected_width: usize,
        /// The expected (camera) height.
        expected_height: usize,
    },

    /// The `tiff` decoder or encoder failed.
    #[error("{}: TIFF: {reason}", path.display())]
    Tiff {
        /// The file.
        path: PathBuf,
        /// The `tiff` crate's message, folded onto one line.
        reason: String,
    },

    /// A value cannot be written in the bundle format (e.g. a file name holding a comma).
    #[error("{}: cannot write: {reason}", path.display())]
    Unwritable {
        /// The file being written.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl BundleError {
    /// The file the error is about (for a missing file: the CSV that lists it).
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::Io { path, .. }
            | Self::RigSyntax { path, .. }
            | Self::InvalidRig { path, .. }
            | Self::CsvFile { path, .. }
            | Self::CsvLine { path, .. }
            | Self::CsvField { path, .. }
            | Self::NotEnoughPlates { path, .. }
            | Self::UnsupportedImage { path, .. }
            | Self::EightBitPgm { path, .. }
            | Self::BadPgmHeader { path, .. }
            | Self::Truncated { path, .. }
            | Self::SizeMismatch { path, .. }
            | Self::Tiff { path, .. }
            | Self::Unwritable { path, .. } => path,
            Self::MissingFile { csv, .. } => csv,
        }
    }
}

/// ` line L, column C` or nothing when the position is unknown.
fn location(line: usize, column: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(" line {line}, column {column}")
    }
}

/// Folds a possibly multi-line message onto one line (`"a\nb"` → `"a; b"`).
pub(crate) fn one_line(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for part in s.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if !out.is_empty() {
            out.push_str("; ");
        }
        out.push_str(part);
    }
    out
}

/// `Io` error constructor.
pub(crate) fn io_err(path: impl Into<PathBuf>, source: std::io::Error) -> BundleError {
    BundleError::Io {
        path: path.into(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_line() {
        let e = BundleError::CsvField {
            path: "frames.csv".into(),
            line: 7,
            field: "t_s",
            reason: "\"abc\" is not a number".into(),
        };
        assert_eq!(
            e.to_string(),
            "frames.csv line 7: field t_s: \"abc\" is not a number"
        );
        let e = BundleError::RigSyntax {
            path: "rig.toml".into(),
            line: 0,
            column: 0,
            message: "missing field `camera`".into(),
        };
        assert_eq!(e.to_string(), "rig.toml: missing field `camera`");
        assert_eq!(one_line("a\n\n  b \n"), "a; b");
    }
}
