//! The writer thread's side: everything that consumes records (MCAP, CSVs, telemetry,
//! the demo's stdout) implements [`RecordSink`].

use std::sync::Arc;

use crate::RuntimeError;
use crate::diagnostics::{Diagnostics, Stats};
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
    /// Called once before the first record: the run's shared counters, for a sink that
    /// counts its own faults (they then appear in the diagnostics). The default ignores
    /// them.
    fn attach_stats(&mut self, stats: Arc<Stats>) {
        let _ = stats;
    }
    /// A fault or recovery the sink handled itself and wants said (once) on stderr, in
    /// every sink's log and, for [`LogLevel::Error`], as a `STATUSTEXT`. The runtime
    /// asks after every record until this returns `None`.
    fn take_event(&mut self) -> Option<(LogLevel, String)> {
        None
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

/// The writer thread's fault reporting: each kind of sink error is said once per sink
/// (stderr, and as an error line to every sink's log, hence a `STATUSTEXT`), later ones
/// only counted (`sink_errors`); events the sinks raise themselves
/// ([`RecordSink::take_event`]) are said the same way.
#[derive(Debug)]
pub struct FaultReporter {
    to_stderr: bool,
    said: Vec<(usize, std::mem::Discriminant<RuntimeError>)>,
    suppressed: u64,
    pending: Vec<(LogLevel, String)>,
    first_err: Option<RuntimeError>,
}

impl FaultReporter {
    /// A reporter; `to_stderr` also prints what it says.
    pub fn new(to_stderr: bool) -> Self {
        Self {
            to_stderr,
            said: Vec::new(),
            suppressed: 0,
            pending: Vec::new(),
            first_err: None,
        }
    }

    /// Sink `sink` failed with `e`.
    pub fn note(&mut self, sink: usize, e: RuntimeError, stats: &Stats) {
        Stats::inc(&stats.sink_errors);
        let key = (sink, std::mem::discriminant(&e));
        if self.said.contains(&key) {
            self.suppressed += 1;
        } else {
            self.said.push(key);
            let text = e.to_string();
            if self.to_stderr {
                eprintln!("irfront: {text}");
            }
            self.pending.push((LogLevel::Error, text));
        }
        if self.first_err.is_none() {
            self.first_err = Some(e);
        }
    }

    /// Collects the sinks' own events and sends everything not yet said to every
    /// sink's log. Allocates only when there is something to say.
    pub fn broadcast(&mut self, sinks: &mut [Box<dyn RecordSink>], stats: &Stats) {
        for s in sinks.iter_mut() {
            while let Some((level, text)) = s.take_event() {
                if self.to_stderr {
                    eprintln!("irfront: {text}");
                }
                self.pending.push((level, text));
            }
        }
        // Logging an event can fail in turn; a new kind is said once more, so this
        // ends after a round or two.
        for _ in 0..3 {
            if self.pending.is_empty() {
                return;
            }
            let pending = std::mem::take(&mut self.pending);
            for (level, text) in &pending {
                for (i, s) in sinks.iter_mut().enumerate() {
                    if let Err(e) = s.log(*level, text) {
                        self.note(i, e, stats);
                    }
                }
            }
        }
        self.pending.clear();
    }

    /// Sink errors counted but not said (their kind had been said already).
    pub fn suppressed(&self) -> u64 {
        self.suppressed
    }

    /// The first sink error of the run, if any; says how many were not repeated.
    pub fn finish(self) -> Option<RuntimeError> {
        if self.suppressed > 0 && self.to_stderr {
            eprintln!(
                "irfront: {} more sink errors of kinds already reported (counted as sink_errors)",
                self.suppressed
            );
        }
        self.first_err
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;
    use std::sync::Mutex;

    /// Fails every frame with the same kind of error and raises one event; keeps what
    /// it was asked to log.
    struct Failing {
        logged: Arc<Mutex<Vec<String>>>,
        event: Option<(LogLevel, String)>,
    }

    impl RecordSink for Failing {
        fn frame(&mut self, _rec: &FrameRecord) -> Result<(), RuntimeError> {
            Err(RuntimeError::io(
                PathBuf::from("/full/x.mcap"),
                std::io::Error::other("No space left on device"),
            ))
        }
        fn burst(&mut self, _rec: &BurstRecord) -> Result<(), RuntimeError> {
            Ok(())
        }
        fn log(&mut self, _level: LogLevel, text: &str) -> Result<(), RuntimeError> {
            self.logged.lock().unwrap().push(text.to_string());
            Ok(())
        }
        fn take_event(&mut self) -> Option<(LogLevel, String)> {
            self.event.take()
        }
    }

    #[test]
    fn a_fault_is_said_once_then_counted() {
        let stats = Stats::default();
        let logged = Arc::new(Mutex::new(Vec::new()));
        let mut sinks: Vec<Box<dyn RecordSink>> = vec![
            Box::new(Failing {
                logged: logged.clone(),
                event: Some((LogLevel::Warning, "disk low".into())),
            }),
            Box::new(NullSink),
        ];
        let mut r = FaultReporter::new(false);
        let rec = FrameRecord::new(4);
        for _ in 0..10 {
            for (i, s) in sinks.iter_mut().enumerate() {
                if let Err(e) = s.frame(&rec) {
                    r.note(i, e, &stats);
                }
            }
            r.broadcast(&mut sinks, &stats);
        }
        assert_eq!(stats.snapshot().sink_errors, 10);
        assert_eq!(r.suppressed(), 9);
        assert_eq!(
            *logged.lock().unwrap(),
            ["/full/x.mcap: No space left on device", "disk low"]
        );
        let e = r.finish().unwrap().to_string();
        assert_eq!(e, "/full/x.mcap: No space left on device");
    }
}
