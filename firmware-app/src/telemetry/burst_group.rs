//! The per-burst telemetry group (FORMAT.md §4) and the crew's quality warnings.
//!
//! After each burst irfront sends six `NAMED_VALUE_FLOAT`s with one `time_boot_ms`, in
//! this order: `XTR_BURST` (burst id), `XTR_CNR` (contrast-to-noise ratio), `XTR_WDG`
//! (turbulent wedges), `XTR_LOST` (fraction of span cut off by wedges), `XTR_UNC`
//! (uncertainty of the dominant x/c) and last `XTR_XC` (dominant x/c): a receiver that
//! has seen `XTR_XC` has the whole group. Unknown quality figures go out as NaN.
//! Then, when the burst's numbers should not be trusted as they are, one `STATUSTEXT`
//! of severity WARNING per reason, in plain words (≤ 50 characters each).

use irfront_core::records::BurstSummary;
use mavlink::dialects::common::{MavMessage, MavSeverity};

use super::frames;

/// Names of the group, in the order they are sent (`XTR_BURST` first, `XTR_XC` last).
pub const GROUP_NAMES: [&str; 6] = [
    "XTR_BURST",
    "XTR_CNR",
    "XTR_WDG",
    "XTR_LOST",
    "XTR_UNC",
    "XTR_XC",
];

/// When a burst's quality figures earn the crew a `STATUSTEXT` warning (flight config
/// `[telemetry.warnings]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QualityWarnings {
    /// Warn when the burst's CNR is below this (the front cannot be told from noise
    /// reliably: raise the heating). NaN CNR (not measured) never warns.
    pub min_cnr: f64,
    /// Warn when wedges cut off more than this fraction of the span (clean the wing).
    pub max_span_lost: f64,
}

impl Default for QualityWarnings {
    fn default() -> Self {
        Self {
            min_cnr: DEFAULT_MIN_CNR,
            max_span_lost: DEFAULT_MAX_SPAN_LOST,
        }
    }
}

/// Default [`QualityWarnings::min_cnr`]: a front contrast of three times one pixel's
/// temporal noise.
pub const DEFAULT_MIN_CNR: f64 = 3.0;
/// Default [`QualityWarnings::max_span_lost`]: a quarter of the span.
pub const DEFAULT_MAX_SPAN_LOST: f64 = 0.25;

/// The six values of burst `s`'s group, in the order of [`GROUP_NAMES`].
pub fn values(s: &BurstSummary) -> [f32; 6] {
    let q = &s.quality;
    [
        s.burst as f32,
        q.cnr as f32,
        q.wedges as f32,
        q.span_lost as f32,
        s.uncertainty_xc as f32,
        s.dominant_xc as f32,
    ]
}

/// The six `NAMED_VALUE_FLOAT`s of burst `s`, all stamped `time_boot_ms`, in the order
/// of [`GROUP_NAMES`].
pub fn group(s: &BurstSummary, time_boot_ms: u32) -> [MavMessage; 6] {
    group_of(&values(s), time_boot_ms)
}

/// The group of [`values`] kept earlier (a burst re-sent after a link outage keeps the
/// `time_boot_ms` of its first attempt, so the ground can tell it is late).
pub fn group_of(values: &[f32; 6], time_boot_ms: u32) -> [MavMessage; 6] {
    std::array::from_fn(|i| frames::named_value_float(GROUP_NAMES[i], values[i], time_boot_ms))
}

/// The warning texts for burst `s` (none, one or two), each ≤ 50 characters.
pub fn warnings(s: &BurstSummary, w: &QualityWarnings) -> Vec<String> {
    let mut out = Vec::new();
    let q = &s.quality;
    if q.cnr.is_finite() && q.cnr < w.min_cnr {
        out.push(format!(
            "burst {}: CNR {:.1} too low, raise heating",
            s.burst.clamp(-99_999, 999_999),
            q.cnr.max(-99.0)
        ));
    }
    if q.span_lost.is_finite() && q.span_lost > w.max_span_lost {
        out.push(format!(
            "burst {}: wedges cut {:.0}% of span, clean wing",
            s.burst.clamp(-99_999, 999_999),
            (q.span_lost * 100.0).min(100.0)
        ));
    }
    out
}

/// The `STATUSTEXT` WARNING for one text of [`warnings`].
pub fn warning_message(text: &str) -> MavMessage {
    frames::statustext(MavSeverity::MAV_SEVERITY_WARNING, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(cnr: f64, span_lost: f64) -> BurstSummary {
        let mut s = BurstSummary::empty(4);
        s.burst = 123_456;
        s.dominant_xc = 0.35;
        s.uncertainty_xc = 0.002;
        s.quality.cnr = cnr;
        s.quality.wedges = 2;
        s.quality.span_lost = span_lost;
        s
    }

    #[test]
    fn group_is_ordered_and_stamped_once() {
        let g = group(&summary(7.5, 0.1), 4321);
        let got: Vec<(String, f32, u32)> = g
            .iter()
            .map(|m| match m {
                MavMessage::NAMED_VALUE_FLOAT(d) => (
                    d.name.to_str().unwrap_or("?").to_string(),
                    d.value,
                    d.time_boot_ms,
                ),
                _ => unreachable!(),
            })
            .collect();
        let names: Vec<&str> = got.iter().map(|g| g.0.as_str()).collect();
        assert_eq!(names, GROUP_NAMES);
        assert!(got.iter().all(|g| g.2 == 4321));
        let values: Vec<f32> = got.iter().map(|g| g.1).collect();
        assert_eq!(values, [123_456.0, 7.5, 2.0, 0.1, 0.002, 0.35]);
    }

    #[test]
    fn warnings_in_words_only_past_the_thresholds() {
        let w = QualityWarnings::default();
        assert!(warnings(&summary(f64::NAN, f64::NAN), &w).is_empty());
        assert!(warnings(&summary(8.0, 0.1), &w).is_empty());
        let both = warnings(&summary(1.84, 0.37), &w);
        assert_eq!(
            both,
            [
                "burst 123456: CNR 1.8 too low, raise heating",
                "burst 123456: wedges cut 37% of span, clean wing"
            ]
        );
        let mut s = summary(-1e300, 1e300);
        s.burst = i64::MIN;
        for t in warnings(&s, &w) {
            assert!(t.len() <= 50, "{} chars: {t}", t.len());
        }
    }
}
