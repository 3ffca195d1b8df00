//! The flight configuration of `irfront run` (TOML, `deploy/flight.toml` is the
//! documented example). Unknown keys are errors; [`FlightConfig::load`] validates every
//! value once and names the key and the reason.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;

use crate::RuntimeError;
use crate::burst::BurstMode;
use crate::source::pace::Pace;
use crate::telemetry::LinkSpec;

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightConfig {
    /// `[source]`: where frames come from.
    pub source: SourceConfig,
    /// The rig file; optional for `sim` and `replay` (they carry their own).
    #[serde(default)]
    pub rig: Option<PathBuf>,
    /// `[calibration]`; default: the source's own plates (sim, replay).
    #[serde(default)]
    pub calibration: CalibrationConfig,
    /// `[mcap]`.
    pub mcap: McapConfig,
    /// `[telemetry]`; without it nothing is downlinked.
    #[serde(default)]
    pub telemetry: Option<TelemetryToml>,
    /// `[bursts]`.
    #[serde(default)]
    pub bursts: BurstsConfig,
    /// `[freestream]`.
    #[serde(default)]
    pub freestream: FreestreamConfig,
    /// `[runtime]`.
    #[serde(default)]
    pub runtime: RingConfig,
}

/// `[source]`, selected by `kind`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SourceConfig {
    /// The simulator.
    Sim {
        /// Scenario name. Default `flight`.
        #[serde(default = "default_scenario")]
        scenario: String,
        /// Bursts to fly. Default 3.
        #[serde(default = "default_bursts")]
        bursts: usize,
        /// Frames per burst. Default 10.
        #[serde(default = "default_fpb")]
        frames_per_burst: usize,
        /// Square sensor size override, px.
        #[serde(default)]
        sensor_px: Option<usize>,
        /// RNG seed. Default 1.
        #[serde(default = "default_seed")]
        seed: u64,
        /// `recorded` (live-like) or `fast`. Default `recorded`.
        #[serde(default = "default_recorded")]
        pace: Pace,
    },
    /// A flight-data bundle.
    Replay {
        /// The bundle directory.
        bundle: PathBuf,
        /// `recorded` or `fast`. Default `recorded`.
        #[serde(default = "default_recorded")]
        pace: Pace,
    },
    /// The synthetic test pattern (bench tests).
    Pattern {
        /// Width, px.
        width: usize,
        /// Height, px.
        height: usize,
        /// Frame rate, Hz. Default 30.
        #[serde(default = "default_fps")]
        fps: f64,
        /// Frames to deliver; default endless.
        #[serde(default)]
        frames: Option<u64>,
        /// Frames per burst number. Default 10.
        #[serde(default = "default_fpb_u64")]
        frames_per_burst: u64,
    },
    /// A GigE Vision / USB3 Vision camera (build with feature `aravis`).
    Aravis {
        /// Aravis device id (e.g. `Fake_1`, or vendor-model-serial); default first.
        #[serde(default)]
        device_id: Option<String>,
        /// `mono16` or `mono14` (14 bits in 16). Default `mono16`.
        #[serde(default = "default_mono16")]
        pixel_format: String,
        /// `free`, `software` or `hardware`. Default `free`.
        #[serde(default = "default_free")]
        trigger: String,
        /// Frame rate, Hz. Default 30.
        #[serde(default = "default_fps")]
        fps: f64,
        /// Stream buffers. Default 8.
        #[serde(default = "default_buffers")]
        buffers: usize,
    },
    /// A UVC Y16 camera (build with feature `v4l`).
    V4l {
        /// Device path. Default `/dev/video0`.
        #[serde(default = "default_video")]
        device: PathBuf,
        /// Right shift of each sample (2 for 14 bits in the top of 16). Default 0.
        #[serde(default)]
        shift: u32,
    },
}

/// `[calibration]`: at most one of the keys.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CalibrationConfig {
    /// A plates directory (`plates.csv` + frames, like a bundle's `calibration/`).
    #[serde(default)]
    pub plates_dir: Option<PathBuf>,
    /// A bundle whose plates to fit.
    #[serde(default)]
    pub bundle: Option<PathBuf>,
    /// Unit gain, no bad pixels: bench tests of the plumbing only.
    #[serde(default)]
    pub identity: bool,
}

/// `[mcap]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct McapConfig {
    /// Output directory (created if missing).
    pub dir: PathBuf,
    /// Start a new file after this many MiB. Default 512.
    #[serde(default = "default_rotate_mb")]
    pub rotate_mb: f64,
    /// Start a new file after this many seconds. Default 900.
    #[serde(default = "default_rotate_s")]
    pub rotate_s: f64,
    /// Close a chunk after this many KiB of messages. Default 1024.
    #[serde(default = "default_chunk_kb")]
    pub chunk_kb: f64,
    /// Close a chunk at least this often, s. Default 1.
    #[serde(default = "default_flush_s")]
    pub flush_s: f64,
    /// Low-water mark, MiB: burst images are written only while this much stays free
    /// on the log's file system after them; below it only the compact records (fronts,
    /// poses, summaries, diagnostics, log lines) are written. 0 disables the check.
    /// Default 64.
    #[serde(default = "default_low_water_mb")]
    pub low_water_mb: f64,
}

/// `[telemetry]`: `serial` or `udp_remote`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TelemetryToml {
    /// Serial device.
    #[serde(default)]
    pub serial: Option<PathBuf>,
    /// Baud. Default 57600.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// UDP ground address (bench).
    #[serde(default)]
    pub udp_remote: Option<String>,
    /// UDP local address. Default `0.0.0.0:14555`.
    #[serde(default = "default_udp_bind")]
    pub udp_bind: String,
    /// System id. Default 1.
    #[serde(default = "default_sys")]
    pub system_id: u8,
    /// Component id. Default 100 (`MAV_COMP_ID_CAMERA`).
    #[serde(default = "default_comp")]
    pub component_id: u8,
    /// MAVLink 2 signing key, 64 hex digits.
    #[serde(default)]
    pub signing_key: Option<String>,
    /// Signing link id. Default 0.
    #[serde(default)]
    pub link_id: u8,
    /// Echo downlinked numbers on stdout. Default false.
    #[serde(default)]
    pub echo: bool,
    /// `[telemetry.warnings]`: when a burst earns the crew a `STATUSTEXT` WARNING.
    #[serde(default)]
    pub warnings: WarningsToml,
}

/// `[telemetry.warnings]`: thresholds of the per-burst quality warnings (FORMAT.md §4).
/// A burst whose figure is NaN (not measured) never warns.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarningsToml {
    /// Warn "CNR too low, raise heating" below this contrast-to-noise ratio (front
    /// contrast over one pixel's temporal noise). Default 3.0.
    #[serde(default = "default_min_cnr")]
    pub min_cnr: f64,
    /// Warn "wedges cut N% of span, clean wing" above this fraction of the span cut
    /// off by turbulent wedges, 0..1. Default 0.25.
    #[serde(default = "default_max_span_lost")]
    pub max_span_lost: f64,
}

impl Default for WarningsToml {
    fn default() -> Self {
        Self {
            min_cnr: default_min_cnr(),
            max_span_lost: default_max_span_lost(),
        }
    }
}

impl From<WarningsToml> for crate::telemetry::QualityWarnings {
    fn from(w: WarningsToml) -> Self {
        Self {
            min_cnr: w.min_cnr,
            max_span_lost: w.max_span_lost,
        }
    }
}

fn default_min_cnr() -> f64 {
    crate::telemetry::burst_group::DEFAULT_MIN_CNR
}

fn default_max_span_lost() -> f64 {
    crate::telemetry::burst_group::DEFAULT_MAX_SPAN_LOST
}

/// `[bursts]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurstsConfig {
    /// `source`, `frames`, `gap` or `command`. Default `source`.
    #[serde(default = "default_mode")]
    pub mode: String,
    /// For `frames`.
    #[serde(default)]
    pub frames_per_burst: Option<u64>,
    /// For `gap`, s.
    #[serde(default)]
    pub gap_s: Option<f64>,
}

impl Default for BurstsConfig {
    fn default() -> Self {
        Self {
            mode: default_mode(),
            frames_per_burst: None,
            gap_s: None,
        }
    }
}

/// `[freestream]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreestreamConfig {
    /// `source`, `fixed` or `mavlink`. Default `source`.
    #[serde(default = "default_mode")]
    pub kind: String,
    /// For `fixed`, °C.
    #[serde(default)]
    pub value_c: Option<f64>,
    /// For `mavlink`: the `NAMED_VALUE_FLOAT` name (≤ 10 chars).
    #[serde(default)]
    pub name: Option<String>,
}

impl Default for FreestreamConfig {
    fn default() -> Self {
        Self {
            kind: default_mode(),
            value_c: None,
            name: None,
        }
    }
}

/// `[runtime]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RingConfig {
    /// Frame slots in the ring. Default 6.
    #[serde(default = "default_slots")]
    pub ring_slots: usize,
}

impl Default for RingConfig {
    fn default() -> Self {
        Self {
            ring_slots: default_slots(),
        }
    }
}

fn default_scenario() -> String {
    "flight".into()
}
fn default_bursts() -> usize {
    3
}
fn default_fpb() -> usize {
    10
}
fn default_fpb_u64() -> u64 {
    10
}
fn default_seed() -> u64 {
    1
}
fn default_recorded() -> Pace {
    Pace::Recorded
}
fn default_fps() -> f64 {
    30.0
}
fn default_mono16() -> String {
    "mono16".into()
}
fn default_free() -> String {
    "free".into()
}
fn default_buffers() -> usize {
    8
}
fn default_video() -> PathBuf {
    "/dev/video0".into()
}
fn default_rotate_mb() -> f64 {
    512.0
}
fn default_rotate_s() -> f64 {
    900.0
}
fn default_chunk_kb() -> f64 {
    1024.0
}
fn default_flush_s() -> f64 {
    1.0
}
fn default_low_water_mb() -> f64 {
    64.0
}
fn default_baud() -> u32 {
    57600
}
fn default_udp_bind() -> String {
    "0.0.0.0:14555".into()
}
fn default_sys() -> u8 {
    1
}
fn default_comp() -> u8 {
    100
}
fn default_mode() -> String {
    "source".into()
}
fn default_slots() -> usize {
    6
}

/// The validated settings derived from a [`FlightConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct Validated {
    /// Burst delimiting.
    pub bursts: BurstMode,
    /// Telemetry link, if configured.
    pub link: Option<LinkSpec>,
    /// Signing key.
    pub signing_key: Option<[u8; 32]>,
    /// MCAP rotation size, bytes.
    pub rotate_bytes: u64,
    /// MCAP rotation age.
    pub rotate_age: Duration,
    /// Chunk size, bytes.
    pub chunk_bytes: u64,
    /// Chunk flush interval.
    pub flush_interval: Duration,
    /// Low-water mark of the log's file system, bytes (0 = no check).
    pub low_water_bytes: u64,
}

impl FlightConfig {
    /// Reads, parses and validates a flight configuration.
    pub fn load(path: &Path) -> Result<(Self, Validated), RuntimeError> {
        let text = std::fs::read_to_string(path).map_err(|e| RuntimeError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses and validates configuration text (`path` only names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<(Self, Validated), RuntimeError> {
        let cfg: Self = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let key = e
                .span()
                .map(|s| {
                    let line = text[..s.start].matches('\n').count() + 1;
                    let snippet = text[s.clone()].lines().next().unwrap_or("").trim();
                    format!("line {line} `{snippet}`")
                })
                .unwrap_or_else(|| "toml".into());
            RuntimeError::Config {
                path: path.into(),
                key,
                reason: msg,
            }
        })?;
        let v = cfg.validate(path)?;
        Ok((cfg, v))
    }

    fn validate(&self, path: &Path) -> Result<Validated, RuntimeError> {
        let bad = |key: &str, reason: String| RuntimeError::Config {
            path: path.into(),
            key: key.into(),
            reason,
        };
        let pos = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(bad(key, format!("must be a positive number, got {v}")))
            }
        };
        match &self.source {
            SourceConfig::Pattern {
                width, height, fps, ..
            } => {
                if *width < 8 || *height < 8 {
                    return Err(bad("source.width/height", "must be at least 8".into()));
                }
                pos("source.fps", *fps)?;
            }
            SourceConfig::Aravis {
                pixel_format,
                trigger,
                fps,
                buffers,
                ..
            } => {
                if !["mono16", "mono14"].contains(&pixel_format.as_str()) {
                    return Err(bad(
                        "source.pixel_format",
                        format!("must be \"mono16\" or \"mono14\", got {pixel_format:?}"),
                    ));
                }
                if !["free", "software", "hardware"].contains(&trigger.as_str()) {
                    return Err(bad(
                        "source.trigger",
                        format!("must be \"free\", \"software\" or \"hardware\", got {trigger:?}"),
                    ));
                }
                pos("source.fps", *fps)?;
                if *buffers < 2 {
                    return Err(bad("source.buffers", "must be at least 2".into()));
                }
            }
            SourceConfig::V4l { shift, .. } if *shift > 8 => {
                return Err(bad("source.shift", format!("must be 0..=8, got {shift}")));
            }
            SourceConfig::Sim {
                bursts,
                frames_per_burst,
                ..
            } if *bursts == 0 || *frames_per_burst == 0 => {
                return Err(bad(
                    "source.bursts/frames_per_burst",
                    "must be positive".into(),
                ));
            }
            _ => {}
        }
        let live_without_rig = matches!(
            self.source,
            SourceConfig::Aravis { .. } | SourceConfig::V4l { .. } | SourceConfig::Pattern { .. }
        );
        if live_without_rig && self.rig.is_none() {
            return Err(bad("rig", "a camera source needs a rig file".into()));
        }
        let c = &self.calibration;
        let n = c.plates_dir.is_some() as u8 + c.bundle.is_some() as u8 + c.identity as u8;
        if n > 1 {
            return Err(bad(
                "calibration",
                "give at most one of plates_dir, bundle, identity".into(),
            ));
        }
        if n == 0 && live_without_rig {
            return Err(bad(
                "calibration",
                "a camera source needs plates_dir or bundle".into(),
            ));
        }
        let bursts = match self.bursts.mode.as_str() {
            "source" => BurstMode::Source,
            "frames" => BurstMode::FramesPerBurst(match self.bursts.frames_per_burst {
                Some(n) if n > 0 => n,
                other => {
                    return Err(bad(
                        "bursts.frames_per_burst",
                        format!("mode \"frames\" needs a positive count, got {other:?}"),
                    ));
                }
            }),
            "gap" => BurstMode::Gap(pos("bursts.gap_s", self.bursts.gap_s.unwrap_or(f64::NAN))?),
            "command" => BurstMode::Command,
            m => {
                return Err(bad(
                    "bursts.mode",
                    format!("must be source, frames, gap or command, got {m:?}"),
                ));
            }
        };
        match self.freestream.kind.as_str() {
            // A camera knows no freestream temperature: without one every frame would be
            // rejected by the radiometry stage, so say it at start instead.
            "source"
                if matches!(
                    self.source,
                    SourceConfig::Aravis { .. } | SourceConfig::V4l { .. }
                ) =>
            {
                return Err(bad(
                    "freestream.kind",
                    "a camera source carries no freestream temperature: use \"fixed\" (with value_c) or \"mavlink\"".into(),
                ));
            }
            "source" => {}
            "fixed" if self.freestream.value_c.is_some_and(f64::is_finite) => {}
            "fixed" => {
                return Err(bad(
                    "freestream.value_c",
                    "kind \"fixed\" needs a finite value".into(),
                ));
            }
            "mavlink" => match &self.freestream.name {
                Some(n) if !n.is_empty() && n.len() <= 10 => {
                    if self.telemetry.is_none() {
                        return Err(bad(
                            "freestream.kind",
                            "\"mavlink\" needs [telemetry]".into(),
                        ));
                    }
                }
                _ => {
                    return Err(bad(
                        "freestream.name",
                        "kind \"mavlink\" needs a name of 1..=10 characters".into(),
                    ));
                }
            },
            k => {
                return Err(bad(
                    "freestream.kind",
                    format!("must be source, fixed or mavlink, got {k:?}"),
                ));
            }
        }
        if bursts == BurstMode::Command && self.telemetry.is_none() {
            return Err(bad("bursts.mode", "\"command\" needs [telemetry]".into()));
        }
        let (link, signing_key) = match &self.telemetry {
            None => (None, None),
            Some(t) => {
                let link = match (&t.serial, &t.udp_remote) {
                    (Some(p), None) => {
                        if t.baud == 0 {
                            return Err(bad("telemetry.baud", "must be positive".into()));
                        }
                        LinkSpec::Serial {
                            path: p.clone(),
                            baud: t.baud,
                        }
                    }
                    (None, Some(r)) => {
                        let remote: SocketAddr = r.parse().map_err(|e| {
                            bad(
                                "telemetry.udp_remote",
                                format!("{r:?} is not host:port: {e}"),
                            )
                        })?;
                        let bind: SocketAddr = t.udp_bind.parse().map_err(|e| {
                            bad(
                                "telemetry.udp_bind",
                                format!("{:?} is not host:port: {e}", t.udp_bind),
                            )
                        })?;
                        LinkSpec::Udp { bind, remote }
                    }
                    _ => {
                        return Err(bad(
                            "telemetry",
                            "give exactly one of serial, udp_remote".into(),
                        ));
                    }
                };
                if t.system_id == 0 {
                    return Err(bad("telemetry.system_id", "must be 1..=255".into()));
                }
                if !(t.warnings.min_cnr.is_finite() && t.warnings.min_cnr >= 0.0) {
                    return Err(bad(
                        "telemetry.warnings.min_cnr",
                        "must be a number ≥ 0".into(),
                    ));
                }
                if !(0.0..=1.0).contains(&t.warnings.max_span_lost) {
                    return Err(bad(
                        "telemetry.warnings.max_span_lost",
                        "must be a fraction 0..=1".into(),
                    ));
                }
                let key = match &t.signing_key {
                    None => None,
                    Some(h) => Some(parse_key(h).map_err(|r| bad("telemetry.signing_key", r))?),
                };
                (Some(link), key)
            }
        };
        let m = &self.mcap;
        if self.runtime.ring_slots < 2 || self.runtime.ring_slots > 256 {
            return Err(bad("runtime.ring_slots", "must be 2..=256".into()));
        }
        Ok(Validated {
            bursts,
            link,
            signing_key,
            rotate_bytes: (pos("mcap.rotate_mb", m.rotate_mb)? * 1048576.0) as u64,
            rotate_age: Duration::from_secs_f64(pos("mcap.rotate_s", m.rotate_s)?),
            chunk_bytes: (pos("mcap.chunk_kb", m.chunk_kb)? * 1024.0) as u64,
            flush_interval: Duration::from_secs_f64(pos("mcap.flush_s", m.flush_s)?),
            low_water_bytes: if m.low_water_mb == 0.0 {
                0
            } else {
                (pos("mcap.low_water_mb", m.low_water_mb)? * 1048576.0) as u64
            },
        })
    }
}

/// Parses a 32-byte key from 64 hex digits.
pub fn parse_key(h: &str) -> Result<[u8; 32], String> {
    let h = h.trim();
    if h.len() != 64 || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(format!("must be 64 hex digits, got {} characters", h.len()));
    }
    let mut k = [0u8; 32];
    for (i, b) in k.iter_mut().enumerate() {
        *b = u8::from_str_radix(&h[2 * i..2 * i + 2], 16).map_err(|e| e.to_string())?;
    }
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = include_str!("../deploy/flight.toml");

    fn parse(t: &str) -> Result<(FlightConfig, Validated), RuntimeError> {
        FlightConfig::parse(t, Path::new("flight.toml"))
    }

    #[test]
    fn deploy_example_is_valid() {
        let (c, v) = parse(EXAMPLE).unwrap();
        assert!(matches!(c.source, SourceConfig::Aravis { .. }));
        assert!(v.link.is_some());
    }

    #[test]
    fn unknown_key_is_named() {
        let t = "[source]\nkind = \"sim\"\n[mcap]\ndir = \"/tmp\"\nrotat_mb = 3\n";
        let e = parse(t).unwrap_err().to_string();
        assert!(e.contains("rotat_mb"), "{e}");
        assert!(e.contains("line 5"), "{e}");
        let t = "[source]\nkind = \"sim\"\nscenaro = \"x\"\n[mcap]\ndir = \"/tmp\"\n";
        let e = parse(t).unwrap_err().to_string();
        assert!(e.contains("scenaro"), "{e}");
    }

    #[test]
    fn bad_values_are_named() {
        let base = "[source]\nkind = \"sim\"\n[mcap]\ndir = \"/tmp\"\n";
        let e = parse(&format!("{base}[bursts]\nmode = \"frames\"\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bursts.frames_per_burst"), "{e}");
        let e = parse(&format!(
            "{base}[telemetry]\nserial = \"/dev/x\"\nsigning_key = \"abc\"\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("telemetry.signing_key"), "{e}");
        let e = parse(&format!("{base}[bursts]\nmode = \"command\"\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs [telemetry]"), "{e}");
        let (_, v) = parse(&format!("{base}[bursts]\nmode = \"gap\"\ngap_s = 2\n")).unwrap();
        assert_eq!(v.bursts, BurstMode::Gap(2.0));
    }

    #[test]
    fn camera_source_needs_a_freestream() {
        let t = "rig = \"/r.toml\"\n[source]\nkind = \"aravis\"\n[calibration]\nidentity = true\n[mcap]\ndir = \"/tmp\"\n";
        let e = parse(t).unwrap_err().to_string();
        assert!(e.contains("freestream.kind"), "{e}");
        assert!(
            parse(&format!(
                "{t}[freestream]\nkind = \"fixed\"\nvalue_c = 5.0\n"
            ))
            .is_ok()
        );
    }

    #[test]
    fn warning_thresholds_default_and_parse() {
        let (c, _) = parse(EXAMPLE).unwrap();
        let w = c.telemetry.unwrap().warnings;
        assert_eq!((w.min_cnr, w.max_span_lost), (4.0, 0.2), "deploy example");
        let base =
            "[source]\nkind = \"sim\"\n[mcap]\ndir = \"/tmp\"\n[telemetry]\nserial = \"/dev/x\"\n";
        let (c, _) = parse(base).unwrap();
        assert_eq!(
            crate::telemetry::QualityWarnings::from(c.telemetry.unwrap().warnings),
            crate::telemetry::QualityWarnings::default()
        );
        let e = parse(&format!(
            "{base}[telemetry.warnings]\nmax_span_lost = 1.5\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("telemetry.warnings.max_span_lost"), "{e}");
        let e = parse(&format!("{base}[telemetry.warnings]\nmin_cn = 2\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("min_cn"), "{e}");
    }

    #[test]
    fn low_water_mark() {
        let base = "[source]\nkind = \"sim\"\n[mcap]\ndir = \"/tmp\"\n";
        assert_eq!(parse(base).unwrap().1.low_water_bytes, 64 << 20);
        let (_, v) = parse(&format!("{base}low_water_mb = 1.5\n")).unwrap();
        assert_eq!(v.low_water_bytes, 3 << 19);
        let (_, v) = parse(&format!("{base}low_water_mb = 0\n")).unwrap();
        assert_eq!(v.low_water_bytes, 0);
        let e = parse(&format!("{base}low_water_mb = -1\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("mcap.low_water_mb"), "{e}");
    }

    #[test]
    fn keys() {
        assert_eq!(parse_key(&"0f".repeat(32)).unwrap()[31], 15);
        assert!(parse_key("zz").is_err());
    }
}
