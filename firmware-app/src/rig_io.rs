//! Loading the inputs of a run: the rig, and the radiometric calibration fitted from
//! uniform-plate frames (a bundle's `calibration/`, a plates directory, or the
//! simulator's plates).

use std::path::Path;

use irfront_bundle::Bundle;
use irfront_calib::plate_stats::TemporalAccumulator;
use irfront_calib::radiometric::{PlateMoments, PlateStack, fit, fit_moments, fit_rendered};
use irfront_core::radiometry::{BadPixel, PlanckCurve, RadiometricCalibration};
use irfront_core::{Image, Rig};

use crate::RuntimeError;

/// Reads and validates a `rig.toml` (FORMAT.md §2) for `irfront run`: the serde types
/// of `irfront-core` (unknown keys rejected) plus [`Rig::validate`].
pub fn load_rig(path: &Path) -> Result<Rig, RuntimeError> {
    // The bundle reader's parser: one-line errors with line, column and dotted key.
    Ok(irfront_bundle::read_rig(path)?)
}

/// Groups plate frames by temperature into stacks (order of first appearance).
pub fn group_plates(frames: Vec<(f64, Image<u16>)>) -> Vec<PlateStack> {
    let mut stacks: Vec<PlateStack> = Vec::new();
    for (t, im) in frames {
        match stacks.iter_mut().find(|s| s.temp_c == t) {
            Some(s) => s.frames.push(im),
            None => stacks.push(PlateStack {
                temp_c: t,
                frames: vec![im],
            }),
        }
    }
    stacks
}

/// Fits the calibration from the plates of an opened bundle. The frames are read one
/// at a time into per-plate running sums ([`TemporalAccumulator`]; plates grouped by
/// temperature in order of first appearance, as [`group_plates`]): one frame is held
/// at a time instead of all 30 (docs/memory.md); the result is bit for bit the batch
/// fit's.
pub fn calibration_from_bundle(b: &Bundle) -> Result<RadiometricCalibration, RuntimeError> {
    // Sized by the rig before anything is allocated (FORMAT.md §6).
    let size = (b.rig.camera.width, b.rig.camera.height);
    let path = || b.root.join("calibration/plates.csv");
    let mut groups: Vec<(f64, Vec<usize>)> = Vec::new();
    for (i, p) in b.plates.iter().enumerate() {
        match groups.iter_mut().find(|g| g.0 == p.temp_c) {
            Some(g) => g.1.push(i),
            None => groups.push((p.temp_c, vec![i])),
        }
    }
    let mut plates = Vec::with_capacity(groups.len());
    for (temp_c, rows) in groups {
        let mut acc = TemporalAccumulator::new(size.0, size.1);
        for i in rows {
            let frame = irfront_bundle::read_frame_sized(&b.plate_path(i), size)?;
            acc.add(&frame, &b.plates[i].file)
                .map_err(|source| RuntimeError::Calibration {
                    path: path(),
                    source,
                })?;
        }
        plates.push(PlateMoments {
            temp_c,
            frames: acc.frames(),
            stats: acc.finish(),
        });
    }
    fit_moments(size.0, size.1, plates).map_err(|source| RuntimeError::Calibration {
        path: path(),
        source,
    })
}

/// Fits the calibration from a plates directory laid out like a bundle's
/// `calibration/` (a `plates.csv` with `file,temp_c` and the frames beside it).
pub fn calibration_from_dir(dir: &Path) -> Result<RadiometricCalibration, RuntimeError> {
    let csv = dir.join("plates.csv");
    let rows = irfront_bundle::read_plates_csv(&csv)?;
    let mut frames = Vec::with_capacity(rows.len());
    for r in &rows {
        frames.push((r.temp_c, irfront_bundle::read_frame(&dir.join(&r.file))?));
    }
    fit(&group_plates(frames)).map_err(|source| RuntimeError::Calibration { path: csv, source })
}

/// Fits the calibration from the simulator's rendered plates.
pub fn calibration_from_sim(
    plates: Vec<(f64, Vec<Image<u16>>)>,
) -> Result<RadiometricCalibration, RuntimeError> {
    fit_rendered(plates).map_err(|source| RuntimeError::Calibration {
        path: "simulator plates".into(),
        source,
    })
}

/// A unit-gain, zero-offset calibration with a nominal curve: for bench tests of the
/// plumbing only (`calibration = { identity = true }`), never for measurements.
pub fn identity_calibration(width: usize, height: usize) -> RadiometricCalibration {
    let n = width * height;
    RadiometricCalibration {
        width,
        height,
        gain: vec![1.0; n],
        offset: vec![0.0; n],
        bad: vec![BadPixel::Good; n],
        curve: PlanckCurve {
            r: 4.0e5,
            b: 1430.0,
            f: 1.0,
            o: 1000.0,
        },
        plate_residual_k: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plates_group_by_temperature() {
        let im = || Image::new(2, 2, 0u16);
        let s = group_plates(vec![(10.0, im()), (20.0, im()), (10.0, im())]);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].frames.len(), 2);
        assert_eq!(identity_calibration(3, 2).gain.len(), 6);
    }
}
