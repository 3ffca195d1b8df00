//! Errors of chessboard detection and intrinsics calibration.

use std::path::PathBuf;

/// Everything that can go wrong in [`super::find_chessboard_corners`],
/// [`super::calibrate`], [`super::run`] and [`super::write_camera_toml`]. Messages
/// are one line and name the image file (where there is one) and the reason.
#[derive(Debug, thiserror::Error)]
pub enum IntrinsicsError {
    /// The board was not found in an image.
    #[error("{}: chessboard {cols}x{rows} not found: {reason}", path.display())]
    BoardNotFound {
        /// The image (empty when detecting on an in-memory image).
        path: PathBuf,
        /// Inner corners along the board's first axis.
        cols: usize,
        /// Inner corners along the board's second axis.
        rows: usize,
        /// Why the detector gave up.
        reason: String,
    },
    /// Fewer usable views than calibration needs.
    #[error("intrinsics calibration needs at least {need} views with the board found, got {got}")]
    TooFewViews {
        /// Views needed.
        need: usize,
        /// Views given (with the board found).
        got: usize,
    },
    /// A view's corner list has the wrong length.
    #[error("view {view}: {got} corners given, the {cols}x{rows} board has {}", cols * rows)]
    WrongCornerCount {
        /// Zero-based view index.
        view: usize,
        /// Corners given.
        got: usize,
        /// Board inner corners, first axis.
        cols: usize,
        /// Board inner corners, second axis.
        rows: usize,
    },
    /// The views do not constrain the intrinsics (e.g. all fronto-parallel, or
    /// collinear corners).
    #[error("degenerate views: {reason}")]
    Degenerate {
        /// What was degenerate.
        reason: String,
    },
    /// Bad arguments (board size, square size, image size).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// An image could not be read or decoded.
    #[error("{}: cannot read image: {reason}", path.display())]
    ImageRead {
        /// The image.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Images of different sizes were given.
    #[error("{}: image is {got_w}x{got_h}, the first image was {want_w}x{want_h}", path.display())]
    SizeMismatch {
        /// The offending image.
        path: PathBuf,
        /// Its width.
        got_w: usize,
        /// Its height.
        got_h: usize,
        /// The first image's width.
        want_w: usize,
        /// The first image's height.
        want_h: usize,
    },
    /// A camera file (`calib convert` input) could not be read or understood.
    #[error("{}: cannot read camera file: {reason}", path.display())]
    CameraFile {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Writing an output file (camera file, report) failed.
    #[error("{}: cannot write: {reason}", path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl IntrinsicsError {
    /// Attaches an image path to a [`IntrinsicsError::BoardNotFound`] raised on an
    /// in-memory image; other variants are returned unchanged.
    pub fn with_path(self, p: &std::path::Path) -> Self {
        match self {
            Self::BoardNotFound {
                cols, rows, reason, ..
            } => Self::BoardNotFound {
                path: p.to_path_buf(),
                cols,
                rows,
                reason,
            },
            other => other,
        }
    }
}
