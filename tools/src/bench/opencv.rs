//! (c) The OpenCV side-by-side: writes the very inputs our kernels ran on as `.npy`
//! files to a temporary directory, runs `tools/bench/opencv_side_by_side.py` there and
//! reads back its JSON (per kernel and thread count, the per-call wall times).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use irfront_core::pose::rig_corners;
use serde::Serialize;

use super::data::BenchData;
use super::error::BenchError;
use super::kernels::ExportFrame;
use super::npy;
use super::stats::Timing;

/// The script shipped beside this crate.
pub fn default_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/opencv_side_by_side.py")
}

/// Whether `python` can import cv2 and numpy.
pub fn opencv_available(python: &str) -> bool {
    Command::new(python)
        .args(["-c", "import cv2, numpy"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// What came back from the OpenCV side.
#[derive(Debug, Clone, Serialize)]
pub struct OpenCvResults {
    /// `cv2.__version__`.
    pub version: String,
    /// Per thread count, per kernel id: the wall time per call.
    pub timings: BTreeMap<usize, BTreeMap<String, Timing>>,
    /// Accuracy of the OpenCV fiducial detection against truth (and anything else the
    /// script reports), as it printed them.
    pub accuracy: serde_json::Value,
    /// Notes the script printed (what each row measures).
    pub notes: serde_json::Value,
}

/// Set to keep the OpenCV inputs (their directory is printed on stderr).
pub const KEEP_ENV: &str = "IRFRONT_BENCH_KEEP";

/// A temporary directory removed on drop (unless [`KEEP_ENV`] is set).
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os(KEEP_ENV).is_some() {
            eprintln!("kept OpenCV inputs in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> BenchError {
    let what = what.into();
    move |source| BenchError::Io { what, source }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), BenchError> {
    let p = dir.join(name);
    std::fs::write(&p, bytes).map_err(io(format!("writing {}", p.display())))
}

/// Writes the inputs and runs the script; `samples` calls are timed per kernel
/// (cycling over the exported frames) at each of `threads`.
pub fn run_opencv(
    data: &BenchData,
    frames: &[ExportFrame],
    threads: &[usize],
    samples: usize,
    python: &str,
    script: &Path,
) -> Result<OpenCvResults, BenchError> {
    let dir = std::env::temp_dir().join(format!(
        "irfront-bench-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    ));
    std::fs::create_dir_all(&dir).map_err(io(format!("creating {}", dir.display())))?;
    let tmp = TempDir(dir);
    let dir = tmp.0.as_path();

    let c = &data.rig.camera;
    write(
        dir,
        "camera_matrix.npy",
        &npy::f64_array(&[3, 3], &[c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0]),
    )?;
    write(dir, "dist.npy", &npy::f64_array(&[1, 8], &c.dist))?;
    let obj: Vec<f64> = rig_corners(&data.rig)
        .iter()
        .flat_map(|p| [p.x, p.y, p.z])
        .collect();
    write(dir, "object_points.npy", &npy::f64_array(&[12, 3], &obj))?;
    let mut indices = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let (w, h) = f.temp.size();
        write(
            dir,
            &format!("temp_{k}.npy"),
            &npy::f32_array(&[h, w], f.temp.as_slice()),
        )?;
        write(
            dir,
            &format!("var_{k}.npy"),
            &npy::f32_array(&[h, w], f.var.as_slice()),
        )?;
        let raw = &data.frames[f.index];
        write(
            dir,
            &format!("raw_{k}.npy"),
            &npy::u16_array(&[h, w], raw.as_slice()),
        )?;
        let (gw, gh) = f.map_size;
        let m: Vec<f32> = f.map.iter().flatten().copied().collect();
        write(
            dir,
            &format!("map_{k}.npy"),
            &npy::f32_array(&[gh, gw, 2], &m),
        )?;
        let pc: Vec<f64> = f
            .pnp_corners
            .unwrap_or([[f64::NAN; 2]; 12])
            .iter()
            .flatten()
            .copied()
            .collect();
        write(
            dir,
            &format!("corners_{k}.npy"),
            &npy::f64_array(&[12, 2], &pc),
        )?;
        let tc: Vec<f64> = data.true_corners[f.index]
            .iter()
            .flatten()
            .copied()
            .collect();
        write(
            dir,
            &format!("true_corners_{k}.npy"),
            &npy::f64_array(&[12, 2], &tc),
        )?;
        indices.push(f.index);
    }
    let meta = serde_json::json!({
        "frames": frames.len(),
        "frame_indices": indices,
        "samples": samples,
        "threads": threads,
        "sigmas": [2.0, 8.0, 24.0],
    });
    write(dir, "meta.json", meta.to_string().as_bytes())?;

    let out = Command::new(python)
        .arg(script)
        .arg(dir)
        .output()
        .map_err(io(format!("running {python} {}", script.display())))?;
    if !out.status.success() {
        return Err(BenchError::Script(format!(
            "{} exited with {}: {}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    parse(&String::from_utf8_lossy(&out.stdout))
}

/// Parses the script's JSON: `{"version", "timings": {T: {id: [ms, …]}}, "accuracy",
/// "notes"}`.
pub fn parse(stdout: &str) -> Result<OpenCvResults, BenchError> {
    let v: serde_json::Value = serde_json::from_str(stdout.trim())
        .map_err(|e| BenchError::Script(format!("bad JSON ({e}): {}", stdout.trim())))?;
    let mut timings = BTreeMap::new();
    if let Some(t) = v["timings"].as_object() {
        for (threads, kernels) in t {
            let threads: usize = threads
                .parse()
                .map_err(|_| BenchError::Script(format!("thread count {threads:?}")))?;
            let mut per = BTreeMap::new();
            for (id, s) in kernels.as_object().into_iter().flatten() {
                let ms: Vec<f64> = s
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(serde_json::Value::as_f64)
                    .collect();
                per.insert(id.clone(), Timing::from_ms(&ms));
            }
            timings.insert(threads, per);
        }
    }
    Ok(OpenCvResults {
        version: v["version"].as_str().unwrap_or("?").to_owned(),
        timings,
        accuracy: v["accuracy"].clone(),
        notes: v["notes"].clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_script_json() {
        let r = parse(
            r#"{"version": "5.1.0", "timings": {"1": {"median3": [1.0, 3.0, 2.0]}},
                "accuracy": {"fiducial_corner_rms_px": 0.3}, "notes": {}}"#,
        )
        .unwrap();
        assert_eq!(r.version, "5.1.0");
        assert_eq!(r.timings[&1]["median3"].median_ms, 2.0);
        assert!(parse("Traceback").is_err());
    }
}
