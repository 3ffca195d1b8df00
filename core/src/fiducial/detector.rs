//! The fiducial detection stage: full search, tracked search, and the tracking state.

use heapless::Vec as HVec;

use crate::CoreError;
use crate::image::Image;
use crate::quad::Quad;
use crate::rig::Rig;

use super::config::FiducialConfig;
use super::polygon::mean_side;
use super::prefilter::HighPass;
use super::search::{Searcher, merge};
use super::{DetectStats, MAX_CANDIDATES, MAX_TRACKS, MIN_LOCK, SearchMode};

/// Smallest tracking window side, px.
const MIN_WINDOW: usize = 48;
/// Ratio between consecutive tracking window sizes.
const WINDOW_GROWTH: f64 = 1.5;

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
    found: HVec<Quad, MAX_CANDIDATES>,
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
            found: HVec::new(),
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

    /// Replaces the tracked quads (e.g. with the three that pose identification used);
    /// at most [`MAX_TRACKS`] are kept.
    pub fn set_tracks(&mut self, quads: &[Quad]) {
        self.tracks.clear();
        for q in quads.iter().take(MAX_TRACKS) {
            let _ = self.tracks.push(*q);
        }
    }

    /// Forgets the tracks: the next [`FiducialDetector::detect`] searches the full frame.
    pub fn reset_tracking(&mut self) {
        self.tracks.clear();
    }

    /// Detects the fiducials in `temp` (°C, sensor-sized) into `out` (best score first).
    ///
    /// Tracks automatically: if the previous call found at least [`MIN_LOCK`] quads,
    /// only windows around them are searched (with a full-frame fallback); otherwise
    /// the full frame is searched. The quads found become the next call's tracks.
    pub fn detect(
        &mut self,
        temp: &Image<f32>,
        out: &mut HVec<Quad, MAX_CANDIDATES>,
    ) -> Result<DetectStats, CoreError> {
        let prev = self.tracks.clone();
        let stats = if prev.len() >= MIN_LOCK {
            self.detect_tracked(temp, &prev, out)?
        } else {
            self.detect_full(temp, out)?
        };
        self.tracks.clear();
        if out.len() >= MIN_LOCK {
            for q in out.iter().take(MAX_TRACKS) {
                let _ = self.tracks.push(*q);
            }
        }
        Ok(stats)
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

    /// Searches only windows around `previous` (at most [`MAX_TRACKS`] are used); if
    /// any of them is not found again, or does not fit a window, searches the full
    /// frame instead (`stats.mode` says which). Does not touch the tracking state.
    pub fn detect_tracked(
        &mut self,
        temp: &Image<f32>,
        previous: &[Quad],
        out: &mut HVec<Quad, MAX_CANDIDATES>,
    ) -> Result<DetectStats, CoreError> {
        self.check_input(temp)?;
        out.clear();
        let mut stats = DetectStats {
            mode: SearchMode::Tracked,
            ..DetectStats::default()
        };
        let mut all_found = !previous.is_empty();
        for prev in previous.iter().take(MAX_TRACKS) {
            let Some((wi, origin)) = self.window_for(prev) else {
                all_found = false;
                break;
            };
            let win = &mut self.windows[wi];
            let (ww, wh) = win.src.size();
            for y in 0..wh {
                let src = &temp.row(origin[1] + y)[origin[0]..origin[0] + ww];
                win.src.row_mut(y).copy_from_slice(src);
            }
            self.found.clear();
            let off = [origin[0] as f64, origin[1] as f64];
            win.searcher
                .run(&win.src, &self.cfg, off, &mut self.found, &mut stats)?;
            let side = mean_side(&prev.corners);
            let tol = self.cfg.track_match_frac * side;
            let hit = self.found.iter().any(|q| {
                let d = ((q.centroid[0] - prev.centroid[0]).powi(2)
                    + (q.centroid[1] - prev.centroid[1]).powi(2))
                .sqrt();
                d < tol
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
            let pixels = stats.pixels_searched;
            stats = DetectStats {
                mode: SearchMode::TrackedFallback,
                pixels_searched: pixels,
                ..DetectStats::default()
            };
            self.full
                .run(temp, &self.cfg, [0.0, 0.0], out, &mut stats)?;
        }
        finish(out, &mut stats);
        Ok(stats)
    }

    /// The smallest window that holds `q` with a margin (for the refinement's
    /// reach and the motion between frames), and its top-left corner; `None` if no
    /// window fits.
    fn window_for(&self, q: &Quad) -> Option<(usize, [usize; 2])> {
        let margin = (0.3 * mean_side(&q.corners)).max(16.0);
        let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for c in &q.corners {
            u0 = u0.min(c[0]);
            v0 = v0.min(c[1]);
            u1 = u1.max(c[0]);
            v1 = v1.max(c[1]);
        }
        if !(u0.is_finite() && v0.is_finite() && u1.is_finite() && v1.is_finite()) {
            return None;
        }
        let need = (u1 - u0).max(v1 - v0) + 2.0 * margin;
        let wi = self
            .windows
            .iter()
            .position(|w| w.src.width() as f64 >= need)?;
        let win = self.windows[wi].src.width();
        let place = |lo: f64, hi: f64, size: usize| -> Option<usize> {
            let start = (0.5 * (lo + hi) - 0.5 * win as f64).round();
            let start = start.clamp(0.0, (size - win) as f64) as usize;
            (lo - margin >= start as f64 && hi + margin <= (start + win) as f64).then_some(start)
        };
        Some((
            wi,
            [place(u0, u1, self.width)?, place(v0, v1, self.height)?],
        ))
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

fn finish(out: &mut HVec<Quad, MAX_CANDIDATES>, stats: &mut DetectStats) {
    out.sort_unstable_by(|a, b| b.score.total_cmp(&a.score));
    stats.candidates = out.len();
}
