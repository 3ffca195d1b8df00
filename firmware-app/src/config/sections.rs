//! `[calibration]`, `[mcap]`, `[bursts]`, `[freestream]` and `[runtime]`: each read as
//! its TOML form (private, with the documented defaults) and converted once into the
//! typed value the run uses; a bad value is an error naming its key.

use std::path::PathBuf;
use std::time::Duration;

use serde::Deserialize;

use super::KeyError;
use super::source::positive;
use crate::burst::BurstMode;

/// `[calibration]`: where the radiometric calibration comes from.
#[derive(Debug, Clone, PartialEq, Eq, Default, Deserialize)]
#[serde(try_from = "CalibrationToml")]
pub enum Calibration {
    /// No key given: the source's own plates (sim, replay).
    #[default]
    Source,
    /// `plates_dir`: a plates directory (`plates.csv` + frames, like a bundle's
    /// `calibration/`).
    PlatesDir(PathBuf),
    /// `bundle`: a bundle whose plates to fit.
    Bundle(PathBuf),
    /// `identity = true`: unit gain, no bad pixels (bench tests of the plumbing only).
    Identity,
}

#[derive(Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct CalibrationToml {
    plates_dir: Option<PathBuf>,
    bundle: Option<PathBuf>,
    identity: bool,
}

impl TryFrom<CalibrationToml> for Calibration {
    type Error = KeyError;
    fn try_from(c: CalibrationToml) -> Result<Self, KeyError> {
        match (c.plates_dir, c.bundle, c.identity) {
            (None, None, false) => Ok(Self::Source),
            (Some(d), None, false) => Ok(Self::PlatesDir(d)),
            (None, Some(b), false) => Ok(Self::Bundle(b)),
            (None, None, true) => Ok(Self::Identity),
            _ => Err(KeyError::new(
                "calibration",
                "give at most one of plates_dir, bundle, identity",
            )),
        }
    }
}

/// `[mcap]`, converted to bytes and durations.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "McapToml")]
pub struct McapConfig {
    /// `dir`: output directory (created if missing).
    pub dir: PathBuf,
    /// `rotate_mb`: start a new file after this many bytes. Default 512 MiB.
    pub rotate_bytes: u64,
    /// `rotate_s`: start a new file after this long. Default 900 s.
    pub rotate_age: Duration,
    /// `chunk_kb`: close a chunk after this many bytes of messages. Default 1024 KiB.
    pub chunk_bytes: u64,
    /// `flush_s`: close a chunk at least this often. Default 1 s.
    pub flush_interval: Duration,
    /// `low_water_mb`: burst images are written only while this many bytes stay free
    /// on the log's file system after them; below it only the compact records (fronts,
    /// poses, summaries, diagnostics, log lines) are written. 0 disables the check.
    /// Default 64 MiB.
    pub low_water_bytes: u64,
}

#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct McapToml {
    dir: Option<PathBuf>,
    rotate_mb: f64,
    rotate_s: f64,
    chunk_kb: f64,
    flush_s: f64,
    low_water_mb: f64,
}

impl Default for McapToml {
    fn default() -> Self {
        Self {
            dir: None,
            rotate_mb: 512.0,
            rotate_s: 900.0,
            chunk_kb: 1024.0,
            flush_s: 1.0,
            low_water_mb: 64.0,
        }
    }
}

impl TryFrom<McapToml> for McapConfig {
    type Error = KeyError;
    fn try_from(m: McapToml) -> Result<Self, KeyError> {
        Ok(Self {
            dir: m.dir.ok_or_else(|| KeyError::new("mcap.dir", "required"))?,
            rotate_bytes: (positive("mcap.rotate_mb", m.rotate_mb)? * 1048576.0) as u64,
            rotate_age: Duration::from_secs_f64(positive("mcap.rotate_s", m.rotate_s)?),
            chunk_bytes: (positive("mcap.chunk_kb", m.chunk_kb)? * 1024.0) as u64,
            flush_interval: Duration::from_secs_f64(positive("mcap.flush_s", m.flush_s)?),
            low_water_bytes: if m.low_water_mb == 0.0 {
                0
            } else {
                (positive("mcap.low_water_mb", m.low_water_mb)? * 1048576.0) as u64
            },
        })
    }
}

/// `[bursts]`: how frames are delimited into bursts (`mode`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(try_from = "BurstsToml")]
pub enum Bursts {
    /// `mode = "source"`: by the burst numbers the source reports. The default.
    #[default]
    Source,
    /// `mode = "frames"`: every `frames_per_burst` consecutive frames.
    Frames {
        /// Frames per burst, > 0.
        frames_per_burst: u64,
    },
    /// `mode = "gap"`: a pause longer than `gap_s` seconds starts a new burst.
    Gap {
        /// The pause, s, > 0.
        gap_s: f64,
    },
    /// `mode = "command"`: `MAV_CMD_IMAGE_START_CAPTURE` starts each burst (needs
    /// `[telemetry]`).
    Command,
}

#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct BurstsToml {
    mode: String,
    frames_per_burst: Option<u64>,
    gap_s: Option<f64>,
}

impl Default for BurstsToml {
    fn default() -> Self {
        Self {
            mode: "source".into(),
            frames_per_burst: None,
            gap_s: None,
        }
    }
}

impl TryFrom<BurstsToml> for Bursts {
    type Error = KeyError;
    fn try_from(b: BurstsToml) -> Result<Self, KeyError> {
        match b.mode.as_str() {
            "source" => Ok(Self::Source),
            "frames" => match b.frames_per_burst {
                Some(n) if n > 0 => Ok(Self::Frames {
                    frames_per_burst: n,
                }),
                other => Err(KeyError::new(
                    "bursts.frames_per_burst",
                    format!("mode \"frames\" needs a positive count, got {other:?}"),
                )),
            },
            "gap" => Ok(Self::Gap {
                gap_s: positive("bursts.gap_s", b.gap_s.unwrap_or(f64::NAN))?,
            }),
            "command" => Ok(Self::Command),
            m => Err(KeyError::new(
                "bursts.mode",
                format!("must be source, frames, gap or command, got {m:?}"),
            )),
        }
    }
}

impl From<Bursts> for BurstMode {
    fn from(b: Bursts) -> Self {
        match b {
            Bursts::Source => BurstMode::Source,
            Bursts::Frames { frames_per_burst } => BurstMode::FramesPerBurst(frames_per_burst),
            Bursts::Gap { gap_s } => BurstMode::Gap(gap_s),
            Bursts::Command => BurstMode::Command,
        }
    }
}

/// `[freestream]`: where each frame's freestream temperature comes from (`kind`).
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(try_from = "FreestreamToml")]
pub enum Freestream {
    /// `kind = "source"`: the source's own value (sim, replay). The default.
    #[default]
    Source,
    /// `kind = "fixed"`: one value for the whole run.
    Fixed {
        /// °C, finite.
        value_c: f64,
    },
    /// `kind = "mavlink"`: the autopilot's `NAMED_VALUE_FLOAT` (needs `[telemetry]`).
    Mavlink {
        /// The value's name, 1..=10 characters.
        name: String,
    },
}

#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct FreestreamToml {
    kind: String,
    value_c: Option<f64>,
    name: Option<String>,
}

impl Default for FreestreamToml {
    fn default() -> Self {
        Self {
            kind: "source".into(),
            value_c: None,
            name: None,
        }
    }
}

impl TryFrom<FreestreamToml> for Freestream {
    type Error = KeyError;
    fn try_from(f: FreestreamToml) -> Result<Self, KeyError> {
        match f.kind.as_str() {
            "source" => Ok(Self::Source),
            "fixed" => match f.value_c {
                Some(value_c) if value_c.is_finite() => Ok(Self::Fixed { value_c }),
                _ => Err(KeyError::new(
                    "freestream.value_c",
                    "kind \"fixed\" needs a finite value",
                )),
            },
            "mavlink" => match f.name {
                Some(name) if !name.is_empty() && name.len() <= 10 => Ok(Self::Mavlink { name }),
                _ => Err(KeyError::new(
                    "freestream.name",
                    "kind \"mavlink\" needs a name of 1..=10 characters",
                )),
            },
            k => Err(KeyError::new(
                "freestream.kind",
                format!("must be source, fixed or mavlink, got {k:?}"),
            )),
        }
    }
}

/// `[runtime]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(try_from = "RuntimeToml")]
pub struct RingConfig {
    /// `ring_slots`: frame slots in the ring, 2..=256. Default 6.
    pub ring_slots: usize,
}

impl Default for RingConfig {
    fn default() -> Self {
        Self { ring_slots: 6 }
    }
}

#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct RuntimeToml {
    ring_slots: usize,
}

impl Default for RuntimeToml {
    fn default() -> Self {
        Self {
            ring_slots: RingConfig::default().ring_slots,
        }
    }
}

impl TryFrom<RuntimeToml> for RingConfig {
    type Error = KeyError;
    fn try_from(r: RuntimeToml) -> Result<Self, KeyError> {
        if !(2..=256).contains(&r.ring_slots) {
            return Err(KeyError::new("runtime.ring_slots", "must be 2..=256"));
        }
        Ok(Self {
            ring_slots: r.ring_slots,
        })
    }
}
