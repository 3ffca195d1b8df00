//! The fiducial detection stage: full search, tracked search, and the tracking state.

use heapless::Vec as HVec;

use crate::CoreError;
use crate::image::Image;
use crate::quad::Quad;
use crate::rig::Rig;

use super::config::FiducialConfig;
use super::motion::Motion;
use super::polygon::mean_side;
use super::prefilter::HighPass;
use super::search::{Searcher, merge};
use super::{DetectStats, MAX_CANDIDATES, MAX_TRACKS, MIN_LOCK, SearchMode, TrackCounts};

/// Smallest tracking window side, px.
const MIN_WINDOW: usize = 48;
/// Ratio between consecutive tracking window sizes.
const WINDOW_GROWTH: f64 = 1.5;
/// A quad found in a window is the tracked fiducial only if its mean side is within
/// this ratio of the track's (either way).
const SIDE_RATIO: f64 = 1.4;
/// A quad of a full search continues a track (keeps its motion history) when it lies
/// within this many of the track's sides of the prediction, plus the track's reach.
const CONTINUE_SIDES: f64 = 1.0;

/// Where one track is searched for in the next frame.
#[derive(Debug, Clone, Copy)]
struct Plan {
    /// The track's last quad.
    quad: Quad,
    /// Its predicted centroid, px.
    predicted: [f64; 2],
    /// How far (either axis) from `predicted` it may be, px.
    reach: f64,
}

/// One preallocated tracking window size.
#[derive(Debug, Clone)]
struct Window {
    searcher: Searcher,
    src: Image<f32>,
}

/// The fiducial detector for one sensor size; see the [module docs](super).
#[derive(Debug, Clone)]
pub struct FiducialDetector {
    cfg: FiducialConfig,
    width: usize,
    height: usize,
    full: Searcher,
    /// Square tracking windows, smallest first (sizes grow by [`WINDOW_GROWTH`]).
    windows: Vec<Window>,
    tracks: HVec<Quad, MAX_TRACKS>,
    /// The motion of each of `tracks` (same order).
    motion: HVec<Motion, MAX_TRACKS>,
    found: HVec<Quad, MAX_CANDIDATES>,
    counts: TrackCounts,
}

impl FiducialDetector {
    /// A detector for `width × height` temperature images with defaults from the rig
    /// ([`FiducialConfig::from_rig`]).
    pub fn new(rig: &Rig, width: usize, height: usize) -> Result<Self, CoreError> {
        Self::with_config(FiducialConfig::from_rig(rig), width, height)
    }

    /// A detector with explicit settings.
    pub fn with_config(
        cfg: FiducialConfig,
        width: usize,
        height: usize,
    ) -> Result<Self, CoreError> {
        cfg.validate()?;
        if width < 16 || height < 16 {
            return Err(CoreError::InvalidParameter {
                name: "width/height",
                value: width.min(height) as f64,
                reason: "the image must be at least 16x16",
            });
        }
        if let Some(cam) = &cfg.camera {
            if (cam.width, cam.height) != (width, height) {
                return Err(CoreError::SizeMismatch {
                    what: "FiducialConfig.camera vs detector size",
                    expected_w: width,
                    expected_h: height,
                    got_w: cam.width,
                    got_h: cam.height,
                });
            }
        }
        let largest = cfg.track_window_px.min(width).min(height);
        let mut windows = Vec::new();
        let mut side = MIN_WINDOW.min(largest) as f64;
        loop {
            let s = (side.round() as usize).min(largest);
            windows.push(Window {
                searcher: Searcher::new(&cfg, HighPass::Mean, s, s)?,
                src: Image::new(s, s, 0.0),
            });
            if s >= largest {
                break;
            }
            side *= WINDOW_GROWTH;
        }
        Ok(Self {
            cfg,
            width,
            height,
            full: Searcher::new(&cfg, HighPass::Blur, width, height)?,
            windows,
            tracks: HVec::new(),
            motion: HVec::new(),
            found: HVec::new(),
            counts: TrackCounts::default(),
        })
    }

    /// The settings in use.
    pub fn config(&self) -> &FiducialConfig {
        &self.cfg
    }

    /// Bytes of scratch held (constant after `new`).
    pub fn scratch_bytes(&self) -> usize {
        self.full.scratch_bytes()
            + self
                .windows
                .iter()
                .map(|w| w.searcher.scratch_bytes() + w.src.bytes())
                .sum::<usize>()
    }

    /// The quads the next [`FiducialDetector::detect`] will track (empty: full search).
    pub fn tracks(&self) -> &[Quad] {
        &self.tracks
    }

    /// Where the next [`FiducialDetector::detect`] expects each track (same order as
    /// [`FiducialDetector::tracks`]): predicted centroid and reach, px.
    pub fn predictions(&self) -> impl Iterator<Item = ([f64; 2], f64)> + '_ {
        self.motion.iter().map(|m| (m.predict(), m.reach_px()))
    }

    /// How the frames given to [`FiducialDetector::detect`] since `new` were searched
    /// (for diagnostics: tracked vs full-search frames and the pixels each cost).
    pub fn counts(&self) -> TrackCounts {
        self.counts
    }

    /// Tracks the three fiducials a pose used: its 12 corners in rig order
    /// (fiducial-major, [`crate::records::PoseEstimate::corners_px`]), through
    /// [`Self::set_tracks`].
    pub fn track_pose_corners(&mut self, corners: &[[f64; 2]; 12]) {
        let mut used = [Quad::from_corners([[0.0; 2]; 4], 0.0, 0.0); 3];
        for (f, q) in used.iter_mut().enumerate() {
            let mut c = [[0.0; 2]; 4];
            c.copy_from_slice(&corners[4 * f..4 * f + 4]);
            *q = Quad::from_corners(c, 1.0, 0.0);
        }
        self.set_tracks(&used);
    }

    /// Replaces the tracked quads (e.g. with the three that pose identification used);
    /// at most [`MAX_TRACKS`] are kept. A quad at the place of a current track keeps
    /// that track's motion history; any other starts a new one.
    pub fn set_tracks(&mut self, quads: &[Quad]) {
        let old_q = self.tracks.clone();
        let old_m = self.motion.clone();
        self.tracks.clear();
        self.motion.clear();
        for q in quads.iter().take(MAX_TRACKS) {
            let tol = 0.3 * mean_side(&q.corners);
            let m = old_q
                .iter()
                .zip(&old_m)
                .filter(|(o, _)| dist(o.centroid, q.centroid) < tol)
                .min_by(|a, b| {
                    dist(a.0.centroid, q.centroid).total_cmp(&dist(b.0.centroid, q.centroid))
                })
                .map(|(_, m)| *m)
                .unwrap_or_else(|| Motion::new(q.centroid, self.prior_reach(q)));
            let _ = self.tracks.push(*q);
            let _ = self.motion.push(m);
        }
    }

    /// Forgets the tracks: the next [`FiducialDetector::detect`] searches the full frame.
    pub fn reset_tracking(&mut self) {
        self.tracks.clear();
        self.motion.clear();
    }

    /// Detects the fiducials in `temp` (°C, sensor-sized) into `out` (best score first).
    ///
    /// Tracks automatically: if the previous call found at least [`MIN_LOCK`] quads,
    /// only windows around their predicted places are searched (with a full-frame
    /// fallback); otherwise the full frame is searched. The quads found become the next
    /// call's tracks; those that continue a track (found at its predicted place) update
    /// its motion, so the windows follow the observed frame-to-frame motion.
    pub fn detect(
        &mut self,
        temp: &Image<f32>,
        out: &mut HVec<Quad, MAX_CANDIDATES>,
    ) -> Result<DetectStats, CoreError> {
        let stats = if self.tracks.len() >= MIN_LOCK {
            let mut plans: HVec<Plan, MAX_TRACKS> = HVec::new();
            for (q, m) in self.tracks.iter().zip(&self.motion) {
                let _ = plans.push(Plan {
                    quad: *q,
                    predicted: m.predict(),
                    reach: m.reach_px(),
                });
            }
            self.search_plans(temp, &plans, out)?
        } else {
            self.detect_full(temp, out)?
        };
        self.counts.add(&stats);
        self.continue_tracks(out);
        Ok(stats)
    }

    /// Makes the quads of `out` the tracks (if at least [`MIN_LOCK`]): each takes the
    /// motion of the old track it continues (nearest prediction, within the track's
    /// reach plus [`CONTINUE_SIDES`] sides), updated with its centroid.
    fn continue_tracks(&mut self, out: &HVec<Quad, MAX_CANDIDATES>) {
        let old_m = self.motion.clone();
        self.tracks.clear();
        self.motion.clear();
        if out.len() < MIN_LOCK {
            return;
        }
        // For each old track, the quad of `out` it continues.
        let mut cont: [Option<usize>; MAX_CANDIDATES] = [None; MAX_CANDIDATES];
        for (ti, m) in old_m.iter().enumerate() {
            let p = m.predict();
            let best = out
                .iter()
                .enumerate()
                .filter(|(qi, _)| cont[*qi].is_none())
                .map(|(qi, q)| (qi, dist(q.centroid, p), mean_side(&q.corners)))
                .filter(|&(_, d, side)| d < CONTINUE_SIDES * side + m.reach_px())
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((qi, _, _)) = best {
                cont[qi] = Some(ti);
            }
        }
        for (qi, q) in out.iter().take(MAX_TRACKS).enumerate() {
            let m = match cont[qi] {
                Some(ti) => {
                    let mut m = old_m[ti];
                    m.update(q.centroid);
                    m
                }
                None => Motion::new(q.centroid, self.prior_reach(q)),
            };
            let _ = self.tracks.push(*q);
            let _ = self.motion.push(m);
        }
    }

    /// The reach of a track with no motion observed yet, px.
    fn prior_reach(&self, q: &Quad) -> f64 {
        self.cfg.track_match_frac * mean_side(&q.corners)
    }

    /// Searches the whole frame, ignoring and not touching the tracking state.
    pub fn detect_full(
        &mut self,
        temp: &Image<f32>,
        out: &mut HVec<Quad, MAX_CANDIDATES>,
    ) -> Result<DetectStats, CoreError> {
        self.check_input(temp)?;
        out.clear();
        let mut stats = DetectStats::default();
        self.full
            .run(temp, &self.cfg, [0.0, 0.0], out, &mut stats)?;
        finish(out, &mut stats);
        Ok(stats)
    }

    /// Searches only windows around `previous` (at most [`MAX_TRACKS`] are used; each
    /// expected where it was, with the prior reach of a new track); if any of them is
    /// not found again, searches the full frame instead (`stats.mode` says which).
    /// Does not touch the tracking state.
    pub fn detect_tracked(
        &mut self,
        temp: &Image<f32>,
        previous: &[Quad],
        out: &mut HVec<Quad, MAX_CANDIDATES>,
    ) -> Result<DetectStats, CoreError> {
        let mut plans: HVec<Plan, MAX_TRACKS> = HVec::new();
        for q in previous.iter().take(MAX_TRACKS) {
            let _ = plans.push(Plan {
                quad: *q,
                predicted: q.centroid,
                reach: self.prior_reach(q),
            });
        }
        self.search_plans(temp, &plans, out)
    }

    /// Searches one window per plan; falls back to the full frame if any plan's
    /// fiducial is not found in its window.
    fn search_plans(
        &mut self,
        temp: &Image<f32>,
        plans: &[Plan],
        out: &mut HVec<Quad, MAX_CANDIDATES>,
    ) -> Result<DetectStats, CoreError> {
        self.check_input(temp)?;
        out.clear();
        let mut stats = DetectStats {
            mode: SearchMode::Tracked,
            ..DetectStats::default()
        };
        let mut all_found = !plans.is_empty();
        for plan in plans {
            let Some((wi, origin)) = self.window_for(plan) else {
                all_found = false;
                break;
            };
            let win = &mut self.windows[wi];
            let (ww, wh) = win.src.size();
            stats.window_px = stats.window_px.max(ww);
            for y in 0..wh {
                let src = &temp.row(origin[1] + y)[origin[0]..origin[0] + ww];
                win.src.row_mut(y).copy_from_slice(src);
            }
            self.found.clear();
            let off = [origin[0] as f64, origin[1] as f64];
            win.searcher
                .run(&win.src, &self.cfg, off, &mut self.found, &mut stats)?;
            let side = mean_side(&plan.quad.corners);
            let gate = plan.reach + refine_margin(side);
            let hit = self.found.iter().any(|q| {
                let s = mean_side(&q.corners);
                (q.centroid[0] - plan.predicted[0]).abs() <= gate
                    && (q.centroid[1] - plan.predicted[1]).abs() <= gate
                    && s <= SIDE_RATIO * side
                    && side <= SIDE_RATIO * s
            });
            if !hit {
                all_found = false;
                break;
            }
            for q in &self.found {
                merge(out, *q);
            }
        }
        if !all_found {
            out.clear();
            let (pixels, window_px) = (stats.pixels_searched, stats.window_px);
            stats = DetectStats {
                mode: SearchMode::TrackedFallback,
                pixels_searched: pixels,
                window_px,
                ..DetectStats::default()
            };
            self.full
                .run(temp, &self.cfg, [0.0, 0.0], out, &mut stats)?;
        }
        finish(out, &mut stats);
        Ok(stats)
    }

    /// The smallest window that holds the plan's quad, moved to its predicted place,
    /// with the refinement's margin plus the plan's reach on every side (the largest
    /// window if none does), and its top-left corner (clamped to the image, which
    /// loses nothing: no fiducial lies outside it); `None` for a non-finite quad.
    fn window_for(&self, plan: &Plan) -> Option<(usize, [usize; 2])> {
        let q = &plan.quad;
        let margin = refine_margin(mean_side(&q.corners)) + plan.reach;
        let shift = [
            plan.predicted[0] - q.centroid[0],
            plan.predicted[1] - q.centroid[1],
        ];
        let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for c in &q.corners {
            u0 = u0.min(c[0] + shift[0]);
            v0 = v0.min(c[1] + shift[1]);
            u1 = u1.max(c[0] + shift[0]);
            v1 = v1.max(c[1] + shift[1]);
        }
        if !(u0.is_finite() && v0.is_finite() && u1.is_finite() && v1.is_finite()) {
            return None;
        }
        let need = (u1 - u0).max(v1 - v0) + 2.0 * margin;
        let wi = self
            .windows
            .iter()
            .position(|w| w.src.width() as f64 >= need)
            .unwrap_or(self.windows.len() - 1);
        let win = self.windows[wi].src.width();
        let place = |lo: f64, hi: f64, size: usize| -> usize {
            let start = (0.5 * (lo + hi) - 0.5 * win as f64).round();
            start.clamp(0.0, size.saturating_sub(win) as f64) as usize
        };
        Some((wi, [place(u0, u1, self.width), place(v0, v1, self.height)]))
    }

    fn check_input(&self, temp: &Image<f32>) -> Result<(), CoreError> {
        if temp.size() != (self.width, self.height) {
            return Err(CoreError::SizeMismatch {
                what: "FiducialDetector input",
                expected_w: self.width,
                expected_h: self.height,
                got_w: temp.width(),
                got_h: temp.height(),
            });
        }
        Ok(())
    }
}

/// Room the edge refinement needs around a quad of mean side `side`, px.
fn refine_margin(side: f64) -> f64 {
    (0.3 * side).max(16.0)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn finish(out: &mut HVec<Quad, MAX_CANDIDATES>, stats: &mut DetectStats) {
    out.sort_unstable_by(|a, b| b.score.total_cmp(&a.score));
    stats.candidates = out.len();
}
