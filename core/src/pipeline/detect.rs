//! The detection half of a frame: front detection on the frame's grid image, the
//! per-frame statistics, the burst quality figures (contrast read on the frame's
//! temperature plane at the positions its pose gives) and the frame's entry in the
//! burst statistics. It reads only the frame's two planes and its [`Registered`], so it
//! can run while the next frame is registered into the other pair of planes.

use std::time::Instant;

use crate::CoreError;
use crate::front::FrontDetector;
use crate::image::Image;
use crate::records::FrontLine;
use crate::resample::CellProjector;
use crate::stats::{BurstStats, FrameStats, FrameSummary, QualityStats};

use super::MAX_FRAMES_PER_BURST;
use super::register::{Context, Registered};

/// The stages and buffers of the detection half.
#[derive(Debug)]
pub(super) struct Detection {
    pub(super) front_detector: FrontDetector,
    frame_stats: FrameStats,
    pub(super) burst_stats: BurstStats,
    pub(super) quality: QualityStats,
    /// The last detected frame's front.
    pub(super) front: FrontLine,
}

impl Detection {
    /// Builds the stages for the rig of `ctx`.
    pub(super) fn new(ctx: &Context) -> Result<Self, CoreError> {
        let (rig, grid) = (&ctx.rig, ctx.grid);
        Ok(Self {
            front_detector: FrontDetector::new(rig)?,
            frame_stats: FrameStats::for_rig(rig)?,
            burst_stats: BurstStats::for_rig(rig)?,
            quality: QualityStats::new(grid, rig.model.chord_mm, MAX_FRAMES_PER_BURST),
            front: FrontLine::new(grid.height),
        })
    }

    /// Detects the front of the registered frame `reg` (planes `temp`, `grid_img`)
    /// into [`Self::front`] and enters the frame into the burst's statistics; returns
    /// its statistics and the time spent. Allocation-free (but for the one-time
    /// low-pass rebuild of the pipeline's module docs).
    pub(super) fn run(
        &mut self,
        reg: &Registered,
        ctx: &Context,
        temp: &Image<f32>,
        grid_img: &Image<f32>,
    ) -> Result<(FrameSummary, std::time::Duration), CoreError> {
        if reg.opens_burst {
            self.burst_stats.reset(reg.meta.burst);
            self.quality.reset();
        }
        let mut stats = FrameSummary {
            n: 0,
            dominant_xc: f64::NAN,
            mean_xc: f64::NAN,
            median_xc: f64::NAN,
        };
        let t = Instant::now();
        match &reg.pose {
            Ok(est) => {
                if let Some(sigma) = reg.footprint_sigma
                    && sigma > self.front_detector.lowpass_sigma_px() as f64 * 1.05
                {
                    // In place: a second detector would hold ≈ 60 MiB more at the peak
                    // (docs/memory.md).
                    self.front_detector.set_lowpass_sigma(sigma)?;
                }
                self.front_detector.detect(grid_img, &mut self.front)?;
                stats = self.frame_stats.compute(&self.front);
                if stats.n > 0 {
                    let cells = CellProjector::new(ctx.grid, &ctx.camera, &est.pose, &ctx.surface);
                    self.quality
                        .add_frame(temp, |j, i| cells.at(j, i), &self.front, reg.netd);
                }
                self.burst_stats.add_frame(
                    reg.meta.t_s,
                    Some((&self.front, &stats)),
                    est.mapping_sigma_mm,
                );
            }
            Err(_) => {
                self.front.clear();
                self.burst_stats.add_frame(reg.meta.t_s, None, f64::NAN);
            }
        }
        Ok((stats, t.elapsed()))
    }
}
