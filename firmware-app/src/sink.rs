//! The writer thread's side: everything that consumes records (MCAP, CSVs, telemetry,
//! the demo's stdout) implements [`RecordSink`].

use crate::RuntimeError;
use crate::diagnostics::Diagnostics;
use crate::records::{BurstRecord, FrameRecord};

/// A consumer of the processing thread's records (runs on the writer thread).
pub trait RecordSink: Send {
    /// One processed frame.
    fn frame(&mut self, rec: &FrameRecord) -> Result<(), RuntimeError>;
    /// One finished burst.
    fn burst(&mut self, rec: &BurstRecord) -> Result<(), RuntimeError>;
    /// About once a second, and once at the end: the run's counters.
    fn tick(&mut self, diag: &Diagnostics) -> Result<(), RuntimeError> {
        let _ = diag;
        Ok(())
    }
    /// A human-readable event (a skipped frame, a lost camera, ...).
    fn log(&mut self, level: LogLevel, text: &str) -> Result<(), RuntimeError> {
        let _ = (level, text);
        Ok(())
    }
    /// End of the run: flush and close.
    fn finish(&mut self) -> Result<(), RuntimeError> {
        Ok(())
    }
}

/// Severity of a log line (the levels of `foxglove.Log`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    /// Informational.
    Info,
    /// Something was skipped or retried.
    Warning,
    /// Something failed.
    Error,
}

/// A sink that does nothing (benches, the no-allocation test).
#[derive(Debug, Default)]
pub struct NullSink;

impl RecordSink for NullSink {
    fn frame(&mut self, _rec: &FrameRecord) -> Result<(), RuntimeError> {
        Ok(())
    }
    fn burst(&mut self, _rec: &BurstRecord) -> Result<(), RuntimeError> {
        Ok(())
    }
}

/// Prints each burst's downlinked numbers to stdout (the demo).
#[derive(Debug, Default)]
pub struct PrintSink;

impl RecordSink for PrintSink {
    fn frame(&mut self, _rec: &FrameRecord) -> Result<(), RuntimeError> {
        Ok(())
    }
    fn burst(&mut self, rec: &BurstRecord) -> Result<(), RuntimeError> {
        let s = &rec.summary;
        let q = &s.quality;
        println!(
            "burst {}: XTR_XC={:.4} XTR_UNC={:.4} CNR {:.1} wedges {} span lost {:.2} rows decided {:.2} ({} of {} frames used, t {:.2}..{:.2} s)",
            s.burst,
            s.dominant_xc,
            s.uncertainty_xc,
            q.cnr,
            q.wedges,
            q.span_lost,
            q.rows_decided,
            s.n_used,
            s.n_frames,
            s.t_start_s,
            s.t_end_s
        );
        Ok(())
    }
}
