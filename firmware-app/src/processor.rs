//! The processing thread's work on one frame and one burst: run the pipeline and copy
//! its borrowed outputs into recycled records. Allocation-free after start-up.

use std::sync::Arc;

use irfront_core::CoreError;
use irfront_core::Image;
use irfront_core::pipeline::{FrameMeta, Pipeline};

use crate::diagnostics::Stats;
use crate::records::{BurstRecord, FrameRecord};

/// The pipeline plus the burst bookkeeping of the runtime.
#[derive(Debug)]
pub struct Processor {
    pipeline: Pipeline,
    current_burst: Option<i64>,
    stats: Arc<Stats>,
}

impl Processor {
    /// Wraps a built pipeline.
    pub fn new(pipeline: Pipeline, stats: Arc<Stats>) -> Self {
        Self {
            pipeline,
            current_burst: None,
            stats,
        }
    }

    /// The pipeline (for its grid).
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// True if `meta` belongs to another burst than the open one (the caller then closes
    /// the open burst first).
    pub fn starts_new_burst(&self, meta: &FrameMeta) -> bool {
        self.current_burst.is_some_and(|b| b != meta.burst)
    }

    /// Runs one frame and fills `rec`.
    pub fn frame(
        &mut self,
        raw: &Image<u16>,
        meta: FrameMeta,
        rec: &mut FrameRecord,
    ) -> Result<(), CoreError> {
        self.current_burst = Some(meta.burst);
        match self.pipeline.process_frame(raw, meta) {
            Ok(out) => {
                rec.fill(&out);
                Stats::inc(&self.stats.processed);
                if out.pose.is_ok() {
                    Stats::inc(&self.stats.with_pose);
                }
                self.stats.add_timings(&out.timings);
                self.stats
                    .set_fiducial_counts(&self.pipeline.fiducial_counts());
                Ok(())
            }
            Err(e) => {
                Stats::inc(&self.stats.pipeline_errors);
                Err(e)
            }
        }
    }

    /// Closes the open burst into `rec`; false if it had no frames.
    pub fn close_burst(&mut self, rec: &mut BurstRecord) -> bool {
        self.current_burst = None;
        match self.pipeline.finish_burst() {
            Some(p) => {
                rec.fill(&p);
                Stats::inc(&self.stats.bursts);
                true
            }
            None => false,
        }
    }
}
