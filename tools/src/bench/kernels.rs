//! (b) Each kernel and stage on its own, on the data of every frame: the frame's
//! radiometry output (°C image) feeds the filters and the fiducial detector, the raw
//! frame feeds `equalize_u16`, the variation image and the frame's own grid map feed
//! the Lanczos remap, the frame's detected quads feed the pose solver.

use std::time::{Duration, Instant};

use heapless::Vec as HVec;
use irfront_core::Image;
use irfront_core::burst::{BurstAverager, HumanImage, SuperResolver};
use irfront_core::camera::CameraModel;
use irfront_core::fiducial::{FiducialDetector, MAX_CANDIDATES};
use irfront_core::front::FrontDetector;
use irfront_core::kernels::histeq::HistEq;
use irfront_core::kernels::{DecimatedGaussian, GaussianBlur, median3, median5, sobel};
use irfront_core::pose::PoseSolver;
use irfront_core::quad::Quad;
use irfront_core::radiometry::Radiometry;
use irfront_core::records::{FrontLine, PoseEstimate};
use irfront_core::resample::{GridMap, Lanczos, MAP_TOL_PX};
use irfront_core::stats::FrameStats;
use irfront_core::surface::Surface;
use serde::Serialize;

use super::data::BenchData;
use super::error::BenchError;
use super::stats::Timing;

/// The kernels measured, in table order: `(id, description)`.
///
/// The burst rows: `remap_acc` is the remap with the fused burst accumulation (what the
/// pipeline runs; minus `remap` it is the per-frame accumulation cost), `burst_add` the
/// accumulation alone on a finished grid image (unfused, an upper bound of the fused
/// cost), `burst_finish` the burst average + human image from the sums
/// (`HumanImage::render_burst`, with the simulator's true front as the burst front), and
/// `burst_products_20` per sample `20 × burst_add + burst_finish` of the same frame:
/// the per-burst cost of a 20-frame burst with the unfused accumulation (upper bound).
/// Not included: `BurstStats::finish` and the median front (< 0.1 ms; in
/// `pipeline: finish_burst`).
pub const KERNELS: [(&str, &str); 26] = [
    ("gauss_s2", "GaussianBlur σ2 (f32)"),
    ("gauss_s8", "GaussianBlur σ8 (f32)"),
    ("gauss_s24", "GaussianBlur σ24 (f32)"),
    ("median3", "median 3×3 (f32)"),
    ("median5", "median 5×5 (f32)"),
    ("sobel", "Sobel gx+gy (f32)"),
    ("histeq_f32", "HistEq f32 | cv 8-bit"),
    ("equalize_u16", "equalize_u16 | cv 8-bit"),
    ("map_build", "grid map build"),
    ("remap", "Lanczos remap → grid"),
    ("fiducial_full", "fiducials full frame"),
    ("fiducial_tracked", "fiducials tracked"),
    ("pose", "pose (ident+PnP) | solvePnP"),
    ("radiometry", "radiometry stage"),
    ("remap_acc", "remap + burst accumulate"),
    ("burst_add", "burst accumulate (unfused)"),
    ("burst_finish", "burst average + human image"),
    ("burst_products_20", "burst products (20 frames)"),
    ("lowpass_dec_s24", "low-pass σ24 decimated | cv σ24"),
    ("front", "front detect + stats (grid)"),
    ("front_equalise", "  front: equalise"),
    ("front_median", "  front: median"),
    ("front_lowpass", "  front: low-pass"),
    ("front_gradient", "  front: gradient+projection"),
    ("front_select", "  front: selection"),
    ("superres_x2", "superres ×2 remap+acc (opt.)"),
];

/// Frames per burst of the `burst_products_20` row.
pub const BURST_FRAMES: usize = 20;

/// One kernel's timing at one thread count.
#[derive(Debug, Clone, Serialize)]
pub struct KernelTiming {
    /// Kernel id (see [`KERNELS`]).
    pub id: &'static str,
    /// Rayon threads.
    pub threads: usize,
    /// Wall time per call.
    pub timing: Timing,
}

/// What the OpenCV side needs of one frame (the same data our kernels ran on).
#[derive(Debug, Clone)]
pub struct ExportFrame {
    /// Index into [`BenchData::frames`].
    pub index: usize,
    /// Radiometry output, °C.
    pub temp: Image<f32>,
    /// Variation image (remap input).
    pub var: Image<f32>,
    /// The frame's grid map, `[u, v]` per grid cell (NaN = invalid).
    pub map: Vec<[f32; 2]>,
    /// Grid width and height of the map.
    pub map_size: (usize, usize),
    /// The 12 corners the pose used (rig order), if the frame had a pose.
    pub pnp_corners: Option<[[f64; 2]; 12]>,
}

/// The quads the next frame tracks: the pose's three fiducials (like the pipeline's
/// `set_tracks`), or every candidate without a pose.
fn set_tracks(
    prev: &mut HVec<Quad, MAX_CANDIDATES>,
    est: Option<&PoseEstimate>,
    quads: &HVec<Quad, MAX_CANDIDATES>,
) {
    prev.clear();
    match est {
        Some(e) => {
            for f in 0..3 {
                let mut c = [[0.0; 2]; 4];
                c.copy_from_slice(&e.corners_px[4 * f..4 * f + 4]);
                let _ = prev.push(Quad::from_corners(c, 1.0, 0.0));
            }
        }
        None => prev.clone_from(quads),
    }
}

/// Times every kernel once per frame (after one untimed call on frame 0) in the
/// current rayon pool; returns the timings and, if `export` > 0, the data of the
/// first `export` frames for the OpenCV side.
pub fn run_kernels(
    data: &BenchData,
    threads: usize,
    export: usize,
) -> Result<(Vec<KernelTiming>, Vec<ExportFrame>), BenchError> {
    let rig = &data.rig;
    let (w, h) = (rig.camera.width, rig.camera.height);
    let mut radiometry = Radiometry::new(&data.calib, &rig.processing)?;
    let mut blurs = [
        GaussianBlur::new(w, h, 2.0)?,
        GaussianBlur::new(w, h, 8.0)?,
        GaussianBlur::new(w, h, 24.0)?,
    ];
    let mut decimated = DecimatedGaussian::new(w, h, 24.0)?;
    let mut histeq = HistEq::new(w, h);
    let mut fid = FiducialDetector::new(rig, w, h)?;
    let valid = rig.to_valid()?;
    let mut solver = PoseSolver::new(&valid)?;
    let camera = CameraModel::from(&rig.camera);
    let surface = Surface::from_spec(rig.model.surface.as_ref());
    let mut map = GridMap::new(rig);
    let lanczos = Lanczos::new(rig.processing.lanczos_a)?;
    let g = map.grid();

    let (mut temp, mut var) = (Image::new(w, h, 0f32), Image::new(w, h, 0f32));
    let (mut out, mut gy) = (Image::new(w, h, 0f32), Image::new(w, h, 0f32));
    let mut out16 = Image::new(w, h, 0u16);
    let mut grid_img = Image::new(g.width, g.height, f32::NAN);
    let mut grid_acc = Image::new(g.width, g.height, f32::NAN);
    let mut fused = BurstAverager::new(g.width, g.height);
    // The optional super-resolver (`[processing] superres_factor = 2`): map build,
    // Lanczos remap onto the 2× grid and accumulation, per frame.
    let mut superres = SuperResolver::new(rig, 2)?;
    let mut alone = BurstAverager::new(g.width, g.height);
    let mut average = Image::new(g.width, g.height, f32::NAN);
    let mut human_img = Image::new(g.width, g.height, 0u16);
    let mut human: Option<HumanImage> = None;
    let mut true_front = FrontLine::new(g.height);
    for (x, t) in true_front.x_mm.iter_mut().zip(&data.true_front_x_mm) {
        *x = t.map_or(f32::NAN, |t| t as f32);
    }
    // The front detector as the pipeline builds it: its low-pass matched to the
    // sensor footprint at the first posed frame.
    let mut front_det: Option<FrontDetector> = None;
    let mut front = FrontLine::new(g.height);
    let mut frame_stats = FrameStats::for_rig(rig)?;
    let mut quads: HVec<Quad, MAX_CANDIDATES> = HVec::new();
    let mut tracked: HVec<Quad, MAX_CANDIDATES> = HVec::new();
    let mut prev: HVec<Quad, MAX_CANDIDATES> = HVec::new();
    let mut samples: Vec<Vec<Duration>> = vec![Vec::new(); KERNELS.len()];
    let mut exports = Vec::new();

    // Frame 0 twice: the first pass is the warm-up and is discarded.
    let order = std::iter::once(0).chain(0..data.frames.len());
    for (pass, i) in order.enumerate() {
        let raw = &data.frames[i];
        let fs = data.infos[i].freestream_c;
        let mut times = [Duration::ZERO; KERNELS.len()];
        let mut time = |k: usize, f: &mut dyn FnMut() -> Result<(), BenchError>| {
            let t = Instant::now();
            let r = f();
            times[k] = t.elapsed();
            r
        };
        time(13, &mut || {
            radiometry.process(raw, fs, &mut temp, &mut var)?;
            Ok(())
        })?;
        for (k, b) in blurs.iter_mut().enumerate() {
            time(k, &mut || Ok(b.process(&temp, &mut out)?))?;
        }
        time(18, &mut || Ok(decimated.process(&temp, &mut out)?))?;
        time(3, &mut || Ok(median3(&temp, &mut out)?))?;
        time(4, &mut || Ok(median5(&temp, &mut out)?))?;
        time(5, &mut || Ok(sobel(&temp, &mut out, &mut gy)?))?;
        time(6, &mut || Ok(histeq.process(&temp, &mut out)?))?;
        time(7, &mut || Ok(histeq.equalize_u16(raw, &mut out16)?))?;
        time(10, &mut || {
            fid.detect_full(&temp, &mut quads)?;
            Ok(())
        })?;
        let mut est = None;
        time(12, &mut || {
            est = solver.solve(&quads).ok();
            Ok(())
        })?;
        // Track as the pipeline does: the previous frame's three identified fiducials
        // (this frame's on the first frame; all candidates when there is no pose).
        if prev.is_empty() {
            set_tracks(&mut prev, est.as_ref(), &quads);
        }
        time(11, &mut || {
            fid.detect_tracked(&temp, &prev, &mut tracked)?;
            Ok(())
        })?;
        set_tracks(&mut prev, est.as_ref(), &quads);
        if let Some(e) = &est {
            time(8, &mut || {
                // As the pipeline builds it (`resample::MAP_TOL_PX`).
                map.build_interpolated(&camera, &e.pose, &surface, MAP_TOL_PX);
                Ok(())
            })?;
            time(9, &mut || Ok(lanczos.remap(&var, &map, &mut grid_img)?))?;
            if fused.frames() >= BURST_FRAMES {
                fused.reset();
            }
            time(14, &mut || {
                Ok(lanczos.remap_accumulate(&var, &map, &mut grid_acc, &mut fused)?)
            })?;
            if alone.frames() >= BURST_FRAMES {
                alone.reset();
            }
            time(15, &mut || Ok(alone.add(&grid_img)?))?;
            // Reset (outside the timing) so the sums never outgrow one burst.
            superres.reset();
            time(25, &mut || {
                Ok(superres.add_frame(&var, &camera, &e.pose, &surface)?)
            })?;
            if human.is_none() {
                let sigma = HumanImage::sigma_grid_px(&map, rig.processing.lowpass_sigma_px);
                human = sigma.and_then(|s| HumanImage::new(g, s).ok());
            }
            if let Some(h) = human.as_mut() {
                time(16, &mut || {
                    h.render_burst(&alone, &true_front, None, &mut average, &mut human_img)?;
                    Ok(())
                })?;
                times[17] = times[15] * BURST_FRAMES as u32 + times[16];
            }
            if front_det.is_none() {
                let s = map.grid_px_per_sensor_px().unwrap_or(1.0);
                let sigma = FrontDetector::sigma_for_footprint(rig, s);
                front_det = Some(FrontDetector::with_lowpass_sigma(&valid, sigma)?);
            }
            if let Some(det) = front_det.as_mut() {
                let t = Instant::now();
                let st = det.detect(&grid_img, &mut front)?;
                frame_stats.compute(&front);
                times[19] = t.elapsed();
                let ft = st.timings;
                times[20] = ft.equalise;
                times[21] = ft.median;
                times[22] = ft.lowpass;
                times[23] = ft.gradient;
                times[24] = ft.select;
            }
        }
        if pass == 0 {
            continue;
        }
        for (k, s) in samples.iter_mut().enumerate() {
            // Without a pose there is no map: those are not sampled.
            let needs_pose = k == 8 || k == 9 || (14..=17).contains(&k) || k >= 19;
            let needs_human = k == 16 || k == 17;
            if (est.is_some() || !needs_pose) && !(needs_human && human.is_none()) {
                s.push(times[k]);
            }
        }
        if exports.len() < export && est.is_some() {
            exports.push(ExportFrame {
                index: i,
                temp: temp.clone(),
                var: var.clone(),
                map: map.positions().to_vec(),
                map_size: (g.width, g.height),
                pnp_corners: est.map(|e| e.corners_px),
            });
        }
    }
    let timings = KERNELS
        .iter()
        .zip(&samples)
        .map(|((id, _), s)| KernelTiming {
            id,
            threads,
            timing: Timing::from_durations(s),
        })
        .collect();
    Ok((timings, exports))
}
