//! Issue 15's targets, read off one run: the whole replay against the OpenCV chain at
//! two threads (≥ 10×), the pipeline's frame against the chain (≥ 12×; both the
//! latency of `process_frame` and the overlapped interval a sustained rate costs), the
//! second thread on the whole replay (≥ 1.7×, beside the machine's own two-copy
//! ceiling) and the replay's peak RSS (≤ 160 MiB). Ratios from one run only: they are
//! what holds from one machine to the next.

use std::fmt::Write;

use serde::Serialize;

use super::PipelineTimings;
use super::e2e::E2eReport;

/// Replay vs the OpenCV chain at two threads.
pub const REPLAY_VS_CHAIN: f64 = 10.0;
/// Pipeline frame vs the OpenCV chain at two threads.
pub const FRAME_VS_CHAIN: f64 = 12.0;
/// Second thread on the whole replay.
pub const SECOND_THREAD: f64 = 1.7;
/// Peak resident set of the replay, MiB.
pub const PEAK_RSS_MIB: f64 = 160.0;

/// The figures the targets are judged on (ms per frame; `None` where not measured).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Targets {
    /// The OpenCV chain at 2 threads.
    pub chain_2t_ms: Option<f64>,
    /// The replay at 1 CPU.
    pub replay_1t_ms: Option<f64>,
    /// The replay at 2 CPUs.
    pub replay_2t_ms: Option<f64>,
    /// `process_frame` at 2 threads (median).
    pub frame_2t_ms: Option<f64>,
    /// The overlapped interval per frame at 2 threads (median).
    pub interval_2t_ms: Option<f64>,
    /// Peak RSS of the replay (largest over thread counts), MiB.
    pub peak_rss_mib: Option<f64>,
    /// The machine's two-copy ceiling (`e2e::Ceiling::ratio`).
    pub ceiling: Option<f64>,
}

impl Targets {
    /// The figures of one run's pipeline part and end-to-end part.
    pub fn from_reports(pipeline: &[PipelineTimings], e: &E2eReport) -> Self {
        let at = |t: usize| pipeline.iter().find(|p| p.threads == t);
        let replay = |t: usize| e.replay.iter().find(|r| r.threads == t);
        let finite = |v: f64| v.is_finite().then_some(v);
        Self {
            chain_2t_ms: e
                .opencv
                .iter()
                .find(|c| c.threads == 2)
                .and_then(|c| c.per_frame_ms),
            replay_1t_ms: replay(1).and_then(|r| r.per_frame_ms),
            replay_2t_ms: replay(2).and_then(|r| r.per_frame_ms),
            frame_2t_ms: at(2).and_then(|p| finite(p.frame_total.median_ms)),
            interval_2t_ms: at(2).and_then(|p| finite(p.frame_overlapped.median_ms)),
            peak_rss_mib: e
                .replay
                .iter()
                .filter_map(|r| r.peak_rss_kib)
                .max()
                .map(|k| k as f64 / 1024.0),
            ceiling: e.ceiling.as_ref().and_then(|c| c.ratio),
        }
    }

    /// One line per target: the figure, the target, met or not (or why not judged).
    pub fn format(&self) -> String {
        let mut s = String::from("issue 15 targets, from this run:\n");
        let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        };
        let verdict = |v: Option<f64>, target: f64, at_least: bool| match v {
            Some(v) if (at_least && v >= target) || (!at_least && v <= target) => "met",
            Some(_) => "NOT met",
            None => "not measured",
        };
        let f = |v: Option<f64>| v.map_or("—".to_owned(), |v| format!("{v:.1}"));
        let r = ratio(self.chain_2t_ms, self.replay_2t_ms);
        let _ = writeln!(
            s,
            "  replay vs OpenCV chain, 2 threads: {}× ({} vs {} ms/frame; target ≥ {REPLAY_VS_CHAIN}×: {})",
            f(r),
            f(self.replay_2t_ms),
            f(self.chain_2t_ms),
            verdict(r, REPLAY_VS_CHAIN, true)
        );
        let lat = ratio(self.chain_2t_ms, self.frame_2t_ms);
        let int = ratio(self.chain_2t_ms, self.interval_2t_ms);
        let _ = writeln!(
            s,
            "  pipeline frame vs OpenCV chain, 2 threads: overlapped interval {}× ({} ms; target ≥ {FRAME_VS_CHAIN}×: {}), process_frame latency {}× ({} ms)",
            f(int),
            f(self.interval_2t_ms),
            verdict(int, FRAME_VS_CHAIN, true),
            f(lat),
            f(self.frame_2t_ms)
        );
        let sc = ratio(self.replay_1t_ms, self.replay_2t_ms);
        let _ = writeln!(
            s,
            "  second thread, whole replay: {}× (target ≥ {SECOND_THREAD}×: {}; this machine's two-copy ceiling {}×)",
            sc.map_or("—".to_owned(), |v| format!("{v:.2}")),
            verdict(sc, SECOND_THREAD, true),
            self.ceiling.map_or("—".to_owned(), |v| format!("{v:.2}"))
        );
        let _ = writeln!(
            s,
            "  peak RSS of the replay: {} MiB (target ≤ {PEAK_RSS_MIB} MiB: {})",
            f(self.peak_rss_mib),
            verdict(self.peak_rss_mib, PEAK_RSS_MIB, false)
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_target_is_judged_from_the_figures() {
        let t = Targets {
            chain_2t_ms: Some(300.0),
            replay_1t_ms: Some(39.0),
            replay_2t_ms: Some(21.0),
            frame_2t_ms: Some(27.0),
            interval_2t_ms: Some(20.0),
            peak_rss_mib: Some(154.0),
            ceiling: Some(1.99),
        };
        let s = t.format();
        assert!(s.contains("replay vs OpenCV chain, 2 threads: 14.3× (21.0 vs 300.0 ms/frame; target ≥ 10×: met)"), "{s}");
        assert!(s.contains("overlapped interval 15.0× (20.0 ms; target ≥ 12×: met), process_frame latency 11.1× (27.0 ms)"), "{s}");
        assert!(s.contains("second thread, whole replay: 1.86× (target ≥ 1.7×: met; this machine's two-copy ceiling 1.99×)"), "{s}");
        assert!(s.contains("154.0 MiB (target ≤ 160 MiB: met)"), "{s}");
        let slow = Targets {
            replay_2t_ms: Some(35.0),
            peak_rss_mib: Some(170.0),
            ..t
        };
        let s = slow.format();
        assert!(
            s.contains("8.6× (35.0 vs 300.0 ms/frame; target ≥ 10×: NOT met)"),
            "{s}"
        );
        assert!(s.contains("1.11× (target ≥ 1.7×: NOT met"), "{s}");
        assert!(s.contains("(target ≤ 160 MiB: NOT met)"), "{s}");
        let none = Targets::default().format();
        assert_eq!(none.matches("not measured").count(), 4, "{none}");
    }
}
