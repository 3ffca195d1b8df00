//! The three threads and the fixed ring between them.
//!
//! * **acquisition** owns the [`FrameSource`]; it takes a free [`Slot`] from the ring,
//!   fills it, runs the burst [`Delimiter`] and sends the slot on. When no slot is free
//!   a live source's frame goes into a private drop slot and is counted as dropped (the
//!   NEWEST frame is the one lost); a file source waits instead.
//! * **processing** owns the [`Processor`] (the pipeline); it copies every output into a
//!   recycled [`FrameRecord`] / [`BurstRecord`] and hands the slot back.
//! * **writer** runs the [`RecordSink`]s and hands the records back; it is its own
//!   thread at the lowest priority ([`crate::threads::WRITER_NICE`]), so the sinks'
//!   compression runs on what the frame loop leaves idle and never holds up a frame.
//!
//! Acquisition and processing are jobs of one rayon pool whose other workers run the
//! stages' parallel loops: one per CPU beyond the first ([`pool_workers`]), so the
//! loops use every CPU without more runnable threads than CPUs.
//!
//! All channels are bounded `sync_channel`s of owned, preallocated slots and records
//! (moving them moves three words; nothing is allocated per frame).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{
    Receiver, RecvError, RecvTimeoutError, SyncSender, TryRecvError, TrySendError, sync_channel,
};
use std::time::{Duration, Instant};

use irfront_core::Image;
use irfront_core::pipeline::{FrameMeta, Pipeline};

use crate::RuntimeError;
use crate::burst::{BurstMode, CaptureControl, Delimiter};
use crate::diagnostics::{Diagnostics, Stats, cpu_temperature_c};
use crate::processor::{Finished, Processor};
use crate::records::{BurstRecord, FrameRecord};
use crate::sink::{FaultReporter, LogLevel, RecordSink};
use crate::source::{FrameSource, SourceError};
use crate::threads::{self, ThreadCpu};

/// One frame slot of the ring.
#[derive(Debug)]
pub struct Slot {
    /// The raw frame.
    pub image: Image<u16>,
    /// Its metadata.
    pub meta: FrameMeta,
}

/// Where the freestream temperature of each frame comes from.
#[derive(Debug, Clone)]
pub enum Freestream {
    /// As the source reports it (bundle, simulator).
    Source,
    /// A fixed value, °C.
    Fixed(f64),
    /// The latest value received over MAVLink (f64 bits, °C; NaN until one arrives).
    Shared(Arc<AtomicU64>),
}

impl Freestream {
    fn apply(&self, meta: &mut FrameMeta) {
        match self {
            Self::Source => {}
            Self::Fixed(v) => meta.freestream_c = *v,
            Self::Shared(a) => meta.freestream_c = f64::from_bits(a.load(Ordering::Relaxed)),
        }
    }
}

/// Runtime settings.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Frame slots in the ring (≥ 2).
    pub ring_slots: usize,
    /// Frame records between processing and writer (≥ 2).
    pub record_slots: usize,
    /// Burst delimiting.
    pub bursts: BurstMode,
    /// Capture requests (read in [`BurstMode::Command`]).
    pub capture: Arc<CaptureControl>,
    /// Freestream temperature source.
    pub freestream: Freestream,
    /// Set to stop the run (the open burst is closed and written).
    pub stop: Arc<AtomicBool>,
    /// Print skipped frames and other events on stderr.
    pub report_to_stderr: bool,
    /// Interval of [`RecordSink::tick`].
    pub tick: Duration,
    /// The run's counters. Share them with the telemetry thread (its link and MAVLink
    /// counters then appear in the diagnostics); a fresh set by default.
    pub stats: Arc<Stats>,
    /// Overlap a frame's registration with the frame before's front detection when
    /// the processor is behind and the process has more than one CPU
    /// ([`Pipeline::push_frame`]); the records are the same either way. On by default.
    pub overlap: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            ring_slots: 6,
            record_slots: 4,
            bursts: BurstMode::Source,
            capture: CaptureControl::new(),
            freestream: Freestream::Source,
            stop: Arc::new(AtomicBool::new(false)),
            report_to_stderr: true,
            tick: Duration::from_secs(1),
            stats: Arc::new(Stats::default()),
            overlap: true,
        }
    }
}

/// What a finished run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunReport {
    /// The final counters.
    pub diagnostics: Diagnostics,
    /// Wall time, s.
    pub wall_s: f64,
    /// CPU time of the run's threads.
    pub cpu: ThreadCpu,
}

enum AcqMsg {
    Frame(Slot),
    EndBurst,
    End,
}

// Records move by value through the bounded channel: boxing the big variant would
// allocate per frame.
#[allow(clippy::large_enum_variant)]
enum WriterMsg {
    Frame(FrameRecord),
    Burst(BurstRecord),
    Log(LogLevel, String),
    End,
}

/// Runs `source` through `pipeline` into `sinks` until the source ends, a fatal error,
/// or `opts.stop`. Returns the counters; the first sink or source error is returned as
/// an error after the run has been wound down cleanly.
pub fn run(
    mut source: Box<dyn FrameSource>,
    pipeline: Pipeline,
    sinks: Vec<Box<dyn RecordSink>>,
    opts: RunOptions,
) -> Result<RunReport, RuntimeError> {
    let t0 = Instant::now();
    let stats = opts.stats.clone();
    let grid = pipeline.grid();
    let (w, h) = source.size();
    let nslots = opts.ring_slots.max(2);
    let nrec = opts.record_slots.max(2);

    let (free_tx, free_rx) = sync_channel::<Slot>(nslots);
    let (full_tx, full_rx) = sync_channel::<AcqMsg>(nslots + 2);
    for _ in 0..nslots {
        let slot = Slot {
            image: Image::new(w, h, 0),
            meta: FrameMeta {
                index: 0,
                t_s: 0.0,
                burst: 0,
                freestream_c: 0.0,
            },
        };
        free_tx
            .send(slot)
            .map_err(|_| RuntimeError::Thread("ring"))?;
    }
    let (rec_free_tx, rec_free_rx) = sync_channel::<FrameRecord>(nrec);
    let (burst_free_tx, burst_free_rx) = sync_channel::<BurstRecord>(2);
    for _ in 0..nrec {
        rec_free_tx
            .send(FrameRecord::new(grid.height))
            .map_err(|_| RuntimeError::Thread("records"))?;
    }
    for _ in 0..2 {
        burst_free_tx
            .send(BurstRecord::with_superres(&grid, pipeline.superres_grid()))
            .map_err(|_| RuntimeError::Thread("records"))?;
    }
    let (out_tx, out_rx) = sync_channel::<WriterMsg>(nrec + 4);

    let mut processor = Processor::new(pipeline, stats.clone());

    std::thread::scope(|scope| -> Result<RunReport, RuntimeError> {
        // Acquisition and processing run as jobs of a dedicated rayon pool, so the
        // stages' (and the simulator's) parallel loops start from a worker's own deque
        // (capacity kept after warm-up) instead of rayon's global injector, which
        // allocates a block every 63 jobs pushed from outside a pool.
        let acq_stats = stats.clone();
        let acq_out = out_tx.clone();
        let acq_opts = opts.clone();
        let proc_out = out_tx;
        let report = opts.report_to_stderr;
        // Two workers hold acquisition and processing; the others only ever run the
        // stages' parallel loops, so with one per CPU besides processing's own, the
        // loops get every CPU and never more threads than CPUs (a 1-CPU run has none:
        // the loops run inline, without a context switch per split).
        let cpus = std::thread::available_parallelism().map_or(2, |n| n.get());
        let workers = threads::pool_workers_override(cpus).unwrap_or(pool_workers(cpus));
        // Overlapping two frames' halves pays only with a second CPU.
        let overlap = opts.overlap && cpus > 1;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .thread_name(|i| format!("irfront-w{i}"))
            .build()
            .map_err(|_| RuntimeError::Thread("worker pool"))?;
        let frame_loop = std::thread::Builder::new()
            .name("irfront-loop".into())
            .spawn_scoped(scope, move || {
                let mut acq_result = Ok(());
                let (mut acq_cpu, mut proc_cpu) = (None, None);
                let r = &mut acq_result;
                let (ac, pc) = (&mut acq_cpu, &mut proc_cpu);
                pool.scope(|s| {
                    s.spawn(move |_| {
                        threads::name_current(c"irfront-acq");
                        *r = acquisition(
                            source.as_mut(),
                            free_rx,
                            full_tx,
                            acq_out,
                            &acq_stats,
                            &acq_opts,
                            (w, h),
                        );
                        *ac = threads::current_thread_cpu();
                    });
                    s.spawn(move |_| {
                        threads::name_current(c"irfront-proc");
                        processing(
                            &mut processor,
                            full_rx,
                            free_tx,
                            rec_free_rx,
                            burst_free_rx,
                            proc_out,
                            report,
                            overlap,
                        );
                        *pc = threads::current_thread_cpu();
                    });
                });
                (acq_result, acq_cpu, proc_cpu)
            })
            .map_err(|_| RuntimeError::Thread("frame loop"))?;

        // ---------------- writer (its own thread, lowest priority) ----------------
        // The sinks' work (JSON, zstd, PNG) runs when the frame loop leaves a core
        // idle: at nice 19 a waking pipeline thread preempts it (crate::threads).
        let writer_nice = threads::writer_nice();
        let writer_stats = stats.clone();
        let writer_opts = opts.clone();
        let writer = std::thread::Builder::new()
            .name("irfront-writer".into())
            .spawn_scoped(scope, move || {
                threads::lower_current_priority(writer_nice);
                let r = write_records(
                    sinks,
                    out_rx,
                    rec_free_tx,
                    burst_free_tx,
                    &writer_stats,
                    &writer_opts,
                );
                (r, threads::current_thread_cpu())
            })
            .map_err(|_| RuntimeError::Thread("writer"))?;
        let (acq_result, acq_cpu, proc_cpu) = frame_loop
            .join()
            .map_err(|_| RuntimeError::Thread("frame loop"))?;
        let ((mut sinks, mut faults), writer_cpu) =
            writer.join().map_err(|_| RuntimeError::Thread("writer"))?;
        let mut d = stats.snapshot();
        d.cpu_temp_c = cpu_temperature_c();
        for (i, s) in sinks.iter_mut().enumerate() {
            if let Err(e) = s.tick(&d) {
                faults.note(i, e, &stats);
            }
        }
        faults.broadcast(&mut sinks, &stats);
        for (i, s) in sinks.iter_mut().enumerate() {
            if let Err(e) = s.finish() {
                faults.note(i, e, &stats);
            }
        }
        let first_err = faults.finish();
        acq_result?;
        if let Some(e) = first_err {
            return Err(e);
        }
        Ok(RunReport {
            diagnostics: stats.snapshot(),
            wall_s: t0.elapsed().as_secs_f64(),
            cpu: ThreadCpu {
                acquisition_ms: threads::ms(acq_cpu),
                processing_ms: threads::ms(proc_cpu),
                writer_ms: threads::ms(writer_cpu),
                process_ms: threads::ms(threads::process_cpu()),
            },
        })
    })
}

/// Workers of the frame loop's pool on `cpus` CPUs: acquisition, processing, and one
/// per further CPU for the stages' parallel loops.
pub fn pool_workers(cpus: usize) -> usize {
    2 + cpus.max(1) - 1
}

/// The writer thread: every record through every sink, the counters to the sinks once
/// per `opts.tick`, records back to their pools; until the processing thread's `End`.
/// Returns the sinks (finished by the caller after the frame loop has ended) and the
/// fault reporter.
fn write_records(
    mut sinks: Vec<Box<dyn RecordSink>>,
    out_rx: Receiver<WriterMsg>,
    rec_free_tx: SyncSender<FrameRecord>,
    burst_free_tx: SyncSender<BurstRecord>,
    stats: &Arc<Stats>,
    opts: &RunOptions,
) -> (Vec<Box<dyn RecordSink>>, FaultReporter) {
    // Each kind of sink fault is said once, then counted (a full disk must not
    // fill stderr with one line per message).
    let mut faults = FaultReporter::new(opts.report_to_stderr);
    for s in sinks.iter_mut() {
        s.attach_stats(stats.clone());
    }
    let mut last_tick = Instant::now();
    loop {
        match out_rx.recv_timeout(opts.tick.min(Duration::from_millis(250))) {
            Ok(WriterMsg::Frame(rec)) => {
                for (i, s) in sinks.iter_mut().enumerate() {
                    if let Err(e) = s.frame(&rec) {
                        faults.note(i, e, stats);
                    }
                }
                let _ = rec_free_tx.send(rec);
            }
            Ok(WriterMsg::Burst(rec)) => {
                for (i, s) in sinks.iter_mut().enumerate() {
                    if let Err(e) = s.burst(&rec) {
                        faults.note(i, e, stats);
                    }
                }
                let _ = burst_free_tx.send(rec);
            }
            Ok(WriterMsg::Log(level, text)) => {
                for (i, s) in sinks.iter_mut().enumerate() {
                    if let Err(e) = s.log(level, &text) {
                        faults.note(i, e, stats);
                    }
                }
            }
            Ok(WriterMsg::End) | Err(RecvTimeoutError::Disconnected) => break,
            Err(RecvTimeoutError::Timeout) => {}
        }
        if last_tick.elapsed() >= opts.tick {
            last_tick = Instant::now();
            let mut d = stats.snapshot();
            d.cpu_temp_c = cpu_temperature_c();
            for (i, s) in sinks.iter_mut().enumerate() {
                if let Err(e) = s.tick(&d) {
                    faults.note(i, e, stats);
                }
            }
        }
        faults.broadcast(&mut sinks, stats);
    }
    (sinks, faults)
}

/// How a frame-loop thread waits: 64 spins, then sleeps from [`POLL_FIRST_SLEEP`]
/// doubling to [`POLL_MAX_SLEEP`]. A short wait is still answered within ~50 µs; a
/// long one (acquisition ahead of the pipeline with the ring full, for a whole frame)
/// wakes about once per millisecond instead of every 50 µs (×2 with the kernel's timer
/// slack), which on two cores was a context switch into the pipeline's loops ~10 000
/// times a second.
#[derive(Debug, Default)]
struct PollBackoff {
    spins: u32,
    sleep: Duration,
}

/// First sleep of a [`PollBackoff`].
const POLL_FIRST_SLEEP: Duration = Duration::from_micros(50);
/// Longest sleep of a [`PollBackoff`] (the added latency of a long wait, at most).
const POLL_MAX_SLEEP: Duration = Duration::from_millis(1);

impl PollBackoff {
    fn wait(&mut self) {
        if self.spins < 64 {
            self.spins += 1;
            std::hint::spin_loop();
        } else {
            self.sleep = if self.sleep.is_zero() {
                POLL_FIRST_SLEEP
            } else {
                (self.sleep * 2).min(POLL_MAX_SLEEP)
            };
            std::thread::sleep(self.sleep);
        }
    }
}

/// Blocking receive by polling: `try_recv`, then sleeps ([`PollBackoff`]).
///
/// `std::sync::mpmc` allocates its waiter context and waker entry lazily, the first time
/// a thread blocks on a channel; in the frame loop that first block can come at any
/// time (a pool that only runs dry under load), so the frame-loop threads never block
/// inside the channel. Measured by `tests/no_alloc.rs`.
fn recv_poll<T>(rx: &Receiver<T>) -> Result<T, RecvError> {
    let mut backoff = PollBackoff::default();
    loop {
        match rx.try_recv() {
            Ok(v) => return Ok(v),
            Err(TryRecvError::Disconnected) => return Err(RecvError),
            Err(TryRecvError::Empty) => backoff.wait(),
        }
    }
}

/// Blocking send by polling (see [`recv_poll`]); hands the value back if the receiver
/// has gone.
fn send_poll<T>(tx: &SyncSender<T>, mut v: T) -> Result<(), T> {
    let mut backoff = PollBackoff::default();
    loop {
        match tx.try_send(v) {
            Ok(()) => return Ok(()),
            Err(TrySendError::Disconnected(back)) => return Err(back),
            Err(TrySendError::Full(back)) => {
                v = back;
                backoff.wait();
            }
        }
    }
}

/// Queues a warning line from the processing thread without waiting: a full queue
/// loses the line (counted in [`Stats::log_lines_dropped`]), never the frame's time.
fn try_log(tx: &SyncSender<WriterMsg>, stats: &Stats, text: String) {
    if let Err(TrySendError::Full(_)) = tx.try_send(WriterMsg::Log(LogLevel::Warning, text)) {
        Stats::inc(&stats.log_lines_dropped);
    }
}

/// Sleeps `d` in 20 ms steps, returning early once `stop` is set.
fn sleep_unless(stop: &AtomicBool, d: Duration) {
    let t = Instant::now();
    while t.elapsed() < d && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(d.saturating_sub(t.elapsed()).min(Duration::from_millis(20)));
    }
}

/// A slot being filled: one of the ring's, or the private drop slot.
enum Held {
    Ring(Slot),
    Drop,
}

fn acquisition(
    source: &mut dyn FrameSource,
    free_rx: Receiver<Slot>,
    full_tx: SyncSender<AcqMsg>,
    log_tx: SyncSender<WriterMsg>,
    stats: &Stats,
    opts: &RunOptions,
    size: (usize, usize),
) -> Result<(), RuntimeError> {
    let live = source.is_live();
    let mut drop_slot = Image::new(size.0, size.1, 0u16);
    let mut delim = Delimiter::new(opts.bursts, opts.capture.clone());
    let mut spare: Option<Slot> = None;
    let mut backoff = Duration::from_millis(100);
    // Set by the first loss of an outage; the first frame after it logs the recovery.
    let mut lost_at: Option<Instant> = None;
    let mut reconnected = false;
    let mut result = Ok(());
    let log = |level, text: String| {
        if opts.report_to_stderr {
            eprintln!("irfront: {text}");
        }
        // Faults only: waiting for the writer is fine here, losing the line is not.
        let _ = send_poll(&log_tx, WriterMsg::Log(level, text));
    };
    while !opts.stop.load(Ordering::Relaxed) {
        let held = match spare.take() {
            Some(s) => Held::Ring(s),
            None if live => match free_rx.try_recv() {
                Ok(s) => Held::Ring(s),
                Err(TryRecvError::Empty) => Held::Drop,
                Err(TryRecvError::Disconnected) => break,
            },
            None => match recv_poll(&free_rx) {
                Ok(s) => Held::Ring(s),
                Err(_) => break,
            },
        };
        let (got, held) = match held {
            Held::Ring(mut s) => (source.next_frame(&mut s.image), Held::Ring(s)),
            Held::Drop => (source.next_frame(&mut drop_slot), Held::Drop),
        };
        match got {
            Ok(Some(mut meta)) => {
                Stats::inc(&stats.acquired);
                backoff = Duration::from_millis(100);
                if let Some(t) = lost_at.take() {
                    if reconnected {
                        Stats::inc(&stats.source_reconnects);
                    }
                    log(
                        LogLevel::Info,
                        format!(
                            "camera back after {:.1} s (frame {})",
                            t.elapsed().as_secs_f64(),
                            meta.index
                        ),
                    );
                }
                reconnected = false;
                opts.freestream.apply(&mut meta);
                let d = delim.on_frame(&mut meta);
                if d.close_before && send_poll(&full_tx, AcqMsg::EndBurst).is_err() {
                    break;
                }
                match held {
                    Held::Drop => Stats::inc(&stats.dropped),
                    Held::Ring(s) if !d.keep => {
                        Stats::inc(&stats.skipped);
                        spare = Some(s);
                    }
                    Held::Ring(mut s) => {
                        s.meta = meta;
                        if send_poll(&full_tx, AcqMsg::Frame(s)).is_err() {
                            break;
                        }
                    }
                }
                if d.close_after && send_poll(&full_tx, AcqMsg::EndBurst).is_err() {
                    break;
                }
            }
            Ok(None) => break,
            Err(e) => {
                if let Held::Ring(s) = held {
                    spare = Some(s);
                }
                match e {
                    SourceError::CorruptFrame { .. } => {
                        Stats::inc(&stats.corrupt);
                        log(LogLevel::Warning, format!("skipping {e}"));
                    }
                    SourceError::Lost { .. } => {
                        // One outage counts once, however many retries it takes.
                        if lost_at.is_none() {
                            Stats::inc(&stats.source_lost);
                            lost_at = Some(Instant::now());
                        }
                        log(
                            LogLevel::Warning,
                            format!("{e}; retrying in {} ms", backoff.as_millis()),
                        );
                        sleep_unless(&opts.stop, backoff);
                        backoff = (backoff * 2).min(Duration::from_secs(5));
                        if opts.stop.load(Ordering::Relaxed) {
                            break;
                        }
                        match source.reconnect() {
                            Ok(()) => reconnected = true,
                            Err(e2) => {
                                log(LogLevel::Warning, format!("reconnect failed: {e2}"));
                            }
                        }
                    }
                    SourceError::Fatal { .. } => {
                        log(LogLevel::Error, e.to_string());
                        result = Err(RuntimeError::Source(e));
                        break;
                    }
                }
            }
        }
    }
    let _ = send_poll(&full_tx, AcqMsg::End);
    result
}

/// The processing thread. With `overlap`, a frame's registration half runs alongside
/// the detection half of the frame before whenever the next frame is already waiting
/// (the processor is behind: two cores then share one frame's serial parts with the
/// other's); when nothing waits, the frame is finished at once (no added latency).
/// Every frame's record is the same either way.
#[allow(clippy::too_many_arguments)]
fn processing(
    processor: &mut Processor,
    full_rx: Receiver<AcqMsg>,
    free_tx: SyncSender<Slot>,
    rec_free_rx: Receiver<FrameRecord>,
    burst_free_rx: Receiver<BurstRecord>,
    out_tx: SyncSender<WriterMsg>,
    report: bool,
    overlap: bool,
) {
    let stats = processor.stats().clone();
    let stats = &*stats;
    let mut frames = FrameOut {
        out_tx: &out_tx,
        rec_free_rx: &rec_free_rx,
        spare: None,
        stats,
        report,
    };
    let mut spare_burst: Option<BurstRecord> = None;
    // Finishes a held frame, then closes the open burst; an unused record stays in
    // `spare_burst` so the pool never shrinks. False when the writer has gone.
    let mut close = |p: &mut Processor, frames: &mut FrameOut<'_>| -> bool {
        if !frames.flush(p) {
            return false;
        }
        let mut b = match spare_burst.take() {
            Some(b) => b,
            None => match recv_poll(&burst_free_rx) {
                Ok(b) => b,
                Err(_) => return false,
            },
        };
        if p.close_burst(&mut b) {
            if let Some(text) = p.take_fault_log() {
                if report {
                    eprintln!("irfront: {text}");
                }
                // The burst's record still goes out; a full queue loses only this line
                // (counted: `log_lines_dropped`).
                try_log(&out_tx, stats, text);
            }
            send_poll(&out_tx, WriterMsg::Burst(b)).is_ok()
        } else {
            spare_burst = Some(b);
            true
        }
    };
    // A message taken to see whether the next frame waits, handled next.
    let mut next: Option<AcqMsg> = None;
    loop {
        let msg = match next.take() {
            Some(m) => m,
            None => match recv_poll(&full_rx) {
                Ok(m) => m,
                Err(_) => break,
            },
        };
        match msg {
            AcqMsg::Frame(slot) => {
                if processor.starts_new_burst(&slot.meta) && !close(processor, &mut frames) {
                    break;
                }
                let Some(mut rec) = frames.record() else {
                    break;
                };
                let ok = if overlap {
                    let (previous, registered) = processor.push(&slot.image, slot.meta, &mut rec);
                    // The frame before first, then this one's skip: the plain loop's order.
                    let sent = frames.finished(previous, rec);
                    if let Err(e) = registered {
                        frames.skipped(slot.meta, &e);
                    }
                    sent
                } else {
                    match processor.frame(&slot.image, slot.meta, &mut rec) {
                        Ok(()) => frames.send(rec),
                        Err(e) => {
                            frames.skipped(slot.meta, &e);
                            frames.spare = Some(rec);
                            true
                        }
                    }
                };
                // The raw frame has been read into the pipeline's planes. The
                // acquisition thread may have finished already: the slot is then
                // simply dropped, and the queued messages are still processed.
                let _ = send_poll(&free_tx, slot);
                if !ok {
                    break;
                }
                if processor.holds_frame() {
                    match full_rx.try_recv() {
                        Ok(AcqMsg::Frame(s)) => next = Some(AcqMsg::Frame(s)),
                        // Nothing waits, or the burst or run ends: finish it now.
                        Ok(m) => {
                            next = Some(m);
                            if !frames.flush(processor) {
                                break;
                            }
                        }
                        Err(_) => {
                            if !frames.flush(processor) {
                                break;
                            }
                        }
                    }
                }
            }
            AcqMsg::EndBurst => {
                if !close(processor, &mut frames) {
                    break;
                }
            }
            AcqMsg::End => {
                close(processor, &mut frames);
                break;
            }
        }
    }
    let _ = send_poll(&out_tx, WriterMsg::End);
}

/// The processing thread's frame records: taken from the pool, sent to the writer,
/// one kept back when a frame produced none.
struct FrameOut<'a> {
    out_tx: &'a SyncSender<WriterMsg>,
    rec_free_rx: &'a Receiver<FrameRecord>,
    spare: Option<FrameRecord>,
    stats: &'a Stats,
    report: bool,
}

impl FrameOut<'_> {
    /// A free record (the spare, or the next back from the writer); `None` when the
    /// writer has gone.
    fn record(&mut self) -> Option<FrameRecord> {
        match self.spare.take() {
            Some(r) => Some(r),
            None => recv_poll(self.rec_free_rx).ok(),
        }
    }

    /// Sends a filled record; false when the writer has gone.
    fn send(&mut self, rec: FrameRecord) -> bool {
        send_poll(self.out_tx, WriterMsg::Frame(rec)).is_ok()
    }

    /// Says that a frame was skipped.
    fn skipped(&mut self, meta: FrameMeta, e: &irfront_core::CoreError) {
        let text = format!("frame {}: pipeline: {e}; skipped", meta.index);
        if self.report {
            eprintln!("irfront: {text}");
        }
        try_log(self.out_tx, self.stats, text);
    }

    /// Sends `rec` if the frame it was handed for finished into it, else keeps it;
    /// false when the writer has gone.
    fn finished(&mut self, f: Finished, rec: FrameRecord) -> bool {
        match f {
            Finished::Filled => self.send(rec),
            Finished::Nothing => {
                self.spare = Some(rec);
                true
            }
            Finished::Failed(meta, e) => {
                self.skipped(meta, &e);
                self.spare = Some(rec);
                true
            }
        }
    }

    /// Finishes the processor's held frame, if any; false when the writer has gone.
    fn flush(&mut self, p: &mut Processor) -> bool {
        if !p.holds_frame() {
            return true;
        }
        let Some(mut rec) = self.record() else {
            return false;
        };
        let f = p.flush(&mut rec);
        self.finished(f, rec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_writer_queue_counts_the_lost_log_line() {
        let stats = Stats::default();
        let (tx, rx) = sync_channel::<WriterMsg>(1);
        try_log(&tx, &stats, "first".into());
        try_log(&tx, &stats, "second".into());
        assert_eq!(stats.snapshot().log_lines_dropped, 1);
        assert!(matches!(rx.try_recv(), Ok(WriterMsg::Log(_, t)) if t == "first"));
        // A writer that has gone is not a full queue: nothing is counted.
        drop(rx);
        try_log(&tx, &stats, "third".into());
        assert_eq!(stats.snapshot().log_lines_dropped, 1);
    }

    #[test]
    fn poll_backoff_doubles_to_its_cap() {
        let mut b = PollBackoff {
            spins: 64,
            ..PollBackoff::default()
        };
        let mut seen = Vec::new();
        for _ in 0..7 {
            b.wait();
            seen.push(b.sleep.as_micros());
        }
        assert_eq!(seen, [50, 100, 200, 400, 800, 1000, 1000]);
    }

    #[test]
    fn one_loop_thread_per_cpu() {
        // 1 CPU: the loops run inline in processing; 2 CPUs: one helper.
        assert_eq!(pool_workers(1), 2);
        assert_eq!(pool_workers(2), 3);
        assert_eq!(pool_workers(0), 2);
    }
}
