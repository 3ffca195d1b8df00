//! `irfront-sim SCENARIO OUTDIR [...]`: renders a FORMAT.md bundle plus `truth.json`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Parser;
use irfront_core::Image;
use irfront_tools::preview::{corrected, write_equalized_png, write_preview_png};
use irfront_tools::sim::scenario::Nuisance;
use irfront_tools::sim::{SimCamera, SimOptions, write::write_camera_bundle};

/// Renders a simulated flight-data bundle with its truth.
#[derive(Debug, Parser)]
#[command(name = "irfront-sim", version, about)]
struct Args {
    /// Scenario: flight, tunnel, bugstrike, weak-heating or ts.
    scenario: String,
    /// Output bundle directory (created).
    outdir: PathBuf,
    /// RNG seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of bursts.
    #[arg(long, default_value_t = 3)]
    bursts: usize,
    /// Frames per burst.
    #[arg(long, default_value_t = 20)]
    frames_per_burst: usize,
    /// Square sensor size in pixels (scales the intrinsics).
    #[arg(long)]
    sensor: Option<usize>,
    /// Hide fiducial I (0, 1 or 2) under a cold patch in every frame.
    #[arg(long)]
    occlude_fiducial: Option<usize>,
    /// True-temperature sample pixels per frame in truth.json.
    #[arg(long, default_value_t = 256)]
    truth_samples: usize,
    /// Set the heating for this contrast-to-noise ratio (front step / NETD); the
    /// scenario's own heating otherwise.
    #[arg(long)]
    cnr: Option<f64>,
    /// The wing's nuisances: `flight` (heater ripple, spars, overshoot, 0.8 mm
    /// conduction; the flight scenarios' default), `mild` or `none`.
    #[arg(long)]
    nuisance: Option<String>,
    /// Also write contrast-stretched 8-bit PNG previews (first frame of each burst,
    /// the same after a perfect two-point correction and noise-free, both
    /// histogram-equalised, and a mid plate) to OUTDIR/preview/.
    #[arg(long)]
    preview: bool,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let opts = SimOptions {
        seed: a.seed,
        bursts: a.bursts,
        frames_per_burst: a.frames_per_burst,
        sensor_px: a.sensor,
        occlude_fiducial: a.occlude_fiducial,
        truth_samples: a.truth_samples,
        cnr: a.cnr,
        jitter: None,
        nuisance: match a.nuisance.as_deref() {
            None => None,
            Some("flight") => Some(Nuisance::FLIGHT),
            Some("mild") => Some(Nuisance::MILD),
            Some("none") => Some(Nuisance::NONE),
            Some(other) => anyhow::bail!("--nuisance {other}: expected flight, mild or none"),
        },
    };
    let t0 = Instant::now();
    let mut cam = SimCamera::new(&a.scenario, opts).context("building the simulated camera")?;
    let truth = write_camera_bundle(&mut cam, &a.outdir)
        .with_context(|| format!("writing the bundle to {}", a.outdir.display()))?;
    let n = cam.n_frames();
    eprintln!(
        "irfront-sim: {} frames of {}x{} ({}) in {:.2} s; dominant x/c per burst: {:?}",
        n,
        truth.width,
        truth.height,
        truth.scenario,
        t0.elapsed().as_secs_f64(),
        truth
            .bursts
            .iter()
            .map(|b| b.dominant_xc)
            .collect::<Vec<_>>()
    );
    if a.preview {
        let dir = a.outdir.join("preview");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut img = Image::new(truth.width, truth.height, 0u16);
        for b in 0..a.bursts {
            let i = b * a.frames_per_burst;
            cam.render_frame(i, &mut img);
            write_preview_png(&dir.join(format!("frame_{i:05}.png")), &img)?;
            let nuc = corrected(&img, cam.sensor().gain(), cam.sensor().offset());
            write_equalized_png(&dir.join(format!("frame_{i:05}_nuc_eq.png")), &nuc)?;
            let ideal = cam.ideal_image(4.0);
            write_equalized_png(&dir.join(format!("frame_{i:05}_ideal_eq.png")), &ideal)?;
        }
        let plates = cam.plates();
        if let Some((t, frames)) = plates.get(1) {
            write_preview_png(&dir.join(format!("plate_{t:.0}C.png")), &frames[0])?;
        }
    }
    Ok(())
}
