//! MAVLink telemetry (FORMAT.md §4): `HEARTBEAT` at 1 Hz, per burst the
//! `NAMED_VALUE_FLOAT` group of [`burst_group`] (`XTR_BURST` … `XTR_XC`, one
//! `time_boot_ms`) and its quality warnings, `STATUSTEXT` for faults, the camera capture protocol
//! (`MAV_CMD_IMAGE_START_CAPTURE` → `COMMAND_ACK`, `CAMERA_IMAGE_CAPTURED` per frame,
//! `CAMERA_CAPTURE_STATUS`), answers to `MAV_CMD_REQUEST_MESSAGE`, optional MAVLink 2
//! signing (unsigned or badly signed frames rejected and counted).
//!
//! One thread owns the link: it (re)opens it with exponential backoff (0.1 s … 5 s),
//! reads and answers commands and sends the heartbeat. The writer thread sends through
//! [`Telemetry::send`]; while the link is down messages are dropped and counted, and the
//! run goes on. Burst groups that could not go out are kept ([`backlog`], fixed
//! capacity) and sent, oldest first and with their first `time_boot_ms`, right after the
//! `STATUSTEXT` that says the link is back. The ground can also ask for a burst it
//! missed while the link stayed up (a radio dropping packets):
//! `MAV_CMD_REQUEST_MESSAGE` with `param1` 251 (`NAMED_VALUE_FLOAT`) and `param2` the
//! burst id is answered from the [`history`] of recent groups (`COMMAND_ACK` then the
//! group with its first `time_boot_ms`, or `MAV_RESULT_FAILED` when it is no longer
//! kept); each heartbeat's `custom_mode` is the newest burst id plus one, so a ground
//! that missed the last bursts knows it even if no newer burst follows. A group goes
//! out whole: groups sent from two threads never interleave.

pub mod backlog;
pub mod burst_group;
pub mod commands;
pub mod frames;
pub mod history;
pub mod link;

use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use mavlink::dialects::common::{MavMessage, MavSeverity};
use mavlink::error::MessageReadError;
use mavlink::{
    MAVLinkMessageRaw, MavlinkReader, MavlinkVersion, Message as _, SigningConfig, SigningData,
};

use crate::RuntimeError;
use crate::burst::CaptureControl;
use crate::diagnostics::{Diagnostics, Stats};
use crate::records::{BurstRecord, FrameRecord};
use crate::sink::{LogLevel, RecordSink};
pub use burst_group::QualityWarnings;
use frames::{MAX_FRAME, MavFramer};
pub use link::LinkSpec;

/// Telemetry settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryConfig {
    /// The link.
    pub link: LinkSpec,
    /// Our MAVLink system id.
    pub system_id: u8,
    /// Our MAVLink component id (default `MAV_COMP_ID_CAMERA` = 100).
    pub component_id: u8,
    /// MAVLink 2 signing key; when set, outgoing frames are signed and unsigned incoming
    /// ones rejected.
    pub signing_key: Option<[u8; 32]>,
    /// Signing link id.
    pub link_id: u8,
    /// Bursts are delimited by capture commands.
    pub command_mode: bool,
    /// `NAMED_VALUE_FLOAT` name carrying the freestream temperature, °C.
    pub freestream_name: Option<String>,
    /// Echo what is downlinked on stdout.
    pub echo: bool,
    /// When a burst earns the crew a `STATUSTEXT` warning.
    pub warnings: QualityWarnings,
}

struct Shared {
    cfg: TelemetryConfig,
    framer: Mutex<MavFramer>,
    writer: Mutex<Option<Box<dyn Write + Send>>>,
    stats: Arc<Stats>,
    capture: Arc<CaptureControl>,
    freestream: Arc<AtomicU64>,
    stop: AtomicBool,
    boot: Instant,
    backlog: Mutex<backlog::Backlog>,
    history: Mutex<history::History>,
    /// Held while a burst group goes out, so that two groups never interleave.
    group: Mutex<()>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    fn time_boot_ms(&self) -> u32 {
        self.boot.elapsed().as_millis() as u32
    }

    /// The heartbeat's `custom_mode`: the newest burst id closed plus one (0: none).
    fn heartbeat_mode(&self) -> u32 {
        lock(&self.history)
            .last_id()
            .map_or(0, |i| i.saturating_add(1))
    }

    /// Sends one burst's group, whole (no other group interleaves); true if all of it
    /// went out.
    fn send_group(&self, g: &backlog::PendingGroup) -> bool {
        let _whole = lock(&self.group);
        let mut ok = true;
        for m in &burst_group::group_of(&g.values, g.time_boot_ms) {
            ok &= self.send(m);
        }
        ok
    }

    /// Keeps a group the link could not carry (the oldest gives way when full).
    fn keep(&self, g: backlog::PendingGroup) {
        if lock(&self.backlog).push(g).is_some() {
            Stats::inc(&self.stats.bursts_unsent);
        }
    }

    /// Sends the kept groups, oldest first, until the backlog is empty or the link fails
    /// again.
    fn resend_backlog(&self) {
        loop {
            let Some(g) = lock(&self.backlog).pop() else {
                return;
            };
            if self.send_group(&g) {
                Stats::inc(&self.stats.bursts_resent);
            } else {
                lock(&self.backlog).unpop(g);
                return;
            }
        }
    }

    fn send(&self, msg: &MavMessage) -> bool {
        let mut buf = [0u8; MAX_FRAME];
        let n = lock(&self.framer).encode(msg, &mut buf);
        let mut w = lock(&self.writer);
        let Some(port) = w.as_mut() else {
            Stats::inc(&self.stats.mav_unsent);
            return false;
        };
        match port.write_all(&buf[..n]).and_then(|()| port.flush()) {
            Ok(()) => {
                Stats::inc(&self.stats.mav_sent);
                true
            }
            Err(_) => {
                Stats::inc(&self.stats.link_errors);
                *w = None; // the link thread reopens it
                false
            }
        }
    }
}

/// The telemetry link and its thread.
pub struct Telemetry {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Telemetry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Telemetry")
            .field("link", &self.shared.cfg.link)
            .finish_non_exhaustive()
    }
}

impl Telemetry {
    /// Starts the link thread. The link need not be up yet: it is retried with backoff.
    pub fn start(
        cfg: TelemetryConfig,
        stats: Arc<Stats>,
        capture: Arc<CaptureControl>,
        freestream: Arc<AtomicU64>,
    ) -> Result<Self, RuntimeError> {
        let shared = Arc::new(Shared {
            framer: Mutex::new(MavFramer::new(
                cfg.system_id,
                cfg.component_id,
                cfg.signing_key,
                cfg.link_id,
            )),
            cfg,
            writer: Mutex::new(None),
            stats,
            capture,
            freestream,
            stop: AtomicBool::new(false),
            boot: Instant::now(),
            backlog: Mutex::new(backlog::Backlog::default()),
            history: Mutex::new(history::History::default()),
            group: Mutex::new(()),
        });
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("irfront-mavlink".into())
            .spawn(move || link_loop(&s))
            .map_err(RuntimeError::Telemetry)?;
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }

    /// Sends one message now (dropped if the link is down); true if it went out.
    pub fn send(&self, msg: &MavMessage) -> bool {
        self.shared.send(msg)
    }

    /// ms since the telemetry started (the `time_boot_ms` of every message).
    pub fn time_boot_ms(&self) -> u32 {
        self.shared.time_boot_ms()
    }

    /// True while the link is open.
    pub fn is_connected(&self) -> bool {
        lock(&self.shared.writer).is_some()
    }

    /// Waits up to `timeout` for the link to open.
    pub fn wait_connected(&self, timeout: Duration) -> bool {
        let t = Instant::now();
        while t.elapsed() < timeout {
            if self.is_connected() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.is_connected()
    }

    /// Stops the link thread.
    pub fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    /// A sink that downlinks each burst's numbers (and, in command mode, a
    /// `CAMERA_IMAGE_CAPTURED` per frame).
    pub fn sink(&self) -> TelemetrySink {
        TelemetrySink {
            shared: self.shared.clone(),
            last: Diagnostics::default(),
            image_index: 0,
            burst: None,
        }
    }
}

impl Drop for Telemetry {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Shortest and longest wait between two attempts to open the link.
const BACKOFF_MIN: Duration = Duration::from_millis(100);
const BACKOFF_MAX: Duration = Duration::from_secs(5);
/// A link that stayed up this long resets the backoff when it fails.
const STABLE_LINK: Duration = Duration::from_secs(2);

/// The `STATUSTEXT` sent once a lost link is back (≤ 50 characters).
fn link_back_text(down: Duration, unsent: u64) -> String {
    format!(
        "irfront: link back after {:.1} s, {} unsent",
        down.as_secs_f64().min(99_999.9),
        unsent.min(999_999)
    )
}

fn link_loop(s: &Shared) {
    let mut backoff = BACKOFF_MIN;
    let mut next_hb = Instant::now();
    let mut reported_down = false;
    // When an open link last failed, and the unsent-message count at that moment.
    let mut lost: Option<(Instant, u64)> = None;
    let signing = s
        .cfg
        .signing_key
        .map(|k| SigningData::from_config(SigningConfig::new(k, s.cfg.link_id, false, false)));
    while !s.stop.load(Ordering::SeqCst) {
        let (reader, writer) = match link::open(&s.cfg.link) {
            Ok(h) => h,
            Err(e) => {
                Stats::inc(&s.stats.link_errors);
                if !reported_down {
                    eprintln!(
                        "irfront: telemetry link {} unavailable: {e}; retrying",
                        s.cfg.link
                    );
                    reported_down = true;
                }
                sleep_unless_stopped(s, backoff);
                backoff = (backoff * 2).min(BACKOFF_MAX);
                continue;
            }
        };
        if reported_down {
            eprintln!("irfront: telemetry link {} up", s.cfg.link);
        }
        *lock(&s.writer) = Some(writer);
        if let Some((t, unsent_then)) = lost.take() {
            // Tell the ground what it missed, and count the reconnect.
            Stats::inc(&s.stats.link_reconnects);
            let unsent = s
                .stats
                .mav_unsent
                .load(Ordering::Relaxed)
                .saturating_sub(unsent_then);
            s.send(&frames::statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                &link_back_text(t.elapsed(), unsent),
            ));
            s.resend_backlog();
            next_hb = Instant::now();
        }
        let up = Instant::now();
        let mut rd = MavlinkReader::new(reader);
        loop {
            if s.stop.load(Ordering::SeqCst) {
                return;
            }
            if Instant::now() >= next_hb {
                s.send(&frames::heartbeat_with(s.heartbeat_mode()));
                next_hb += Duration::from_secs(1);
                if next_hb < Instant::now() {
                    next_hb = Instant::now() + Duration::from_secs(1);
                }
            }
            if lock(&s.writer).is_none() {
                break; // a write failed: reopen
            }
            match rd.read_any_raw_message::<MavMessage>() {
                Ok(raw) => on_raw(s, &raw, signing.as_ref()),
                Err(MessageReadError::Io(e)) if link::is_timeout(&e) => {}
                Err(MessageReadError::Io(_)) => {
                    Stats::inc(&s.stats.link_errors);
                    *lock(&s.writer) = None;
                    break;
                }
                Err(MessageReadError::Parse(_)) => {}
            }
        }
        // The link failed (hang-up, unplugged adapter, vanished pty): reopen it.
        eprintln!("irfront: telemetry link {} lost; reopening", s.cfg.link);
        reported_down = true;
        lost = Some((Instant::now(), s.stats.mav_unsent.load(Ordering::Relaxed)));
        if up.elapsed() >= STABLE_LINK {
            backoff = BACKOFF_MIN;
        }
        sleep_unless_stopped(s, backoff);
        backoff = (backoff * 2).min(BACKOFF_MAX);
    }
}

fn sleep_unless_stopped(s: &Shared, d: Duration) {
    let t = Instant::now();
    while t.elapsed() < d && !s.stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn on_raw(s: &Shared, raw: &MAVLinkMessageRaw, signing: Option<&SigningData>) {
    let (version, id, payload) = match raw {
        MAVLinkMessageRaw::V1(m) => (MavlinkVersion::V1, u32::from(m.message_id()), m.payload()),
        MAVLinkMessageRaw::V2(m) => (MavlinkVersion::V2, m.message_id(), m.payload()),
    };
    if let Some(sd) = signing {
        let ok = match raw {
            MAVLinkMessageRaw::V1(_) => false,
            MAVLinkMessageRaw::V2(m) => sd.verify_signature(m),
        };
        if !ok {
            Stats::inc(&s.stats.mav_rejected);
            return;
        }
    }
    let Ok(msg) = MavMessage::parse(version, id, payload) else {
        return;
    };
    Stats::inc(&s.stats.mav_received);
    let name = s.cfg.freestream_name.as_deref();
    let ctx = commands::CommandContext {
        system_id: s.cfg.system_id,
        component_id: s.cfg.component_id,
        command_mode: s.cfg.command_mode,
        capture: &s.capture,
        time_boot_ms: s.time_boot_ms(),
        freestream_name: name,
        heartbeat_mode: s.heartbeat_mode(),
    };
    let (replies, effect) = commands::handle(&ctx, &msg);
    for r in &replies {
        s.send(r);
    }
    match effect {
        commands::Effect::Freestream(v) => s.freestream.store(v.to_bits(), Ordering::Relaxed),
        commands::Effect::Resend(id) => resend_requested(s, id),
        commands::Effect::None => {}
    }
}

/// Answers the ground's request for burst `id`'s group: the group again from the
/// history, with its first `time_boot_ms`, or `MAV_RESULT_FAILED` if it is not kept.
fn resend_requested(s: &Shared, id: u32) {
    use mavlink::dialects::common::{MavCmd, MavResult};
    let found = lock(&s.history).find(id);
    let ack = |r| frames::command_ack(MavCmd::MAV_CMD_REQUEST_MESSAGE, r);
    match found {
        Some(g) => {
            s.send(&ack(MavResult::MAV_RESULT_ACCEPTED));
            if s.send_group(&g) {
                Stats::inc(&s.stats.bursts_requested);
            }
        }
        None => {
            Stats::inc(&s.stats.bursts_request_unknown);
            s.send(&ack(MavResult::MAV_RESULT_FAILED));
        }
    }
}

/// The writer-thread side of the telemetry.
pub struct TelemetrySink {
    shared: Arc<Shared>,
    last: Diagnostics,
    image_index: i32,
    burst: Option<i64>,
}

impl std::fmt::Debug for TelemetrySink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TelemetrySink").finish_non_exhaustive()
    }
}

impl RecordSink for TelemetrySink {
    fn frame(&mut self, rec: &FrameRecord) -> Result<(), RuntimeError> {
        if !self.shared.cfg.command_mode {
            return Ok(());
        }
        if self.burst != Some(rec.meta.burst) {
            self.burst = Some(rec.meta.burst);
            self.image_index = 0;
        }
        let utc_us = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_micros() as u64)
            .unwrap_or(0);
        self.shared.send(&frames::camera_image_captured(
            self.shared.time_boot_ms(),
            utc_us,
            self.image_index,
        ));
        self.image_index += 1;
        Ok(())
    }

    fn burst(&mut self, rec: &BurstRecord) -> Result<(), RuntimeError> {
        let s = &rec.summary;
        let t = self.shared.time_boot_ms();
        let g = backlog::PendingGroup {
            values: burst_group::values(s),
            time_boot_ms: t,
        };
        lock(&self.shared.history).record(g);
        if !self.shared.send_group(&g) {
            self.shared.keep(g);
        }
        for text in burst_group::warnings(s, &self.shared.cfg.warnings) {
            self.shared.send(&burst_group::warning_message(&text));
        }
        if self.shared.cfg.command_mode {
            self.shared.send(&frames::camera_capture_status(
                t,
                self.shared.capture.is_active(),
            ));
        }
        if self.shared.cfg.echo {
            println!(
                "mavlink: NAMED_VALUE_FLOAT XTR_BURST={} XTR_XC={:.4} XTR_UNC={:.4} time_boot_ms={t}",
                s.burst, s.dominant_xc as f32, s.uncertainty_xc as f32
            );
        }
        Ok(())
    }

    fn tick(&mut self, d: &Diagnostics) -> Result<(), RuntimeError> {
        let new = |a: u64, b: u64| a.saturating_sub(b);
        let (dr, co, pe, lo) = (
            new(d.dropped, self.last.dropped),
            new(d.corrupt, self.last.corrupt),
            new(d.pipeline_errors, self.last.pipeline_errors),
            new(d.source_lost, self.last.source_lost),
        );
        if dr + co + pe + lo > 0 {
            let text = format!("irfront: +{dr} dropped +{co} corrupt +{pe} failed +{lo} lost");
            self.shared.send(&frames::statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                &text,
            ));
        }
        self.last = *d;
        Ok(())
    }

    fn log(&mut self, level: LogLevel, text: &str) -> Result<(), RuntimeError> {
        if level == LogLevel::Error {
            self.shared
                .send(&frames::statustext(MavSeverity::MAV_SEVERITY_ERROR, text));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_back_text_fits_a_statustext() {
        let t = link_back_text(Duration::from_secs(86_400 * 3), u64::MAX);
        assert!(t.len() <= 50, "{} chars: {t}", t.len());
        assert_eq!(
            link_back_text(Duration::from_millis(3300), 7),
            "irfront: link back after 3.3 s, 7 unsent"
        );
    }
}
