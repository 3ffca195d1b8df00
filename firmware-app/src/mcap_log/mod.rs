//! The MCAP log (FORMAT.md §5; topics and schemas in `docs/mcap.md`).
//!
//! Chunked, zstd-compressed. Chunks are closed by this sink, never by the library: after
//! `chunk_bytes` of message data, after `flush_interval`, after every burst and before
//! rotation; closing a chunk also flushes the file, so a `kill -9` loses at most the
//! open chunk. Files rotate by size and age (`irfront run`); each file is
//! self-contained (schemas, channels, rig metadata and attachment repeated).
//!
//! Disk faults (`docs/reliability.md`): below the low-water mark images are skipped and
//! the compact records kept ([`space`]); a failed write closes that file as cleanly as
//! the disk allows ([`salvage`]) and, for rotating logs, a new file opens once space
//! allows, so one failure never ends logging for the flight; burst summaries written
//! while no file was open are kept (bounded) and written first into the new file. Each
//! kind of fault is said once, then counted ([`faults`]).

pub mod burst_extra;
pub mod clock;
pub mod faults;
/// The Foxglove message types (one copy, shared with the ground tools).
pub use irfront_wire::foxglove;
pub mod png;
pub mod salvage;
pub mod schemas;
pub mod space;

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ::mcap::records::{MessageHeader, Metadata};
use ::mcap::{Attachment, Compression, WriteOptions, Writer};
use irfront_core::grid::Grid;
use prost::Message as _;

use crate::RuntimeError;
use crate::diagnostics::Diagnostics;
use crate::records::{BurstRecord, FrameRecord};
use crate::sink::{LogLevel, RecordSink};
use clock::{RunClock, SystemClock, WallClock};
use faults::McapFaults;
use space::SpacePolicy;

/// Field number of `data` in `foxglove.RawImage` (`wire/proto/foxglove/RawImage.proto`).
const RAW_IMAGE_DATA_TAG: u32 = 6;

pub use irfront_wire::topics::{
    TOPIC_AVERAGE, TOPIC_DIAGNOSTICS, TOPIC_FRONT, TOPIC_HUMAN, TOPIC_LOG, TOPIC_POSE,
    TOPIC_SUMMARY, TOPIC_SUPERRES,
};

/// Where the log goes.
#[derive(Debug, Clone, PartialEq)]
pub enum McapTarget {
    /// One file (replay, demo).
    File(PathBuf),
    /// Rotating files `irfront-<unix s>-<seq>.mcap` in a directory.
    Rotating {
        /// The directory (created if missing).
        dir: PathBuf,
        /// Start a new file after this many bytes on disk.
        max_bytes: u64,
        /// Start a new file after this long.
        max_age: Duration,
    },
}

/// MCAP settings.
#[derive(Debug, Clone, PartialEq)]
pub struct McapOptions {
    /// Target file or directory.
    pub target: McapTarget,
    /// Close the chunk after this many bytes of message data.
    pub chunk_bytes: u64,
    /// Close the chunk at least this often.
    pub flush_interval: Duration,
    /// Images are written only while this many bytes stay free after them (0 = no
    /// check: replay, demo).
    pub low_water_bytes: u64,
}

impl McapOptions {
    /// One file with the default chunking (1 MiB, 1 s).
    pub fn file(path: impl Into<PathBuf>) -> Self {
        Self {
            target: McapTarget::File(path.into()),
            chunk_bytes: 1 << 20,
            flush_interval: Duration::from_secs(1),
            low_water_bytes: 0,
        }
    }
}

/// What the log records about the run once per file.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    /// The rig, as TOML text.
    pub rig_toml: String,
    /// Calibration summary (metadata `irfront.calibration`).
    pub calibration: BTreeMap<String, String>,
    /// Free-form facts about the run (metadata `irfront.run`).
    pub run: BTreeMap<String, String>,
}

struct Channels {
    front: u16,
    pose: u16,
    summary: u16,
    average: u16,
    superres: u16,
    human: u16,
    diagnostics: u16,
    log: u16,
    burst_front: u16,
    burst_pdf: u16,
}

struct OpenFile {
    path: PathBuf,
    w: Writer<BufWriter<File>>,
    ch: Channels,
    opened: Instant,
    unflushed: u64,
    last_flush: Instant,
    /// A second handle on the file: its length and its file system's free space.
    fd: File,
    /// File length at the end of the last complete chunk (where a failed file is cut).
    good_len: u64,
    /// Messages written since the last complete chunk (lost if the file fails).
    since_flush: u64,
}

/// Burst summaries kept while no file is open, at most.
const MAX_HELD_SUMMARIES: usize = 4096;
/// A closed rotating log tries to reopen at most this often.
const REOPEN_INTERVAL: Duration = Duration::from_secs(1);

/// The MCAP sink.
pub struct McapSink {
    opts: McapOptions,
    info: RunInfo,
    z_mm: Vec<f32>,
    grid: Grid,
    file: Option<OpenFile>,
    files: Vec<PathBuf>,
    seq: u32,
    rotation: u32,
    clock_ns: u64,
    buf: Vec<u8>,
    png: Vec<u8>,
    faults: McapFaults,
    /// Since when no file has been open after a failure, and the last reopen attempt.
    down: Option<(Instant, Instant)>,
    /// Burst summaries (log time, JSON) written while no file was open.
    held: VecDeque<(u64, Vec<u8>)>,
    /// File names and attachment times (immune to system clock steps).
    clock: RunClock,
}

impl std::fmt::Debug for McapSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink")
            .field("files", &self.files)
            .finish_non_exhaustive()
    }
}

fn mcap_err(path: &Path) -> impl Fn(::mcap::McapError) -> RuntimeError + '_ {
    move |source| RuntimeError::Mcap {
        path: path.into(),
        source,
    }
}

impl McapSink {
    /// Opens the first file and writes the schemas, channels and run metadata.
    pub fn create(opts: McapOptions, grid: Grid, info: RunInfo) -> Result<Self, RuntimeError> {
        Self::create_with_clock(opts, grid, info, &SystemClock)
    }

    /// [`Self::create`], with the run's start time read from `wall` (tests step it).
    pub fn create_with_clock(
        opts: McapOptions,
        grid: Grid,
        info: RunInfo,
        wall: &dyn WallClock,
    ) -> Result<Self, RuntimeError> {
        let z_mm = (0..grid.height).map(|i| grid.z(i) as f32).collect();
        let mut s = Self {
            opts,
            info,
            z_mm,
            grid,
            file: None,
            files: Vec::new(),
            seq: 0,
            rotation: 0,
            clock_ns: 0,
            buf: Vec::with_capacity(64 * 1024),
            png: Vec::new(),
            faults: McapFaults::default(),
            down: None,
            held: VecDeque::new(),
            clock: RunClock::start(wall),
        };
        match s.open_next() {
            Ok(()) => {}
            // A flight starting on a full card still flies (telemetry goes on); the
            // log opens once space allows.
            Err(e) if s.rotating() && !matches!(e, RuntimeError::Config { .. }) => {
                s.faults.open_failed(&e.to_string());
                let now = Instant::now();
                s.down = Some((now, now));
            }
            Err(e) => return Err(e),
        }
        Ok(s)
    }

    fn rotating(&self) -> bool {
        matches!(self.opts.target, McapTarget::Rotating { .. })
    }

    fn policy(&self) -> SpacePolicy {
        SpacePolicy {
            low_water_bytes: self.opts.low_water_bytes,
        }
    }

    /// Counters of the faults handled so far.
    pub fn faults(&self) -> &McapFaults {
        &self.faults
    }

    /// Every file written so far, in order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    fn next_path(&mut self) -> Result<PathBuf, RuntimeError> {
        match &self.opts.target {
            McapTarget::File(p) => Ok(p.clone()),
            McapTarget::Rotating { dir, .. } => {
                std::fs::create_dir_all(dir).map_err(|e| RuntimeError::io(dir, e))?;
                let secs = self.clock.now_ns() / 1_000_000_000;
                let p = dir.join(format!("irfront-{secs}-{:04}.mcap", self.rotation));
                self.rotation += 1;
                Ok(p)
            }
        }
    }

    fn open_next(&mut self) -> Result<(), RuntimeError> {
        let path = self.next_path()?;
        let f = File::create(&path).map_err(|e| RuntimeError::io(&path, e))?;
        let fd = match f.try_clone() {
            Ok(fd) => fd,
            Err(e) => {
                let _ = std::fs::remove_file(&path);
                return Err(RuntimeError::io(&path, e));
            }
        };
        match self.write_head(&path, f) {
            Ok((w, ch)) => {
                let good_len = fd.metadata().map(|m| m.len()).unwrap_or(0);
                self.files.push(path.clone());
                self.file = Some(OpenFile {
                    path,
                    w,
                    ch,
                    opened: Instant::now(),
                    unflushed: 0,
                    last_flush: Instant::now(),
                    fd,
                    good_len,
                    since_flush: 0,
                });
                Ok(())
            }
            Err(e) => {
                // Nothing but the header reached it (the failed writer is gone):
                // not worth its space.
                let _ = std::fs::remove_file(&path);
                Err(e)
            }
        }
    }

    /// Writes the header, schemas, channels, metadata and rig attachment of a new file.
    fn write_head(
        &self,
        path: &Path,
        f: File,
    ) -> Result<(Writer<BufWriter<File>>, Channels), RuntimeError> {
        let path_for_err = path.to_path_buf();
        let e = mcap_err(&path_for_err);
        // Single-threaded zstd, in this (the writer's) thread: mcap's default spawns
        // one zstd worker per CPU with ~40 MB of job buffers (massif), which on the
        // aircraft's two cores would compete with the pipeline for CPU and grow the
        // resident set; the writer thread has time to spare between bursts.
        let mut w = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .chunk_size(None)
            .profile("")
            .library(concat!("irfront ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(256 * 1024, f))
            .map_err(&e)?;
        let none = BTreeMap::new();
        let json = |w: &mut Writer<_>, name: &str, schema: String, topic: &str| {
            let id = w.add_schema(name, "jsonschema", schema.as_bytes())?;
            w.add_channel(id, topic, "json", &none)
        };
        let proto = |w: &mut Writer<_>, name: &str, fds: &[u8], topic: &str| {
            let id = w.add_schema(name, "protobuf", fds)?;
            w.add_channel(id, topic, "protobuf", &none)
        };
        let ch = Channels {
            front: json(
                &mut w,
                schemas::FRONT_SCHEMA_NAME,
                schemas::front_schema(),
                TOPIC_FRONT,
            )
            .map_err(&e)?,
            pose: json(
                &mut w,
                schemas::POSE_SCHEMA_NAME,
                schemas::pose_schema(),
                TOPIC_POSE,
            )
            .map_err(&e)?,
            summary: json(
                &mut w,
                schemas::SUMMARY_SCHEMA_NAME,
                schemas::summary_schema(),
                TOPIC_SUMMARY,
            )
            .map_err(&e)?,
            average: proto(
                &mut w,
                "foxglove.RawImage",
                foxglove::RAW_IMAGE_FDS,
                TOPIC_AVERAGE,
            )
            .map_err(&e)?,
            superres: proto(
                &mut w,
                "foxglove.RawImage",
                foxglove::RAW_IMAGE_FDS,
                TOPIC_SUPERRES,
            )
            .map_err(&e)?,
            human: proto(
                &mut w,
                "foxglove.CompressedImage",
                foxglove::COMPRESSED_IMAGE_FDS,
                TOPIC_HUMAN,
            )
            .map_err(&e)?,
            diagnostics: json(
                &mut w,
                schemas::DIAGNOSTICS_SCHEMA_NAME,
                schemas::diagnostics_schema(),
                TOPIC_DIAGNOSTICS,
            )
            .map_err(&e)?,
            log: proto(&mut w, "foxglove.Log", foxglove::LOG_FDS, TOPIC_LOG).map_err(&e)?,
            burst_front: json(
                &mut w,
                burst_extra::BURST_FRONT_SCHEMA_NAME,
                burst_extra::burst_front_schema(),
                burst_extra::TOPIC_BURST_FRONT,
            )
            .map_err(&e)?,
            burst_pdf: json(
                &mut w,
                burst_extra::BURST_PDF_SCHEMA_NAME,
                burst_extra::burst_pdf_schema(),
                burst_extra::TOPIC_BURST_PDF,
            )
            .map_err(&e)?,
        };
        let mut rig = BTreeMap::new();
        rig.insert("rig.toml".to_string(), self.info.rig_toml.clone());
        w.write_metadata(&Metadata {
            name: "irfront.rig".into(),
            metadata: rig,
        })
        .map_err(&e)?;
        w.write_metadata(&Metadata {
            name: "irfront.calibration".into(),
            metadata: self.info.calibration.clone(),
        })
        .map_err(&e)?;
        w.write_metadata(&Metadata {
            name: "irfront.run".into(),
            metadata: self.info.run.clone(),
        })
        .map_err(&e)?;
        let now = self.clock.now_ns();
        w.attach(&Attachment {
            log_time: now,
            create_time: now,
            name: "rig.toml".into(),
            media_type: "application/toml".into(),
            data: std::borrow::Cow::Borrowed(self.info.rig_toml.as_bytes()),
        })
        .map_err(&e)?;
        w.flush().map_err(&e)?;
        Ok((w, ch))
    }

    fn close(&mut self) -> Result<(), RuntimeError> {
        if let Some(mut f) = self.file.take() {
            if let Err(e) = f.w.finish() {
                self.file = Some(f);
                return self.fail(e);
            }
        }
        Ok(())
    }

    /// A write to the open file failed: close it as cleanly as the disk allows, say so
    /// (once) and count it. A rotating log carries on (a new file opens when space
    /// allows); a single file (replay) returns the error, once.
    fn fail(&mut self, e: ::mcap::McapError) -> Result<(), RuntimeError> {
        let Some(f) = self.file.take() else {
            return Ok(());
        };
        let how = salvage::close_failed(f.w, f.good_len);
        // The messages of the cut chunk are gone.
        for _ in 0..f.since_flush {
            self.faults.lost();
        }
        let now = Instant::now();
        self.down = Some((now, now));
        match (self.rotating(), e) {
            (true, ::mcap::McapError::Io(io)) => {
                self.faults.write_failed(&f.path, &io.to_string(), how);
                Ok(())
            }
            (true, e) => {
                self.faults.write_failed(&f.path, &e.to_string(), how);
                Ok(())
            }
            // The I/O error itself says why ("No space left on device").
            (false, ::mcap::McapError::Io(io)) => Err(RuntimeError::io(f.path, io)),
            (false, e) => Err(RuntimeError::Mcap {
                path: f.path,
                source: e,
            }),
        }
    }

    /// With no file open after a failure, opens a new one once space allows (rotating
    /// logs only; at most once per [`REOPEN_INTERVAL`]), then writes the burst
    /// summaries held meanwhile.
    fn reopen_if_due(&mut self) {
        let Some((since, last_try)) = self.down else {
            return;
        };
        if self.file.is_some() || !self.rotating() || last_try.elapsed() < REOPEN_INTERVAL {
            return;
        }
        self.down = Some((since, Instant::now()));
        if let McapTarget::Rotating { dir, .. } = &self.opts.target {
            match space::free_bytes(dir) {
                Ok(free) if self.policy().may_reopen(free) => {}
                _ => return,
            }
        }
        if let Err(e) = self.open_next() {
            self.faults.open_failed(&e.to_string());
            return;
        }
        self.down = None;
        let path = self.files.last().cloned().unwrap_or_default();
        self.faults.reopened(&path, since.elapsed().as_secs_f64());
        // Dropped from `held` only once they are in a complete chunk.
        let held = std::mem::take(&mut self.held);
        for (ns, json) in &held {
            self.buf.clear();
            self.buf.extend_from_slice(json);
            let _ = self.write(|c| c.summary, *ns);
        }
        let _ = self.maybe_flush(true);
        if self.file.is_none() {
            self.held = held;
        }
    }

    /// Free bytes for an image of `bytes`: true when it may be written (the low-water
    /// policy); counts and says a skip.
    fn image_fits(&mut self, bytes: usize) -> bool {
        let policy = self.policy();
        let Some(f) = &self.file else {
            // No file open: the image is one more message lost.
            self.faults.lost();
            return false;
        };
        if policy.low_water_bytes == 0 {
            return true;
        }
        // Unknown free space counts as none: images are the first thing to go.
        let free = space::free_bytes_fd(&f.fd).unwrap_or(0);
        if policy.image_fits(free, f.unflushed, bytes as u64, self.faults.images_off()) {
            self.faults.image_written();
            true
        } else {
            self.faults.image_skipped(free, policy.low_water_bytes);
            false
        }
    }

    /// Closes the chunk (and flushes the file) when it is big or old enough; rotates.
    fn maybe_flush(&mut self, force: bool) -> Result<(), RuntimeError> {
        let Some(f) = &mut self.file else {
            return Ok(());
        };
        if force
            || f.unflushed >= self.opts.chunk_bytes
            || f.last_flush.elapsed() >= self.opts.flush_interval
        {
            if let Err(e) = f.w.flush() {
                return self.fail(e);
            }
            f.good_len = f.fd.metadata().map_or(f.good_len, |m| m.len());
            f.since_flush = 0;
            f.unflushed = 0;
            f.last_flush = Instant::now();
            if let McapTarget::Rotating {
                max_bytes, max_age, ..
            } = self.opts.target
            {
                if f.good_len >= max_bytes || f.opened.elapsed() >= max_age {
                    self.close()?;
                    if self.file.is_none() && self.down.is_none() {
                        if let Err(e) = self.open_next() {
                            self.faults.open_failed(&e.to_string());
                            let now = Instant::now();
                            self.down = Some((now, now));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn write(&mut self, channel: fn(&Channels) -> u16, ns: u64) -> Result<(), RuntimeError> {
        let Some(f) = &mut self.file else {
            self.faults.lost();
            return Ok(());
        };
        let header = MessageHeader {
            channel_id: channel(&f.ch),
            sequence: self.seq,
            log_time: ns,
            publish_time: ns,
        };
        self.seq = self.seq.wrapping_add(1);
        if let Err(e) = f.w.write_to_known_channel(&header, &self.buf) {
            return self.fail(e);
        }
        f.unflushed += self.buf.len() as u64;
        f.since_flush += 1;
        Ok(())
    }

    fn json<T: serde::Serialize>(&mut self, v: &T) -> Result<(), RuntimeError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, v).map_err(|e| RuntimeError::Mcap {
            path: self.files.last().cloned().unwrap_or_default(),
            source: ::mcap::McapError::Io(std::io::Error::other(e)),
        })
    }

    /// `img` as a `foxglove.RawImage` (32FC1, little-endian) into `self.buf`. The
    /// pixels go straight into `self.buf` as field 6 (`data`) after the other fields
    /// (protobuf fields may come in any order): no second grid-sized copy (5.4 MB at
    /// the rig's grid) is held while the message is built (docs/memory.md).
    fn raw_image(
        &mut self,
        img: &irfront_core::Image<f32>,
        ns: u64,
        frame_id: &str,
    ) -> Result<(), RuntimeError> {
        let (w, h) = img.size();
        let raw = foxglove::RawImage {
            timestamp: Some(foxglove::Timestamp::from_ns(ns)),
            frame_id: frame_id.into(),
            width: w as u32,
            height: h as u32,
            encoding: "32FC1".into(),
            step: (w * 4) as u32,
            data: Vec::new(),
        };
        self.buf.clear();
        raw.encode(&mut self.buf).map_err(|e| RuntimeError::Mcap {
            path: self.files.last().cloned().unwrap_or_default(),
            source: ::mcap::McapError::Io(std::io::Error::other(e)),
        })?;
        let len = w * h * 4;
        ::prost::encoding::encode_key(
            RAW_IMAGE_DATA_TAG,
            ::prost::encoding::WireType::LengthDelimited,
            &mut self.buf,
        );
        ::prost::encoding::encode_varint(len as u64, &mut self.buf);
        self.buf.reserve(len);
        for v in img.as_slice() {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
        Ok(())
    }

    fn stamp(&mut self, t_s: f64) -> u64 {
        if t_s.is_finite() && t_s >= 0.0 {
            self.clock_ns = self.clock_ns.max((t_s * 1e9) as u64);
        }
        self.clock_ns
    }
}

impl RecordSink for McapSink {
    fn frame(&mut self, rec: &FrameRecord) -> Result<(), RuntimeError> {
        self.reopen_if_due();
        let ns = self.stamp(rec.meta.t_s);
        let z = std::mem::take(&mut self.z_mm);
        let r = self.json(&schemas::FrontMsg::new(rec, &z));
        self.z_mm = z;
        r?;
        self.write(|c| c.front, ns)?;
        self.json(&schemas::PoseMsg::new(rec))?;
        self.write(|c| c.pose, ns)?;
        self.maybe_flush(false)
    }

    fn burst(&mut self, rec: &BurstRecord) -> Result<(), RuntimeError> {
        self.reopen_if_due();
        let ns = self.stamp(rec.summary.t_end_s);
        self.json(&schemas::SummaryMsg::new(rec))?;
        self.write(|c| c.summary, ns)?;
        // The burst front and PDF are compact records too: with the summary, before any
        // image can fill the disk.
        let z = std::mem::take(&mut self.z_mm);
        let r = self.json(&burst_extra::BurstFrontMsg::new(rec, &z));
        self.z_mm = z;
        r?;
        self.write(|c| c.burst_front, ns)?;
        self.json(&burst_extra::BurstPdfMsg::new(rec))?;
        self.write(|c| c.burst_pdf, ns)?;
        // The summary goes to disk in a chunk of its own before any image can fill it.
        self.maybe_flush(true)?;
        if self.file.is_none() && self.held.len() < MAX_HELD_SUMMARIES {
            // Not on disk: kept for the next file, so every burst summary is logged.
            self.json(&schemas::SummaryMsg::new(rec))?;
            self.held.push_back((ns, self.buf.clone()));
        }
        if self.image_fits(rec.average.as_slice().len() * 4) {
            self.raw_image(&rec.average, ns, "model_grid")?;
            self.write(|c| c.average, ns)?;
        }
        if let Some((img, _)) = &rec.superres {
            if self.image_fits(img.as_slice().len() * 4) {
                self.raw_image(img, ns, "model_grid_superres")?;
                self.write(|c| c.superres, ns)?;
            }
        }
        let mut png = std::mem::take(&mut self.png);
        let enc = png::encode_png16(&rec.human, &mut png);
        let img = foxglove::CompressedImage {
            timestamp: Some(foxglove::Timestamp::from_ns(ns)),
            frame_id: "model_grid".into(),
            data: png,
            format: "png".into(),
        };
        let r = enc.map_err(|e| e.to_string()).and_then(|()| {
            self.buf.clear();
            img.encode(&mut self.buf).map_err(|e| e.to_string())
        });
        self.png = img.data;
        r.map_err(|e| RuntimeError::Mcap {
            path: self.files.last().cloned().unwrap_or_default(),
            source: ::mcap::McapError::Io(std::io::Error::other(e)),
        })?;
        if self.image_fits(self.buf.len()) {
            self.write(|c| c.human, ns)?;
        }
        self.maybe_flush(true)
    }

    fn tick(&mut self, diag: &Diagnostics) -> Result<(), RuntimeError> {
        self.reopen_if_due();
        let ns = self.clock_ns;
        self.json(diag)?;
        self.write(|c| c.diagnostics, ns)?;
        self.maybe_flush(false)
    }

    fn log(&mut self, level: LogLevel, text: &str) -> Result<(), RuntimeError> {
        let ns = self.clock_ns;
        let m = foxglove::Log {
            timestamp: Some(foxglove::Timestamp::from_ns(ns)),
            level: match level {
                LogLevel::Info => 2,
                LogLevel::Warning => 3,
                LogLevel::Error => 4,
            },
            message: text.into(),
            name: "irfront".into(),
            file: String::new(),
            line: 0,
        };
        self.buf.clear();
        m.encode(&mut self.buf).map_err(|e| RuntimeError::Mcap {
            path: self.files.last().cloned().unwrap_or_default(),
            source: ::mcap::McapError::Io(std::io::Error::other(e)),
        })?;
        self.write(|c| c.log, ns)
    }

    fn finish(&mut self) -> Result<(), RuntimeError> {
        let _ = self.grid;
        self.close()
    }

    fn attach_stats(&mut self, stats: std::sync::Arc<crate::diagnostics::Stats>) {
        self.faults.attach(stats);
    }

    fn take_event(&mut self) -> Option<(LogLevel, String)> {
        self.faults.take_event()
    }
}
