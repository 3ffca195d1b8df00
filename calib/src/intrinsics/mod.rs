//! Camera intrinsics from chessboard images (`irfront calib intrinsics`, FORMAT.md §3).
//!
//! - [`find_chessboard_corners`]: X-junction candidates (saddle response of the
//!   smoothed image + a ring test), lattice growing, ordering, sub-pixel refinement;
//!   [`find_chessboard_corners_partial`] also labels a board partly outside the
//!   image (the corners not found are [`MISSING`]).
//! - [`calibrate`]: Zhang's closed form, then joint Levenberg–Marquardt over
//!   fx, fy, cx, cy, distortion ([`DistortionModel`]) and every board pose, with
//!   per-parameter σ ([`IntrinsicsSigma`]) and the [`trust`] warnings.
//! - [`select_model`]: the distortion model by held-out residual.
//! - [`run`], [`load_image`], [`write_camera_toml`]: the command around them;
//!   [`opencv_yaml`], [`ros_yaml`], [`convert`]: the other camera-file forms;
//!   [`write_report`]: residual pictures and the text report.
//! - `synth`: rendered chessboards for tests; `synth_set`: the hard infrared
//!   calibration set of issue 12 with its truth (both behind the feature `test-utils`).
//!
//! The whole workflow is described in `docs/calibration.md`.
//!
//! Pixel coordinates have pixel centres at integers (FORMAT.md §1); the corner
//! order is documented on [`find_chessboard_corners`] and matches
//! [`object_points`].
//!
//! The CLI command, end to end:
//!
//! ```no_run
//! # fn main() -> Result<(), irfront_calib::intrinsics::IntrinsicsError> {
//! use irfront_calib::intrinsics::{run, write_camera_toml};
//! # let images: Vec<std::path::PathBuf> = Vec::new();
//! let res = run(&images, 9, 6, 25.0)?; // --board 9x6 --square-mm 25
//! for w in &res.warnings {
//!     eprintln!("warning: {w}");
//! }
//! write_camera_toml(std::path::Path::new("camera.toml"), &res.camera)?;
//! println!("{}", res.summary());
//! # Ok(()) }
//! ```

mod calibrate;
mod detect;
mod error;
mod filter;
mod formats;
mod io;
mod lattice;
mod lm;
mod report;
mod saddle;
mod select;
mod subpix;
mod symmetry;
#[cfg(any(test, feature = "test-utils"))]
pub mod synth;
#[cfg(any(test, feature = "test-utils"))]
pub mod synth_set;
pub mod trust;
mod zhang;

pub use calibrate::{
    DistortionModel, IntrinsicsResult, IntrinsicsSigma, MIN_CORNERS_PER_VIEW, MIN_VIEWS,
    RATIONAL_MIN_VIEWS, calibrate, object_points,
};
pub use detect::{find_chessboard_corners, find_chessboard_corners_partial};
pub use error::IntrinsicsError;
pub use formats::{
    CameraFileForm, camera_file, convert, detect_form, opencv_yaml, parse_camera_file, ros_yaml,
    write_text,
};
pub use io::{
    SELECT_MIN_VIEWS, camera_toml, load_image, parse_board_size, run, run_with_model,
    write_camera_toml,
};
pub use report::{ARROW_PX, report_text, residual_gain, write_report};
pub use select::{FOLDS, TIE_FRACTION, held_out_rms, select_model};

/// A corner of a partial board that was not found (outside the image or hidden):
/// both coordinates NaN. [`find_chessboard_corners_partial`] returns it, and
/// [`calibrate`] leaves such corners out of the fit.
pub const MISSING: [f64; 2] = [f64::NAN, f64::NAN];

/// Whether `p` is a [`MISSING`] corner (both coordinates NaN).
pub fn is_missing(p: &[f64; 2]) -> bool {
    p[0].is_nan() && p[1].is_nan()
}

/// The corners of a view that were found, with their object points.
pub(crate) fn present(obj: &[[f64; 2]], pts: &[[f64; 2]]) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    obj.iter()
        .zip(pts)
        .filter(|(_, p)| !is_missing(p))
        .map(|(o, p)| (*o, *p))
        .unzip()
}
