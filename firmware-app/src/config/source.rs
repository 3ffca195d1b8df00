//! `[source]`: where frames come from, selected by `kind`, each kind with its own
//! settings and defaults.

use std::path::PathBuf;

use serde::Deserialize;

use super::KeyError;
use crate::source::pace::Pace;

/// `[source]`, selected by `kind`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum SourceConfig {
    /// The simulator.
    Sim(SimConfig),
    /// A flight-data bundle.
    Replay(ReplayConfig),
    /// The synthetic test pattern (bench tests).
    Pattern(PatternConfig),
    /// A GigE Vision / USB3 Vision camera (build with feature `aravis`).
    Aravis(AravisConfig),
    /// A UVC Y16 camera (build with feature `v4l`).
    V4l(V4lConfig),
}

/// `kind = "sim"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Scenario name. Default `flight`.
    pub scenario: String,
    /// Bursts to fly. Default 3.
    pub bursts: usize,
    /// Frames per burst. Default 10.
    pub frames_per_burst: usize,
    /// Square sensor size override, px.
    pub sensor_px: Option<usize>,
    /// RNG seed. Default 1.
    pub seed: u64,
    /// `recorded` (live-like) or `fast`. Default `recorded`.
    pub pace: Pace,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            scenario: "flight".into(),
            bursts: 3,
            frames_per_burst: 10,
            sensor_px: None,
            seed: 1,
            pace: Pace::Recorded,
        }
    }
}

/// `kind = "replay"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayConfig {
    /// The bundle directory (required).
    pub bundle: PathBuf,
    /// `recorded` or `fast`. Default `recorded`.
    pub pace: Pace,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            bundle: PathBuf::new(),
            pace: Pace::Recorded,
        }
    }
}

/// `kind = "pattern"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PatternConfig {
    /// Width, px (required, ≥ 8).
    pub width: usize,
    /// Height, px (required, ≥ 8).
    pub height: usize,
    /// Frame rate, Hz. Default 30.
    pub fps: f64,
    /// Frames to deliver; default endless.
    pub frames: Option<u64>,
    /// Frames per burst number. Default 10.
    pub frames_per_burst: u64,
}

impl Default for PatternConfig {
    fn default() -> Self {
        Self {
            width: 0,
            height: 0,
            fps: 30.0,
            frames: None,
            frames_per_burst: 10,
        }
    }
}

/// The camera's pixel format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(try_from = "String")]
pub enum PixelFormat {
    /// 16-bit samples.
    #[default]
    Mono16,
    /// 14 bits in 16-bit words.
    Mono14,
}

impl TryFrom<String> for PixelFormat {
    type Error = KeyError;
    fn try_from(s: String) -> Result<Self, KeyError> {
        match s.as_str() {
            "mono16" => Ok(Self::Mono16),
            "mono14" => Ok(Self::Mono14),
            _ => Err(KeyError::new(
                "source.pixel_format",
                format!("must be \"mono16\" or \"mono14\", got {s:?}"),
            )),
        }
    }
}

/// How the camera is triggered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(try_from = "String")]
pub enum Trigger {
    /// Free-running at `fps`.
    #[default]
    Free,
    /// One software trigger per frame.
    Software,
    /// The hardware trigger line.
    Hardware,
}

impl TryFrom<String> for Trigger {
    type Error = KeyError;
    fn try_from(s: String) -> Result<Self, KeyError> {
        match s.as_str() {
            "free" => Ok(Self::Free),
            "software" => Ok(Self::Software),
            "hardware" => Ok(Self::Hardware),
            _ => Err(KeyError::new(
                "source.trigger",
                format!("must be \"free\", \"software\" or \"hardware\", got {s:?}"),
            )),
        }
    }
}

/// `kind = "aravis"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AravisConfig {
    /// Aravis device id (e.g. `Fake_1`, or vendor-model-serial); default first.
    pub device_id: Option<String>,
    /// `mono16` or `mono14` (14 bits in 16). Default `mono16`.
    pub pixel_format: PixelFormat,
    /// `free`, `software` or `hardware`. Default `free`.
    pub trigger: Trigger,
    /// Frame rate, Hz. Default 30.
    pub fps: f64,
    /// Stream buffers. Default 8.
    pub buffers: usize,
}

impl Default for AravisConfig {
    fn default() -> Self {
        Self {
            device_id: None,
            pixel_format: PixelFormat::default(),
            trigger: Trigger::default(),
            fps: 30.0,
            buffers: 8,
        }
    }
}

/// `kind = "v4l"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct V4lConfig {
    /// Device path. Default `/dev/video0`.
    pub device: PathBuf,
    /// Right shift of each sample (2 for 14 bits in the top of 16). Default 0.
    pub shift: u32,
}

impl Default for V4lConfig {
    fn default() -> Self {
        Self {
            device: "/dev/video0".into(),
            shift: 0,
        }
    }
}

impl SourceConfig {
    /// True for the sources that are real (or synthetic) cameras: they carry no rig,
    /// no calibration plates.
    pub fn is_camera(&self) -> bool {
        matches!(self, Self::Aravis(_) | Self::V4l(_) | Self::Pattern(_))
    }

    /// Checks this section's values; the error names the key.
    pub fn check(&self) -> Result<(), KeyError> {
        match self {
            Self::Pattern(p) => {
                if p.width < 8 || p.height < 8 {
                    return Err(KeyError::new("source.width/height", "must be at least 8"));
                }
                positive("source.fps", p.fps)?;
            }
            Self::Aravis(a) => {
                positive("source.fps", a.fps)?;
                if a.buffers < 2 {
                    return Err(KeyError::new("source.buffers", "must be at least 2"));
                }
            }
            Self::V4l(v) if v.shift > 8 => {
                return Err(KeyError::new(
                    "source.shift",
                    format!("must be 0..=8, got {}", v.shift),
                ));
            }
            Self::Sim(s) if s.bursts == 0 || s.frames_per_burst == 0 => {
                return Err(KeyError::new(
                    "source.bursts/frames_per_burst",
                    "must be positive",
                ));
            }
            Self::Replay(r) if r.bundle.as_os_str().is_empty() => {
                return Err(KeyError::new("source.bundle", "required"));
            }
            _ => {}
        }
        Ok(())
    }
}

/// `v` if it is a finite positive number, else an error naming `key`.
pub(super) fn positive(key: &str, v: f64) -> Result<f64, KeyError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(KeyError::new(
            key,
            format!("must be a positive number, got {v}"),
        ))
    }
}
