//! One search over one image (the full sensor or a tracking window): pre-filter,
//! multi-threshold border following, RDP to quads, acceptance tests, refinement, and
//! merging of the duplicates the threshold levels produce.

use heapless::Vec as HVec;
use rayon::prelude::*;

use crate::CoreError;
use crate::image::Image;
use crate::quad::Quad;

use super::config::FiducialConfig;
use super::contour::BorderTracer;
use super::polygon::{
    MAX_POLY, Reject, check_shape, fit_rms, mean_side, orient_ccw_displayed, rdp_closed, to_quad,
};
use super::prefilter::{HighPass, Prefilter};
use super::refine::EdgeRefiner;
use super::{DetectStats, MAX_CANDIDATES};

/// Candidates closer than this fraction of their side are the same fiducial.
const MERGE_FRAC: f64 = 0.3;

/// A candidate refined with edge residuals below this is not refined again from
/// another level (typical clean edges: 0.005–0.02 px).
const CLEAN_EDGE_RMS_PX: f32 = 0.1;

/// Most coarse quads kept per threshold level (a frame holds three fiducials and a
/// few distractors; further ones at the same level are dropped and counted as
/// `rejected_not_quad`).
pub const MAX_COARSE_PER_LEVEL: usize = 48;

/// Full-frame searches trace the threshold levels on this many border tracers at once
/// (one per core of the target; each holds a `width × height` mark buffer). The coarse
/// quads are then refined and merged serially in level order, so the result does not
/// depend on the thread count.
const FULL_TRACERS: usize = 2;

/// Pixels per rayon task of the peak search.
const PEAK_CHUNK: usize = 1 << 15;

/// What tracing one threshold level produced.
#[derive(Debug, Clone, Default)]
struct LevelOut {
    quads: HVec<[[f64; 2]; 4], MAX_COARSE_PER_LEVEL>,
    stats: DetectStats,
}

/// Filters and buffers for searching images of one size.
#[derive(Debug, Clone)]
pub struct Searcher {
    n_levels: usize,
    pre: Prefilter,
    tracers: Vec<BorderTracer>,
    levels: Vec<LevelOut>,
    refiner: EdgeRefiner,
}

impl Searcher {
    /// A searcher for `width × height` images: the full-frame kind (`HighPass::Blur`,
    /// `cfg.n_levels` levels) or a tracking window (`HighPass::Mean`,
    /// `cfg.track_levels` levels).
    pub fn new(
        cfg: &FiducialConfig,
        highpass: HighPass,
        width: usize,
        height: usize,
    ) -> Result<Self, CoreError> {
        // A border of a quad of the largest accepted side, with slack for noise.
        let max_points = (8.0 * cfg.max_side_px).ceil() as usize + 64;
        let (n_levels, n_tracers) = match highpass {
            HighPass::Blur => (cfg.n_levels, FULL_TRACERS.min(cfg.n_levels)),
            // A window is small: one tracer, no task overhead.
            HighPass::Mean => (cfg.track_levels, 1),
        };
        Ok(Self {
            n_levels,
            pre: Prefilter::new(cfg, highpass, width, height)?,
            tracers: (0..n_tracers)
                .map(|_| BorderTracer::new(width, height, max_points))
                .collect(),
            levels: vec![LevelOut::default(); n_levels],
            refiner: EdgeRefiner::new(cfg.max_side_px),
        })
    }

    /// `(width, height)` searched.
    pub fn size(&self) -> (usize, usize) {
        self.pre.size()
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.pre.scratch_bytes()
            + self
                .tracers
                .iter()
                .map(|t| t.scratch_bytes())
                .sum::<usize>()
            + self.levels.capacity() * core::mem::size_of::<LevelOut>()
            + self.refiner.scratch_bytes()
    }

    /// Searches `src` (°C, this searcher's size) and merges the quads found, shifted by
    /// `offset` px, into `out`.
    pub fn run(
        &mut self,
        src: &Image<f32>,
        cfg: &FiducialConfig,
        offset: [f64; 2],
        out: &mut HVec<Quad, MAX_CANDIDATES>,
        stats: &mut DetectStats,
    ) -> Result<(), CoreError> {
        self.pre.process(src)?;
        let (w, h) = self.pre.size();
        stats.pixels_searched += w * h;
        let peak = self
            .pre
            .filtered
            .as_slice()
            .par_chunks(PEAK_CHUNK)
            .map(|c| c.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b)))
            .reduce(|| f32::NEG_INFINITY, f32::max);
        if !(peak.is_finite() && peak > 0.0) {
            return Ok(());
        }
        let (lo, hi) = cfg.level_range;
        let n = self.n_levels;
        let filtered = &self.pre.filtered;
        // Tracing: contiguous groups of levels, one group per tracer, in parallel.
        let per = n.div_ceil(self.tracers.len());
        self.levels
            .par_chunks_mut(per)
            .zip(self.tracers.par_iter_mut())
            .enumerate()
            .for_each(|(gi, (group, tracer))| {
                for (k, lv) in group.iter_mut().enumerate() {
                    let li = gi * per + k;
                    let f = if n == 1 {
                        0.5 * (lo + hi)
                    } else {
                        lo + (hi - lo) * li as f32 / (n - 1) as f32
                    };
                    trace_level(tracer, filtered, f * peak, cfg, lv);
                }
            });
        // Refinement and merging, serially in level order.
        for lv in &self.levels {
            stats.add_shape_counts(&lv.stats);
            for q in &lv.quads {
                if has_clean_duplicate(out, q, offset) {
                    stats.duplicates += 1;
                    continue;
                }
                let Some(r) = self
                    .refiner
                    .refine(&self.pre.gx, &self.pre.gy, q, cfg, offset)
                else {
                    stats.rejected_refine += 1;
                    continue;
                };
                let mut corners = r.corners;
                for p in &mut corners {
                    p[0] += offset[0];
                    p[1] += offset[1];
                }
                merge(
                    out,
                    Quad::from_corners(corners, r.score as f32, r.edge_rms_px as f32),
                );
            }
        }
        Ok(())
    }
}

/// Traces every border of `img` above `level` and keeps the coarse quads in `out`.
fn trace_level(
    tracer: &mut BorderTracer,
    img: &Image<f32>,
    level: f32,
    cfg: &FiducialConfig,
    out: &mut LevelOut,
) {
    let (w, h) = img.size();
    let min_len = (3.0 * cfg.min_side_px) as usize;
    let max_len = (6.0 * cfg.max_side_px) as usize;
    out.quads.clear();
    out.stats = DetectStats::default();
    tracer.begin(level);
    while let Some(c) = tracer.next(img) {
        if c.area2 >= 0 || c.overflow || c.len < min_len || c.len > max_len {
            continue;
        }
        if c.bbox[0] <= 0
            || c.bbox[1] <= 0
            || c.bbox[2] >= w as i32 - 1
            || c.bbox[3] >= h as i32 - 1
        {
            continue;
        }
        out.stats.contours += 1;
        match coarse_quad(tracer.points(), c.len, cfg) {
            Err(r) => out.stats.count(r),
            Ok(q) => {
                if out.quads.push(q).is_err() {
                    out.stats.rejected_not_quad += 1;
                }
            }
        }
    }
}

fn coarse_quad(
    pts: &[[i32; 2]],
    len: usize,
    cfg: &FiducialConfig,
) -> Result<[[f64; 2]; 4], Reject> {
    let mut poly: HVec<[f64; 2], MAX_POLY> = HVec::new();
    let eps = (cfg.rdp_frac * len as f64).max(1.5);
    if !rdp_closed(pts, eps, &mut poly) {
        return Err(Reject::NotQuad);
    }
    let mut q = to_quad(&poly).ok_or(Reject::NotQuad)?;
    check_shape(&q, cfg)?;
    orient_ccw_displayed(&mut q);
    let side = mean_side(&q);
    if fit_rms(pts, &q) > (cfg.max_fit_frac * side).max(0.75) {
        return Err(Reject::FitError);
    }
    Ok(q)
}

/// Whether `out` already holds a cleanly refined quad where the coarse quad `q`
/// (local coordinates, shifted by `offset`) lies. Refining it again from another
/// threshold level would converge to the same lines, so it is skipped; a duplicate of
/// a poorly refined candidate is refined and the better score kept.
fn has_clean_duplicate(
    out: &HVec<Quad, MAX_CANDIDATES>,
    q: &[[f64; 2]; 4],
    offset: [f64; 2],
) -> bool {
    let c = [
        q.iter().map(|p| p[0]).sum::<f64>() / 4.0 + offset[0],
        q.iter().map(|p| p[1]).sum::<f64>() / 4.0 + offset[1],
    ];
    let side = mean_side(q);
    out.iter().any(|e| {
        e.edge_rms_px <= CLEAN_EDGE_RMS_PX
            && (e.centroid[0] - c[0]).hypot(e.centroid[1] - c[1]) < MERGE_FRAC * side
    })
}

/// Adds `q` to `out`, or replaces the candidate at the same place if `q` scores
/// higher; a full list drops its lowest scorer for a better one.
pub fn merge(out: &mut HVec<Quad, MAX_CANDIDATES>, q: Quad) {
    let side = mean_side(&q.corners);
    for e in out.iter_mut() {
        let d = ((e.centroid[0] - q.centroid[0]).powi(2) + (e.centroid[1] - q.centroid[1]).powi(2))
            .sqrt();
        if d < MERGE_FRAC * side {
            if q.score > e.score {
                *e = q;
            }
            return;
        }
    }
    if let Err(q) = out.push(q) {
        if let Some(worst) = out
            .iter_mut()
            .min_by(|a, b| a.score.total_cmp(&b.score))
            .filter(|w| w.score < q.score)
        {
            *worst = q;
        }
    }
}
