//! The processing thread's work on one frame and one burst: run the pipeline and copy
//! its borrowed outputs into recycled records. Allocation-free after start-up.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use irfront_core::CoreError;
use irfront_core::Image;
use irfront_core::pipeline::{FrameMeta, FrameOutput, Pipeline, StageTimings};

use crate::diagnostics::Stats;
use crate::records::{BurstRecord, FrameRecord};

/// How a frame handed to [`Processor::push`] ended, one call later (or at
/// [`Processor::flush`]).
#[derive(Debug)]
pub enum Finished {
    /// No frame was held.
    Nothing,
    /// The held frame's record is filled.
    Filled,
    /// The held frame's detection half failed (counted in `pipeline_errors`).
    Failed(FrameMeta, CoreError),
}

/// The pipeline plus the burst bookkeeping of the runtime.
#[derive(Debug)]
pub struct Processor {
    pipeline: Pipeline,
    current_burst: Option<i64>,
    stats: Arc<Stats>,
    /// The log line of the last closed burst's faults, until taken.
    fault_log: Option<String>,
}

impl Processor {
    /// Wraps a built pipeline.
    pub fn new(pipeline: Pipeline, stats: Arc<Stats>) -> Self {
        Self {
            pipeline,
            current_burst: None,
            stats,
            fault_log: None,
        }
    }

    /// The pipeline (for its grid).
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// The run's counters this processor updates.
    pub fn stats(&self) -> &Arc<Stats> {
        &self.stats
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
                let done = fill(&out, rec);
                self.account(done);
                Ok(())
            }
            Err(e) => {
                Stats::inc(&self.stats.pipeline_errors);
                Err(e)
            }
        }
    }

    /// Registers one frame alongside the detection half of the frame pushed before
    /// ([`Pipeline::push_frame`]); that frame's record goes into `rec`. Returns how
    /// the frame before ended, and whether this one was registered (an error: it is
    /// skipped, counted).
    pub fn push(
        &mut self,
        raw: &Image<u16>,
        meta: FrameMeta,
        rec: &mut FrameRecord,
    ) -> (Finished, Result<(), CoreError>) {
        self.current_burst = Some(meta.burst);
        let pushed = self.pipeline.push_frame(raw, meta);
        let (previous, registered) = (finish(pushed.previous, rec), pushed.registered);
        if previous.is_some() {
            Stats::inc(&self.stats.frames_overlapped);
        }
        let previous = self.settle(previous);
        if registered.is_err() {
            Stats::inc(&self.stats.pipeline_errors);
        }
        (previous, registered)
    }

    /// Finishes the frame [`Self::push`] holds, if any, into `rec`.
    pub fn flush(&mut self, rec: &mut FrameRecord) -> Finished {
        let done = finish(self.pipeline.flush(), rec);
        self.settle(done)
    }

    /// Whether a pushed frame waits for [`Self::flush`] or the next [`Self::push`].
    pub fn holds_frame(&self) -> bool {
        self.pipeline.holds_frame()
    }

    /// Counts a finished frame.
    fn settle(&self, f: Option<Result<Done, (FrameMeta, CoreError)>>) -> Finished {
        match f {
            None => Finished::Nothing,
            Some(Ok(done)) => {
                self.account(done);
                Finished::Filled
            }
            Some(Err((meta, e))) => {
                Stats::inc(&self.stats.pipeline_errors);
                Finished::Failed(meta, e)
            }
        }
    }

    /// The counters of one processed frame.
    fn account(&self, done: Done) {
        Stats::inc(&self.stats.processed);
        if done.posed {
            Stats::inc(&self.stats.with_pose);
        }
        self.stats.add_timings(&done.timings);
        self.stats
            .set_fiducial_counts(&self.pipeline.fiducial_counts());
        self.stats
            .set_front_coarse_failures(self.pipeline.front_coarse_failures());
    }

    /// Closes the open burst into `rec`; false if it had no frames. Products that fell
    /// back because of an error are counted in [`Stats::burst_faults`] and described
    /// by [`Self::take_fault_log`].
    pub fn close_burst(&mut self, rec: &mut BurstRecord) -> bool {
        self.current_burst = None;
        match self.pipeline.finish_burst() {
            Some(p) => {
                let copies = rec.fill(&p);
                Stats::inc(&self.stats.bursts);
                let n = p.faults.total() + copies;
                if n > 0 {
                    self.stats
                        .burst_faults
                        .fetch_add(u64::from(n), Ordering::Relaxed);
                    // Faults only: the line may allocate.
                    let first = match &p.faults.first {
                        Some((what, e)) => format!("first {what:?}: {e}"),
                        None => "burst record of another size".into(),
                    };
                    self.fault_log = Some(format!(
                        "burst {}: {n} product(s) fell back to NaN/zeros ({first})",
                        p.summary.burst
                    ));
                }
                true
            }
            None => false,
        }
    }

    /// The warning line describing the last closed burst's faults, once.
    pub fn take_fault_log(&mut self) -> Option<String> {
        self.fault_log.take()
    }
}

/// What the counters need of a frame once its output has been copied.
#[derive(Debug, Clone, Copy)]
struct Done {
    posed: bool,
    timings: StageTimings,
}

/// Copies `out` into `rec`.
fn fill(out: &FrameOutput<'_>, rec: &mut FrameRecord) -> Done {
    rec.fill(out);
    Done {
        posed: out.pose.is_ok(),
        timings: out.timings,
    }
}

/// [`fill`] on a finished frame, if any.
fn finish(
    f: Option<Result<FrameOutput<'_>, (FrameMeta, CoreError)>>,
    rec: &mut FrameRecord,
) -> Option<Result<Done, (FrameMeta, CoreError)>> {
    f.map(|r| r.map(|out| fill(&out, rec)))
}
