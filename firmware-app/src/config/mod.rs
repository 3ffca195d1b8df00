//! The flight configuration of `irfront run` (TOML, `deploy/flight.toml` is the
//! documented example; the keys are FORMAT.md's outside contract). Unknown keys are
//! errors. Each section is read as its TOML form with the documented defaults
//! (`#[serde(default)]` + `impl Default`) and converted once into typed values (enums
//! that carry their data: [`Bursts`], [`Freestream`], [`Calibration`], [`PixelFormat`],
//! [`Trigger`], …); [`FlightConfig::load`] then checks what spans sections. Every error
//! names the key and the reason.

mod sections;
mod source;
mod telemetry;

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::RuntimeError;

pub use sections::{Bursts, Calibration, Freestream, McapConfig, RingConfig};
pub use source::{
    AravisConfig, PatternConfig, PixelFormat, ReplayConfig, SimConfig, SourceConfig, Trigger,
    V4lConfig,
};
pub use telemetry::{TelemetrySettings, Warnings, parse_key};

/// The whole file, validated: only [`FlightConfig::load`] and [`FlightConfig::parse`]
/// build one.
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
    pub calibration: Calibration,
    /// `[mcap]`.
    pub mcap: McapConfig,
    /// `[telemetry]`; without it nothing is downlinked.
    #[serde(default)]
    pub telemetry: Option<TelemetrySettings>,
    /// `[bursts]`.
    #[serde(default)]
    pub bursts: Bursts,
    /// `[freestream]`.
    #[serde(default)]
    pub freestream: Freestream,
    /// `[runtime]`.
    #[serde(default)]
    pub runtime: RingConfig,
}

/// A bad value: the dotted key and why. Raised by the section conversions (through
/// serde, as the message `key: reason`) and by the checks across sections.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct KeyError {
    /// The dotted key, e.g. `bursts.gap_s`.
    pub key: String,
    /// Why.
    pub reason: String,
}

impl KeyError {
    /// An error naming `key`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// The sections whose conversions raise [`KeyError`]s (their messages start with one).
const SECTIONS: [&str; 7] = [
    "source",
    "calibration",
    "mcap",
    "telemetry",
    "bursts",
    "freestream",
    "runtime",
];

/// Splits a serde message `key: reason` raised by a section conversion.
fn split_key_error(msg: &str) -> Option<(&str, &str)> {
    let (key, reason) = msg.split_once(": ")?;
    let section = key.split('.').next()?;
    let plain = key
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b"._/".contains(&b));
    (plain && SECTIONS.contains(&section)).then_some((key, reason))
}

impl FlightConfig {
    /// Reads, parses and validates a flight configuration.
    pub fn load(path: &Path) -> Result<Self, RuntimeError> {
        let text = std::fs::read_to_string(path).map_err(|e| RuntimeError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses and validates configuration text (`path` only names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<Self, RuntimeError> {
        let bad = |e: KeyError| RuntimeError::Config {
            path: path.into(),
            key: e.key,
            reason: e.reason,
        };
        let cfg: Self = toml::from_str(text).map_err(|e| {
            let msg = e.message();
            let line = e.span().map(|s| {
                let line = text[..s.start].matches('\n').count() + 1;
                let snippet = text[s.clone()].lines().next().unwrap_or("").trim();
                (line, snippet.to_string())
            });
            match (split_key_error(msg), line) {
                (Some((key, reason)), Some((line, _))) => {
                    bad(KeyError::new(key, format!("{reason} (line {line})")))
                }
                (Some((key, reason)), None) => bad(KeyError::new(key, reason)),
                (None, Some((line, snippet))) => {
                    bad(KeyError::new(format!("line {line} `{snippet}`"), msg))
                }
                (None, None) => bad(KeyError::new("toml", msg)),
            }
        })?;
        cfg.source.check().map_err(bad)?;
        cfg.check_across().map_err(bad)?;
        Ok(cfg)
    }

    /// The checks that span sections.
    fn check_across(&self) -> Result<(), KeyError> {
        let camera = self.source.is_camera();
        if camera && self.rig.is_none() {
            return Err(KeyError::new("rig", "a camera source needs a rig file"));
        }
        if camera && self.calibration == Calibration::Source {
            return Err(KeyError::new(
                "calibration",
                "a camera source needs plates_dir or bundle",
            ));
        }
        // A camera knows no freestream temperature: without one every frame would be
        // rejected by the radiometry stage, so say it at start instead.
        let real_camera = matches!(self.source, SourceConfig::Aravis(_) | SourceConfig::V4l(_));
        if real_camera && self.freestream == Freestream::Source {
            return Err(KeyError::new(
                "freestream.kind",
                "a camera source carries no freestream temperature: use \"fixed\" (with value_c) or \"mavlink\"",
            ));
        }
        if matches!(self.freestream, Freestream::Mavlink { .. }) && self.telemetry.is_none() {
            return Err(KeyError::new(
                "freestream.kind",
                "\"mavlink\" needs [telemetry]",
            ));
        }
        if self.bursts == Bursts::Command && self.telemetry.is_none() {
            return Err(KeyError::new(
                "bursts.mode",
                "\"command\" needs [telemetry]",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::burst::BurstMode;

    const EXAMPLE: &str = include_str!("../../deploy/flight.toml");

    fn parse(t: &str) -> Result<FlightConfig, RuntimeError> {
        FlightConfig::parse(t, Path::new("flight.toml"))
    }

    #[test]
    fn deploy_example_is_valid() {
        let c = parse(EXAMPLE).unwrap();
        assert!(matches!(c.source, SourceConfig::Aravis { .. }));
        assert!(c.telemetry.map(|t| t.link).is_some());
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
        let c = parse(&format!("{base}[bursts]\nmode = \"gap\"\ngap_s = 2\n")).unwrap();
        assert_eq!(BurstMode::from(c.bursts), BurstMode::Gap(2.0));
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
        let c = parse(EXAMPLE).unwrap();
        let w = c.telemetry.unwrap().warnings;
        assert_eq!((w.min_cnr, w.max_span_lost), (4.0, 0.2), "deploy example");
        let base =
            "[source]\nkind = \"sim\"\n[mcap]\ndir = \"/tmp\"\n[telemetry]\nserial = \"/dev/x\"\n";
        let c = parse(base).unwrap();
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
        assert_eq!(parse(base).unwrap().mcap.low_water_bytes, 64 << 20);
        let c = parse(&format!("{base}low_water_mb = 1.5\n")).unwrap();
        assert_eq!(c.mcap.low_water_bytes, 3 << 19);
        let c = parse(&format!("{base}low_water_mb = 0\n")).unwrap();
        assert_eq!(c.mcap.low_water_bytes, 0);
        let e = parse(&format!("{base}low_water_mb = -1\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("mcap.low_water_mb"), "{e}");
    }

    #[test]
    fn typed_values() {
        let c = parse(EXAMPLE).unwrap();
        let SourceConfig::Aravis(a) = &c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!(
            (a.pixel_format, a.trigger),
            (PixelFormat::Mono14, Trigger::Hardware)
        );
        assert_eq!(c.bursts, Bursts::Command);
        assert_eq!(c.freestream, Freestream::Mavlink { name: "OAT".into() });
        assert_eq!(
            c.calibration,
            Calibration::PlatesDir("/etc/irfront/calibration".into())
        );
        let base = "[source]\nkind = \"sim\"\n[mcap]\ndir = \"/tmp\"\n";
        let c = parse(base).unwrap();
        let SourceConfig::Sim(s) = &c.source else {
            panic!("{:?}", c.source)
        };
        assert_eq!(s, &SimConfig::default());
        assert_eq!((c.bursts, c.runtime.ring_slots), (Bursts::Source, 6));
        let c = parse(&format!(
            "{base}[freestream]\nkind = \"fixed\"\nvalue_c = -12.5\n"
        ))
        .unwrap();
        assert_eq!(c.freestream, Freestream::Fixed { value_c: -12.5 });
    }

    #[test]
    fn bad_typed_values_name_their_key() {
        let cam = "rig = \"/r.toml\"\n[calibration]\nidentity = true\n[mcap]\ndir = \"/tmp\"\n[freestream]\nkind = \"fixed\"\nvalue_c = 5.0\n[source]\nkind = \"aravis\"\n";
        for (extra, key) in [
            ("pixel_format = \"mono12\"\n", "source.pixel_format"),
            ("trigger = \"line\"\n", "source.trigger"),
            ("buffers = 1\n", "source.buffers"),
            ("fps = -1\n", "source.fps"),
        ] {
            let e = parse(&format!("{cam}{extra}")).unwrap_err().to_string();
            assert!(e.contains(key), "{extra}: {e}");
        }
        let base = "[source]\nkind = \"sim\"\n[mcap]\ndir = \"/tmp\"\n";
        for (extra, key) in [
            ("[bursts]\nmode = \"often\"\n", "bursts.mode"),
            ("[bursts]\nmode = \"gap\"\n", "bursts.gap_s"),
            ("[freestream]\nkind = \"fixed\"\n", "freestream.value_c"),
            (
                "[freestream]\nkind = \"mavlink\"\nname = \"OAT\"\n",
                "freestream.kind",
            ),
            ("[runtime]\nring_slots = 1\n", "runtime.ring_slots"),
            (
                "[calibration]\nidentity = true\nbundle = \"/b\"\n",
                "calibration",
            ),
            (
                "[telemetry]\nserial = \"/dev/x\"\nlinger_s = 90\n",
                "telemetry.linger_s",
            ),
            (
                "[telemetry]\nudp_remote = \"nowhere\"\n",
                "telemetry.udp_remote",
            ),
        ] {
            let e = parse(&format!("{base}{extra}")).unwrap_err().to_string();
            assert!(e.contains(key), "{extra}: {e}");
        }
        let e = parse("[source]\nkind = \"sim\"\n[mcap]\nrotate_s = 5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mcap.dir"), "{e}");
    }

    #[test]
    fn keys() {
        assert_eq!(parse_key(&"0f".repeat(32)).unwrap()[31], 15);
        assert!(parse_key("zz").is_err());
    }
}
