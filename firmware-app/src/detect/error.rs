//! The error type of `irfront detect`: every message one line, naming the file or the
//! option and the reason.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that stops `irfront detect`.
#[derive(Debug, Error)]
pub enum DetectError {
    /// An image could not be read (its kind, a truncated file, ...).
    #[error("{0}")]
    Image(#[from] irfront_bundle::BundleError),
    /// `MAP.csv` could not be read or is not a valid `px,xc` map.
    #[error("{}{}: {reason}", path.display(), line.map(|l| format!(" line {l}")).unwrap_or_default())]
    Map {
        /// The map file.
        path: PathBuf,
        /// The 1-based line, where the fault is on one.
        line: Option<usize>,
        /// Why.
        reason: String,
    },
    /// The images of one call are one burst and must have one size.
    #[error(
        "{}: size {width}x{height} differs from {}'s {first_width}x{first_height} (the images of one call are one burst)",
        path.display(),
        first.display()
    )]
    SizeMismatch {
        /// The odd image.
        path: PathBuf,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The first image.
        first: PathBuf,
        /// The first image's width.
        first_width: usize,
        /// The first image's height.
        first_height: usize,
    },
    /// A command-line option is out of range for these images and this map.
    #[error("{option}: {reason}")]
    Option {
        /// The option, e.g. `--rows`.
        option: &'static str,
        /// Why.
        reason: String,
    },
    /// The front detector or statistics refused their set-up.
    #[error("{what}: {source}")]
    Core {
        /// Which stage.
        what: &'static str,
        /// Why.
        source: irfront_core::CoreError,
    },
    /// An output file could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

impl DetectError {
    /// An option error.
    pub fn option(option: &'static str, reason: impl Into<String>) -> Self {
        Self::Option {
            option,
            reason: reason.into(),
        }
    }
}
