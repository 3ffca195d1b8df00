//! The calibration directory the runtime loads:
//!
//! ```text
//! calibration.toml   format version, sizes, Planck parameters, per-plate residuals,
//!                    bad-pixel counts, and the CRC32 of each array file
//! gain.npy           <f4, height × width
//! offset.npy         <f4, height × width
//! bad.npy            |u1, height × width (BadPixel codes)
//! ```
//!
//! A file whose bytes do not match its recorded CRC32 fails [`load`] with
//! [`CalibError::Checksum`].

use std::path::{Path, PathBuf};

use irfront_core::radiometry::{BadPixel, PlanckCurve, RadiometricCalibration};
use serde::{Deserialize, Serialize};

use crate::error::CalibError;
use crate::npy;

/// The format version written and understood.
pub const FORMAT_VERSION: u32 = 1;
/// The TOML file's name.
pub const TOML_NAME: &str = "calibration.toml";

/// `calibration.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationToml {
    format_version: u32,
    width: usize,
    height: usize,
    /// Per-plate residual RMS, kelvin, in the plates' order.
    plate_residual_k: Vec<f64>,
    planck: PlanckToml,
    #[serde(default)]
    bad_pixels: BadCounts,
    files: Files,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanckToml {
    r: f64,
    b: f64,
    f: f64,
    o: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BadCounts {
    dead: usize,
    stuck: usize,
    flickering: usize,
    out_of_family: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Files {
    gain: FileEntry,
    offset: FileEntry,
    bad: FileEntry,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileEntry {
    file: String,
    crc32: u32,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CalibError + '_ {
    move |source| CalibError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<FileEntry, CalibError> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).map_err(io(&path))?;
    Ok(FileEntry {
        file: name.into(),
        crc32: crc32fast::hash(bytes),
    })
}

/// Writes `calib` into directory `dir` (created if missing).
pub fn save(dir: &Path, calib: &RadiometricCalibration) -> Result<(), CalibError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let (w, h) = (calib.width, calib.height);
    let n = w * h;
    for (what, len) in [
        ("gain", calib.gain.len()),
        ("offset", calib.offset.len()),
        ("bad", calib.bad.len()),
    ] {
        if len != n {
            return Err(CalibError::SizeMismatch {
                what: format!("calibration {what}"),
                expected_w: w,
                expected_h: h,
                got_w: len,
                got_h: 1,
            });
        }
    }
    let codes: Vec<u8> = calib.bad.iter().map(|&b| b as u8).collect();
    let count = |k: BadPixel| calib.bad.iter().filter(|&&b| b == k).count();
    let files = Files {
        gain: write(dir, "gain.npy", &npy::encode_f32(h, w, &calib.gain))?,
        offset: write(dir, "offset.npy", &npy::encode_f32(h, w, &calib.offset))?,
        bad: write(dir, "bad.npy", &npy::encode_u8(h, w, &codes))?,
    };
    let c = calib.curve;
    let doc = CalibrationToml {
        format_version: FORMAT_VERSION,
        width: w,
        height: h,
        plate_residual_k: calib.plate_residual_k.clone(),
        planck: PlanckToml {
            r: c.r,
            b: c.b,
            f: c.f,
            o: c.o,
        },
        bad_pixels: BadCounts {
            dead: count(BadPixel::Dead),
            stuck: count(BadPixel::Stuck),
            flickering: count(BadPixel::Flickering),
            out_of_family: count(BadPixel::OutOfFamily),
        },
        files,
    };
    let text = toml::to_string(&doc).map_err(|e| CalibError::Format {
        path: dir.join(TOML_NAME),
        reason: e.to_string(),
    })?;
    let path = dir.join(TOML_NAME);
    std::fs::write(&path, text).map_err(io(&path))
}

fn read_checked(dir: &Path, entry: &FileEntry) -> Result<(PathBuf, Vec<u8>), CalibError> {
    let path = dir.join(&entry.file);
    let bytes = std::fs::read(&path).map_err(io(&path))?;
    let got = crc32fast::hash(&bytes);
    if got != entry.crc32 {
        return Err(CalibError::Checksum {
            path,
            expected: entry.crc32,
            got,
        });
    }
    Ok((path, bytes))
}

fn array(
    dir: &Path,
    entry: &FileEntry,
    want: npy::Dtype,
    (w, h): (usize, usize),
) -> Result<Vec<u8>, CalibError> {
    let (path, bytes) = read_checked(dir, entry)?;
    let fmt = |reason: String| CalibError::Format {
        path: path.clone(),
        reason,
    };
    let (dtype, shape, data) = npy::decode(&bytes).map_err(fmt)?;
    if dtype != want {
        return Err(fmt(format!("dtype {dtype:?}, expected {want:?}")));
    }
    if shape != (h, w) {
        return Err(CalibError::SizeMismatch {
            what: path.display().to_string(),
            expected_w: w,
            expected_h: h,
            got_w: shape.1,
            got_h: shape.0,
        });
    }
    Ok(data.to_vec())
}

/// Reads the calibration directory `dir`, verifying every array's checksum and shape.
pub fn load(dir: &Path) -> Result<RadiometricCalibration, CalibError> {
    let path = dir.join(TOML_NAME);
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let doc: CalibrationToml = toml::from_str(&text).map_err(|e| CalibError::Format {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    if doc.format_version != FORMAT_VERSION {
        return Err(CalibError::Format {
            path,
            reason: format!(
                "format_version {} (this build reads {FORMAT_VERSION})",
                doc.format_version
            ),
        });
    }
    let size = (doc.width, doc.height);
    let gain = npy::f32_values(&array(dir, &doc.files.gain, npy::Dtype::F4, size)?);
    let offset = npy::f32_values(&array(dir, &doc.files.offset, npy::Dtype::F4, size)?);
    let bad = array(dir, &doc.files.bad, npy::Dtype::U1, size)?
        .into_iter()
        .map(BadPixel::from_code)
        .collect();
    let p = doc.planck;
    Ok(RadiometricCalibration {
        width: doc.width,
        height: doc.height,
        gain,
        offset,
        bad,
        curve: PlanckCurve {
            r: p.r,
            b: p.b,
            f: p.f,
            o: p.o,
        },
        plate_residual_k: doc.plate_residual_k,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn sample() -> RadiometricCalibration {
        let (w, h) = (5, 3);
        RadiometricCalibration {
            width: w,
            height: h,
            gain: (0..w * h).map(|i| 1.0 + i as f32 * 1e-3).collect(),
            offset: (0..w * h).map(|i| i as f32 * -0.5).collect(),
            bad: (0..w * h)
                .map(|i| BadPixel::from_code((i % 5) as u8))
                .collect(),
            curve: PlanckCurve {
                r: 1.46e6,
                b: 1500.123456789,
                f: 1.0,
                o: -1336.0,
            },
            plate_residual_k: vec![0.001, 0.02, 0.0005],
        }
    }

    fn tmpdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("irfront-calib-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn save_load_round_trip() {
        let d = tmpdir("rt");
        let c = sample();
        save(&d, &c).unwrap();
        assert_eq!(load(&d).unwrap(), c);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn corrupted_array_fails_checksum() {
        let d = tmpdir("crc");
        save(&d, &sample()).unwrap();
        let p = d.join("gain.npy");
        let mut b = std::fs::read(&p).unwrap();
        let last = b.len() - 1;
        b[last] ^= 0x40;
        std::fs::write(&p, b).unwrap();
        assert!(matches!(load(&d), Err(CalibError::Checksum { .. })));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
