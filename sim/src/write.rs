//! Writes a FORMAT.md §2 bundle plus `truth.json`.

use std::path::Path;

use irfront_bundle::{FrameRow, PlateRow};
use irfront_core::Image;

use super::{SimCamera, SimError, SimOptions, Truth};

fn mkdir(p: &Path) -> Result<(), SimError> {
    std::fs::create_dir_all(p).map_err(|source| SimError::Io {
        path: p.to_owned(),
        source,
    })
}

/// Renders scenario `name` with `opts` into the bundle directory `outdir` (rig.toml,
/// frames.csv, frames/*.pgm, calibration/plates.csv, calibration/*.pgm) and writes
/// `truth.json` beside them; returns the truth.
pub fn write_bundle(name: &str, opts: &SimOptions, outdir: &Path) -> Result<Truth, SimError> {
    let mut cam = SimCamera::new(name, opts.clone())?;
    write_camera_bundle(&mut cam, outdir)
}

/// Writes the bundle of an existing camera (see [`write_bundle`]).
pub fn write_camera_bundle(cam: &mut SimCamera, outdir: &Path) -> Result<Truth, SimError> {
    mkdir(&outdir.join("frames"))?;
    mkdir(&outdir.join("calibration"))?;
    irfront_bundle::write_rig(&outdir.join("rig.toml"), cam.rig())?;
    let (w, h) = (cam.rig().camera.width, cam.rig().camera.height);
    let mut img = Image::new(w, h, 0u16);
    let mut rows = Vec::with_capacity(cam.n_frames());
    for i in 0..cam.n_frames() {
        let info = cam.render_frame(i, &mut img);
        let file = format!("frames/frame_{i:05}.pgm");
        irfront_bundle::write_pgm16(&outdir.join(&file), &img)?;
        rows.push(FrameRow {
            file,
            t_s: info.t_s,
            burst: info.burst,
            freestream_c: info.freestream_c,
        });
    }
    irfront_bundle::write_frames_csv(&outdir.join("frames.csv"), &rows)?;
    let mut prow = Vec::new();
    for (p, (t, frames)) in cam.plates().into_iter().enumerate() {
        for (k, f) in frames.iter().enumerate() {
            let file = format!("calibration/plate{p}_{k:02}.pgm");
            irfront_bundle::write_pgm16(&outdir.join(&file), f)?;
            prow.push(PlateRow { file, temp_c: t });
        }
    }
    irfront_bundle::write_plates_csv(&outdir.join("calibration/plates.csv"), &prow)?;
    let truth = cam.truth().clone();
    let path = outdir.join("truth.json");
    let text = serde_json::to_string_pretty(&truth)?;
    std::fs::write(&path, text).map_err(|source| SimError::Io { path, source })?;
    Ok(truth)
}
