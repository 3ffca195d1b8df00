//! The MCAP sink's faults: each kind is said once (an event the runtime sends to
//! stderr, the MCAP log and, for errors, a `STATUSTEXT`), then only counted (the
//! shared [`Stats`], hence `/irfront/diagnostics`).

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;

use crate::diagnostics::Stats;
use crate::sink::LogLevel;

use super::salvage::Salvage;

/// Events waiting for the runtime; more than this are counted, not queued.
const MAX_EVENTS: usize = 16;

/// Fault counters and the events still to be said.
#[derive(Debug, Default)]
pub struct McapFaults {
    stats: Option<Arc<Stats>>,
    events: VecDeque<(LogLevel, String)>,
    /// Files closed by a failed write, this run.
    pub failures: u64,
    /// Images not written for lack of space, this run.
    pub images_skipped: u64,
    /// Messages not written because no file was open, this run.
    pub records_lost: u64,
    /// Images skipped since they were last written (0: images are being written).
    skipping_since: u64,
    /// Lost since the log was last open.
    lost_since: u64,
    said_write_failure: bool,
    said_open_failure: bool,
    said_images_off: bool,
}

fn mib(b: u64) -> f64 {
    b as f64 / 1048576.0
}

impl McapFaults {
    /// Counts into `stats` from now on.
    pub fn attach(&mut self, stats: Arc<Stats>) {
        self.stats = Some(stats);
    }

    fn count(&self, c: fn(&Stats) -> &std::sync::atomic::AtomicU64) {
        if let Some(s) = &self.stats {
            Stats::inc(c(s));
        }
    }

    fn say(&mut self, level: LogLevel, text: String) {
        if self.events.len() < MAX_EVENTS {
            self.events.push_back((level, text));
        }
    }

    /// The next event to report.
    pub fn take_event(&mut self) -> Option<(LogLevel, String)> {
        self.events.pop_front()
    }

    /// An image was skipped: `free` bytes free, below `low_water` plus its size.
    pub fn image_skipped(&mut self, free: u64, low_water: u64) {
        self.images_skipped += 1;
        self.count(|s| &s.images_skipped);
        if !self.said_images_off {
            self.said_images_off = true;
            self.say(
                LogLevel::Error,
                format!(
                    "mcap: disk low, images off ({:.1} MiB free, low-water {:.1} MiB); fronts, poses and summaries kept",
                    mib(free),
                    mib(low_water)
                ),
            );
        }
        self.skipping_since += 1;
    }

    /// True while images are off (skipped since the last one written).
    pub fn images_off(&self) -> bool {
        self.skipping_since > 0
    }

    /// An image was written again after some were skipped.
    pub fn image_written(&mut self) {
        if self.skipping_since > 0 {
            let n = std::mem::take(&mut self.skipping_since);
            self.say(
                LogLevel::Info,
                format!("mcap: space again, images back on after {n} skipped"),
            );
        }
    }

    /// A write failed and the file was closed as far as `how` says.
    pub fn write_failed(&mut self, path: &Path, reason: &str, how: Salvage) {
        self.failures += 1;
        self.count(|s| &s.mcap_failures);
        let how = match how {
            Salvage::Closed => "closed at its last complete chunk",
            Salvage::CutAtChunk => "cut at its last complete chunk (no room for the footer)",
            Salvage::AsLeft => "left as it was",
        };
        if !self.said_write_failure {
            // Later failures are counted only.
            self.said_write_failure = true;
            self.say(
                LogLevel::Error,
                format!(
                    "mcap: write failed, logging paused: {}: {reason}; file {how}; retrying when space allows",
                    path.display()
                ),
            );
        }
    }

    /// A new file could not be opened.
    pub fn open_failed(&mut self, reason: &str) {
        self.count(|s| &s.mcap_failures);
        if !self.said_open_failure {
            self.said_open_failure = true;
            self.say(
                LogLevel::Error,
                format!("mcap: cannot open a new log file: {reason}; retrying when space allows"),
            );
        }
    }

    /// A message was dropped because no file was open.
    pub fn lost(&mut self) {
        self.records_lost += 1;
        self.lost_since += 1;
        self.count(|s| &s.mcap_records_lost);
    }

    /// A new file is open after an outage of `down_s` seconds.
    pub fn reopened(&mut self, path: &Path, down_s: f64) {
        self.count(|s| &s.mcap_reopens);
        let lost = std::mem::take(&mut self.lost_since);
        self.said_open_failure = false;
        self.say(
            LogLevel::Warning,
            format!(
                "mcap: logging again in {} after {down_s:.1} s; {lost} messages lost, {} images skipped so far",
                path.display(),
                self.images_skipped
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_fault_is_said_once_then_counted() {
        let stats = Arc::new(Stats::default());
        let mut f = McapFaults::default();
        f.attach(stats.clone());
        for _ in 0..5 {
            f.image_skipped(3 << 20, 8 << 20);
        }
        for _ in 0..3 {
            f.write_failed(
                Path::new("/x/a.mcap"),
                "No space left on device",
                Salvage::Closed,
            );
        }
        let mut ev = Vec::new();
        while let Some(e) = f.take_event() {
            ev.push(e);
        }
        assert_eq!(ev.len(), 2, "{ev:?}");
        assert!(
            ev[0]
                .1
                .starts_with("mcap: disk low, images off (3.0 MiB free"),
            "{ev:?}"
        );
        assert!(
            ev[1].1.contains("/x/a.mcap: No space left on device"),
            "{ev:?}"
        );
        assert!(
            ev[1].1.contains("closed at its last complete chunk"),
            "{ev:?}"
        );
        let d = stats.snapshot();
        assert_eq!((d.images_skipped, d.mcap_failures), (5, 3));
        f.lost();
        f.lost();
        f.reopened(Path::new("/x/b.mcap"), 2.5);
        f.image_written();
        let (_, t) = f.take_event().unwrap();
        assert!(
            t.contains("/x/b.mcap after 2.5 s; 2 messages lost, 5 images skipped"),
            "{t}"
        );
        let (_, t) = f.take_event().unwrap();
        assert_eq!(t, "mcap: space again, images back on after 5 skipped");
        assert_eq!(stats.snapshot().mcap_reopens, 1);
        assert_eq!(stats.snapshot().mcap_records_lost, 2);
    }
}
