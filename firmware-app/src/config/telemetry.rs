//! `[telemetry]` and `[telemetry.warnings]`: the MAVLink link, read as TOML and
//! converted once into the link, ids and key the telemetry thread takes.

use std::net::SocketAddr;
use std::path::PathBuf;

use serde::Deserialize;

use super::KeyError;
use crate::telemetry::LinkSpec;
use crate::telemetry::burst_group::{DEFAULT_MAX_SPAN_LOST, DEFAULT_MIN_CNR};

/// `[telemetry]`: exactly one of `serial` and `udp_remote`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "TelemetryToml")]
pub struct TelemetrySettings {
    /// `serial` (+ `baud`, default 57600) or `udp_remote` (+ `udp_bind`, default
    /// `0.0.0.0:14555`).
    pub link: LinkSpec,
    /// `system_id`, 1..=255. Default 1.
    pub system_id: u8,
    /// `component_id`. Default 100 (`MAV_COMP_ID_CAMERA`).
    pub component_id: u8,
    /// `signing_key`: MAVLink 2 signing key (64 hex digits in the file).
    pub signing_key: Option<[u8; 32]>,
    /// `link_id`: signing link id. Default 0.
    pub link_id: u8,
    /// `echo`: echo downlinked numbers on stdout. Default false.
    pub echo: bool,
    /// `[telemetry.warnings]`.
    pub warnings: Warnings,
    /// `linger_s`: how long the link stays up after the run ends (source finished,
    /// SIGTERM), so that the ground can still ask for the last bursts it missed.
    /// 0..=60 s, default 3.
    pub linger_s: f64,
}

/// Default [`TelemetrySettings::linger_s`]: the ground's grace before asking (2 s) and
/// one answer.
pub const DEFAULT_LINGER_S: f64 = 3.0;

#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct TelemetryToml {
    serial: Option<PathBuf>,
    baud: u32,
    udp_remote: Option<String>,
    udp_bind: String,
    system_id: u8,
    component_id: u8,
    signing_key: Option<String>,
    link_id: u8,
    echo: bool,
    warnings: Warnings,
    linger_s: f64,
}

impl Default for TelemetryToml {
    fn default() -> Self {
        Self {
            serial: None,
            baud: 57600,
            udp_remote: None,
            udp_bind: "0.0.0.0:14555".into(),
            system_id: 1,
            component_id: crate::telemetry::frames::COMP_ID_CAMERA,
            signing_key: None,
            link_id: 0,
            echo: false,
            warnings: Warnings::default(),
            linger_s: DEFAULT_LINGER_S,
        }
    }
}

impl TryFrom<TelemetryToml> for TelemetrySettings {
    type Error = KeyError;
    fn try_from(t: TelemetryToml) -> Result<Self, KeyError> {
        let link = match (t.serial, &t.udp_remote) {
            (Some(path), None) => {
                if t.baud == 0 {
                    return Err(KeyError::new("telemetry.baud", "must be positive"));
                }
                LinkSpec::Serial { path, baud: t.baud }
            }
            (None, Some(r)) => {
                let remote: SocketAddr = r.parse().map_err(|e| {
                    KeyError::new(
                        "telemetry.udp_remote",
                        format!("{r:?} is not host:port: {e}"),
                    )
                })?;
                let bind: SocketAddr = t.udp_bind.parse().map_err(|e| {
                    KeyError::new(
                        "telemetry.udp_bind",
                        format!("{:?} is not host:port: {e}", t.udp_bind),
                    )
                })?;
                LinkSpec::Udp { bind, remote }
            }
            _ => {
                return Err(KeyError::new(
                    "telemetry",
                    "give exactly one of serial, udp_remote",
                ));
            }
        };
        if t.system_id == 0 {
            return Err(KeyError::new("telemetry.system_id", "must be 1..=255"));
        }
        let signing_key = match &t.signing_key {
            None => None,
            Some(h) => Some(parse_key(h).map_err(|r| KeyError::new("telemetry.signing_key", r))?),
        };
        if !(0.0..=60.0).contains(&t.linger_s) {
            return Err(KeyError::new(
                "telemetry.linger_s",
                "must be 0..=60 seconds",
            ));
        }
        Ok(Self {
            linger_s: t.linger_s,
            link,
            system_id: t.system_id,
            component_id: t.component_id,
            signing_key,
            link_id: t.link_id,
            echo: t.echo,
            warnings: t.warnings,
        })
    }
}

/// `[telemetry.warnings]`: thresholds of the per-burst quality warnings (FORMAT.md §4).
/// A burst whose figure is NaN (not measured) never warns.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "WarningsToml")]
pub struct Warnings {
    /// `min_cnr`: warn "CNR too low, raise heating" below this contrast-to-noise ratio
    /// (front contrast over one pixel's temporal noise), ≥ 0. Default 3.0.
    pub min_cnr: f64,
    /// `max_span_lost`: warn "wedges cut N% of span, clean wing" above this fraction of
    /// the span cut off by turbulent wedges, 0..=1. Default 0.25.
    pub max_span_lost: f64,
}

impl Default for Warnings {
    fn default() -> Self {
        Self {
            min_cnr: DEFAULT_MIN_CNR,
            max_span_lost: DEFAULT_MAX_SPAN_LOST,
        }
    }
}

#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct WarningsToml {
    min_cnr: f64,
    max_span_lost: f64,
}

impl Default for WarningsToml {
    fn default() -> Self {
        let w = Warnings::default();
        Self {
            min_cnr: w.min_cnr,
            max_span_lost: w.max_span_lost,
        }
    }
}

impl TryFrom<WarningsToml> for Warnings {
    type Error = KeyError;
    fn try_from(w: WarningsToml) -> Result<Self, KeyError> {
        if !(w.min_cnr.is_finite() && w.min_cnr >= 0.0) {
            return Err(KeyError::new(
                "telemetry.warnings.min_cnr",
                "must be a number ≥ 0",
            ));
        }
        if !(0.0..=1.0).contains(&w.max_span_lost) {
            return Err(KeyError::new(
                "telemetry.warnings.max_span_lost",
                "must be a fraction 0..=1",
            ));
        }
        Ok(Self {
            min_cnr: w.min_cnr,
            max_span_lost: w.max_span_lost,
        })
    }
}

impl From<Warnings> for crate::telemetry::QualityWarnings {
    fn from(w: Warnings) -> Self {
        Self {
            min_cnr: w.min_cnr,
            max_span_lost: w.max_span_lost,
        }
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
