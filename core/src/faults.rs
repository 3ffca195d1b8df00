//! Errors the pipeline absorbs at the end of a burst instead of raising them (the
//! burst's other products are still good): each is counted here, with the first error
//! kept, and handed out with the burst's products so the caller counts and logs them.

use crate::CoreError;

/// Which burst product fell back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BurstFault {
    /// The human-image stage could not be built (no human image; retried next burst).
    HumanStage,
    /// The human image could not be rendered (zeros; the average computed alone).
    HumanRender,
    /// The burst average could not be computed (filled with NaN).
    Average,
    /// The super-resolved average could not be computed (filled with NaN).
    SuperresAverage,
}

/// The faults of one burst.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BurstFaults {
    /// [`BurstFault::HumanStage`] count.
    pub human_stage: u32,
    /// [`BurstFault::HumanRender`] count.
    pub human_render: u32,
    /// [`BurstFault::Average`] count.
    pub average: u32,
    /// [`BurstFault::SuperresAverage`] count.
    pub superres_average: u32,
    /// The first fault and its error.
    pub first: Option<(BurstFault, CoreError)>,
}

impl BurstFaults {
    /// Counts one fault (keeping the first error).
    pub fn record(&mut self, fault: BurstFault, error: CoreError) {
        let n = match fault {
            BurstFault::HumanStage => &mut self.human_stage,
            BurstFault::HumanRender => &mut self.human_render,
            BurstFault::Average => &mut self.average,
            BurstFault::SuperresAverage => &mut self.superres_average,
        };
        *n += 1;
        if self.first.is_none() {
            self.first = Some((fault, error));
        }
    }

    /// All faults counted.
    pub fn total(&self) -> u32 {
        self.human_stage + self.human_render + self.average + self.superres_average
    }

    /// True if nothing fell back.
    pub fn is_empty(&self) -> bool {
        self.total() == 0
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_keeps_the_first() {
        let mut f = BurstFaults::default();
        assert!(f.is_empty());
        let e = |what| CoreError::SizeMismatch {
            what,
            expected_w: 1,
            expected_h: 1,
            got_w: 2,
            got_h: 2,
        };
        f.record(BurstFault::Average, e("a"));
        f.record(BurstFault::HumanRender, e("b"));
        f.record(BurstFault::Average, e("c"));
        assert_eq!((f.average, f.human_render, f.total()), (2, 1, 3));
        assert_eq!(f.first.unwrap(), (BurstFault::Average, e("a")));
    }
}
