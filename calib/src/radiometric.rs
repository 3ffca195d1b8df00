//! Radiometric fitting from uniform-plate stacks (paper §4). (Stub.)

use irfront_core::Image;
use irfront_core::radiometry::RadiometricCalibration;

/// Several frames of one uniform plate at a known temperature.
#[derive(Debug, Clone)]
pub struct PlateStack {
    /// Plate temperature, °C.
    pub temp_c: f64,
    /// Raw frames of the plate.
    pub frames: Vec<Image<u16>>,
}

/// Errors of the fit.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    /// Not enough data.
    #[error("radiometric calibration needs {need}, got {got}")]
    NotEnoughData {
        /// What was needed.
        need: &'static str,
        /// What was given.
        got: String,
    },
}

/// Fits gain/offset, the bad-pixel map and the counts → temperature curve.
pub fn fit(_plates: &[PlateStack]) -> Result<RadiometricCalibration, CalibError> {
    Err(CalibError::NotEnoughData {
        need: "an implementation",
        got: "a stub".into(),
    })
}
