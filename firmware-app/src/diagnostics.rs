//! Run counters shared by the threads (lock-free), their snapshot for the MCAP
//! `/irfront/diagnostics` topic, and the CPU temperature from `/sys/class/thermal`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use irfront_core::pipeline::StageTimings;
use serde::Serialize;

/// Counters updated by the acquisition, processing and writer threads.
#[derive(Debug, Default)]
pub struct Stats {
    /// Frames the source delivered.
    pub acquired: AtomicU64,
    /// Frames dropped because the ring was full (the newest is dropped).
    pub dropped: AtomicU64,
    /// Frames the source could not read (skipped).
    pub corrupt: AtomicU64,
    /// Frames skipped by the burst delimiter (command mode, not capturing).
    pub skipped: AtomicU64,
    /// Frames the pipeline processed.
    pub processed: AtomicU64,
    /// Frames the pipeline rejected with an error.
    pub pipeline_errors: AtomicU64,
    /// Frames that produced a pose.
    pub with_pose: AtomicU64,
    /// Bursts closed.
    pub bursts: AtomicU64,
    /// Camera outages (a lost camera, retried with backoff until it is back; counted
    /// once per outage).
    pub source_lost: AtomicU64,
    /// Camera outages that ended with the source reopened and frames flowing again.
    pub source_reconnects: AtomicU64,
    /// Sink write errors.
    pub sink_errors: AtomicU64,
    /// MAVLink frames sent.
    pub mav_sent: AtomicU64,
    /// MAVLink frames received and accepted.
    pub mav_received: AtomicU64,
    /// MAVLink frames rejected (unsigned or badly signed while signing is on).
    pub mav_rejected: AtomicU64,
    /// Telemetry link failures (each retried with backoff).
    pub link_errors: AtomicU64,
    /// Telemetry link reopened after it had been up and failed.
    pub link_reconnects: AtomicU64,
    /// MAVLink frames not sent because the link was down.
    pub mav_unsent: AtomicU64,
    /// MCAP files closed by a failed write, and new files that could not be opened.
    pub mcap_failures: AtomicU64,
    /// MCAP logging resumed in a new file after a failure.
    pub mcap_reopens: AtomicU64,
    /// MCAP messages lost because no file was open (after a failure, until the reopen).
    pub mcap_records_lost: AtomicU64,
    /// Burst images not written because free space was below the low-water mark.
    pub images_skipped: AtomicU64,
    /// Frames whose fiducials were all found in the tracking windows.
    pub fiducials_tracked: AtomicU64,
    /// Frames searched in full because nothing was tracked (start, after a lost pose).
    pub fiducials_full: AtomicU64,
    /// Frames whose tracking lost a fiducial and fell back to the full search.
    pub fiducials_fallback: AtomicU64,
    /// Burst groups sent late, after a link outage, from the telemetry backlog.
    pub bursts_resent: AtomicU64,
    /// Burst groups never sent: the backlog was full and they gave way to newer ones.
    pub bursts_unsent: AtomicU64,
    /// Burst groups sent again because the ground asked for them (it missed them).
    pub bursts_requested: AtomicU64,
    /// Ground requests for bursts no longer (or never) kept in the telemetry history.
    pub bursts_request_unknown: AtomicU64,
    /// Frames registered alongside the front detection of the frame before (the
    /// processor was behind and had a second CPU: `RunOptions::overlap`).
    pub frames_overlapped: AtomicU64,
    /// Sum of per-stage time over processed frames, µs: radiometry, fiducials, pose,
    /// resample, front.
    pub stage_us: [AtomicU64; 5],
    /// Burst products that fell back to NaN/zeros because of an error (the pipeline's
    /// [`irfront_core::faults::BurstFaults`] and records of another size); each burst
    /// with any also writes one warning log line.
    pub burst_faults: AtomicU64,
    /// Frames whose front detection's coarse pass failed, so the fine pass decided the
    /// frame alone (the pipeline's own total, [`Pipeline::front_coarse_failures`]:
    /// stored, not added).
    ///
    /// [`Pipeline::front_coarse_failures`]: irfront_core::pipeline::Pipeline::front_coarse_failures
    pub front_coarse_failures: AtomicU64,
    /// Log lines from the processing thread (a burst's fault line, a frame the
    /// pipeline rejected) lost because the writer's queue was full; the event itself
    /// is still counted where it belongs.
    pub log_lines_dropped: AtomicU64,
}

impl Stats {
    /// Adds one to a counter.
    #[inline]
    pub fn inc(c: &AtomicU64) {
        c.fetch_add(1, Ordering::Relaxed);
    }

    /// Accumulates one frame's stage timings.
    pub fn add_timings(&self, t: &StageTimings) {
        let us = |d: Duration| d.as_micros().min(u64::MAX as u128) as u64;
        let v = [t.radiometry, t.fiducials, t.pose, t.resample, t.front];
        for (acc, d) in self.stage_us.iter().zip(v) {
            acc.fetch_add(us(d), Ordering::Relaxed);
        }
    }

    /// Takes the fiducial stage's cumulative search counts (they are the pipeline's own
    /// totals: stored, not added).
    pub fn set_fiducial_counts(&self, c: &irfront_core::fiducial::TrackCounts) {
        self.fiducials_tracked.store(c.tracked, Ordering::Relaxed);
        self.fiducials_full.store(c.full, Ordering::Relaxed);
        self.fiducials_fallback.store(c.fallback, Ordering::Relaxed);
    }

    /// Takes the pipeline's cumulative count of failed coarse front passes (stored).
    pub fn set_front_coarse_failures(&self, n: u64) {
        self.front_coarse_failures.store(n, Ordering::Relaxed);
    }

    /// A consistent-enough copy of every counter.
    pub fn snapshot(&self) -> Diagnostics {
        let g = |c: &AtomicU64| c.load(Ordering::Relaxed);
        let processed = g(&self.processed);
        let mean = |i: usize| {
            if processed == 0 {
                0.0
            } else {
                g(&self.stage_us[i]) as f64 / processed as f64 / 1000.0
            }
        };
        Diagnostics {
            acquired: g(&self.acquired),
            dropped: g(&self.dropped),
            corrupt: g(&self.corrupt),
            skipped: g(&self.skipped),
            processed,
            pipeline_errors: g(&self.pipeline_errors),
            with_pose: g(&self.with_pose),
            bursts: g(&self.bursts),
            source_lost: g(&self.source_lost),
            source_reconnects: g(&self.source_reconnects),
            sink_errors: g(&self.sink_errors),
            mav_sent: g(&self.mav_sent),
            mav_received: g(&self.mav_received),
            mav_rejected: g(&self.mav_rejected),
            link_errors: g(&self.link_errors),
            link_reconnects: g(&self.link_reconnects),
            mav_unsent: g(&self.mav_unsent),
            mcap_failures: g(&self.mcap_failures),
            mcap_reopens: g(&self.mcap_reopens),
            mcap_records_lost: g(&self.mcap_records_lost),
            images_skipped: g(&self.images_skipped),
            fiducials_tracked: g(&self.fiducials_tracked),
            fiducials_full: g(&self.fiducials_full),
            fiducials_fallback: g(&self.fiducials_fallback),
            bursts_resent: g(&self.bursts_resent),
            bursts_unsent: g(&self.bursts_unsent),
            bursts_requested: g(&self.bursts_requested),
            bursts_request_unknown: g(&self.bursts_request_unknown),
            frames_overlapped: g(&self.frames_overlapped),
            mean_stage_ms: StageMs {
                radiometry: mean(0),
                fiducials: mean(1),
                pose: mean(2),
                resample: mean(3),
                front: mean(4),
            },
            cpu_temp_c: None,
            burst_faults: g(&self.burst_faults),
            front_coarse_failures: g(&self.front_coarse_failures),
            log_lines_dropped: g(&self.log_lines_dropped),
        }
    }
}

/// Mean time per stage, ms.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StageMs {
    /// Counts → % variation.
    pub radiometry: f64,
    /// Fiducial detection.
    pub fiducials: f64,
    /// Identification and PnP.
    pub pose: f64,
    /// Map build and resampling.
    pub resample: f64,
    /// Front detection.
    pub front: f64,
}

/// A snapshot of the counters (the `/irfront/diagnostics` message body).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Diagnostics {
    /// See [`Stats::acquired`].
    pub acquired: u64,
    /// See [`Stats::dropped`].
    pub dropped: u64,
    /// See [`Stats::corrupt`].
    pub corrupt: u64,
    /// See [`Stats::skipped`].
    pub skipped: u64,
    /// See [`Stats::processed`].
    pub processed: u64,
    /// See [`Stats::pipeline_errors`].
    pub pipeline_errors: u64,
    /// See [`Stats::with_pose`].
    pub with_pose: u64,
    /// See [`Stats::bursts`].
    pub bursts: u64,
    /// See [`Stats::source_lost`].
    pub source_lost: u64,
    /// See [`Stats::source_reconnects`].
    pub source_reconnects: u64,
    /// See [`Stats::sink_errors`].
    pub sink_errors: u64,
    /// See [`Stats::mav_sent`].
    pub mav_sent: u64,
    /// See [`Stats::mav_received`].
    pub mav_received: u64,
    /// See [`Stats::mav_rejected`].
    pub mav_rejected: u64,
    /// See [`Stats::link_errors`].
    pub link_errors: u64,
    /// See [`Stats::link_reconnects`].
    pub link_reconnects: u64,
    /// See [`Stats::mav_unsent`].
    pub mav_unsent: u64,
    /// See [`Stats::mcap_failures`].
    pub mcap_failures: u64,
    /// See [`Stats::mcap_reopens`].
    pub mcap_reopens: u64,
    /// See [`Stats::mcap_records_lost`].
    pub mcap_records_lost: u64,
    /// See [`Stats::images_skipped`].
    pub images_skipped: u64,
    /// See [`Stats::fiducials_tracked`].
    pub fiducials_tracked: u64,
    /// See [`Stats::fiducials_full`].
    pub fiducials_full: u64,
    /// See [`Stats::fiducials_fallback`].
    pub fiducials_fallback: u64,
    /// See [`Stats::bursts_resent`].
    pub bursts_resent: u64,
    /// See [`Stats::bursts_unsent`].
    pub bursts_unsent: u64,
    /// See [`Stats::bursts_requested`].
    pub bursts_requested: u64,
    /// See [`Stats::bursts_request_unknown`].
    pub bursts_request_unknown: u64,
    /// See [`Stats::frames_overlapped`].
    pub frames_overlapped: u64,
    /// Mean time per stage over processed frames.
    pub mean_stage_ms: StageMs,
    /// Hottest thermal zone, °C, if `/sys/class/thermal` is readable.
    pub cpu_temp_c: Option<f64>,
    /// See [`Stats::burst_faults`].
    pub burst_faults: u64,
    /// See [`Stats::front_coarse_failures`].
    pub front_coarse_failures: u64,
    /// See [`Stats::log_lines_dropped`].
    pub log_lines_dropped: u64,
}

/// The hottest `/sys/class/thermal/thermal_zone*/temp`, °C (`None` if none is readable).
pub fn cpu_temperature_c() -> Option<f64> {
    let dir = std::fs::read_dir("/sys/class/thermal").ok()?;
    dir.filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("thermal_zone"))
        .filter_map(|e| std::fs::read_to_string(e.path().join("temp")).ok())
        .filter_map(|s| parse_millidegrees(&s))
        .reduce(f64::max)
}

/// Parses a sysfs millidegree reading (`"48500\n"` → 48.5).
pub fn parse_millidegrees(s: &str) -> Option<f64> {
    s.trim().parse::<i64>().ok().map(|m| m as f64 / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn millidegrees() {
        assert_eq!(parse_millidegrees("48500\n"), Some(48.5));
        assert_eq!(parse_millidegrees("x"), None);
        let _ = cpu_temperature_c();
    }

    #[test]
    fn mean_stage_times() {
        let s = Stats::default();
        Stats::inc(&s.processed);
        Stats::inc(&s.processed);
        s.add_timings(&StageTimings {
            pose: Duration::from_millis(4),
            ..StageTimings::default()
        });
        assert_eq!(s.snapshot().mean_stage_ms.pose, 2.0);
    }

    #[test]
    fn coarse_failures_are_stored_not_added() {
        let s = Stats::default();
        s.set_front_coarse_failures(3);
        s.set_front_coarse_failures(5);
        assert_eq!(s.snapshot().front_coarse_failures, 5);
    }
}
