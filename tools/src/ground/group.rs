//! Assembling the per-burst telemetry group (FORMAT.md §4): `XTR_BURST` opens a group,
//! `XTR_CNR`, `XTR_WDG`, `XTR_LOST`, `XTR_UNC` fill it, `XTR_XC` closes it; all carry
//! the same `time_boot_ms`. A group whose `XTR_BURST` or `XTR_XC` was lost on the link
//! cannot be placed and is counted, not guessed; a lost middle value stays empty.

/// One burst as the aircraft sent it. `None` = not received (lost on the link);
/// NaN = the aircraft sent NaN (not measured).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BurstRow {
    /// Burst id.
    pub burst: i64,
    /// Dominant x/c.
    pub dominant_xc: f32,
    /// Its uncertainty.
    pub uncertainty_xc: Option<f32>,
    /// Contrast-to-noise ratio.
    pub cnr: Option<f32>,
    /// Turbulent wedges.
    pub wedges: Option<f32>,
    /// Fraction of the span cut off by wedges.
    pub span_lost: Option<f32>,
    /// The group's `time_boot_ms`.
    pub time_boot_ms: u32,
}

#[derive(Debug, Clone, Copy)]
struct Open {
    burst: i64,
    time_boot_ms: u32,
    unc: Option<f32>,
    cnr: Option<f32>,
    wdg: Option<f32>,
    lost: Option<f32>,
}

/// Builds [`BurstRow`]s from `NAMED_VALUE_FLOAT`s.
#[derive(Debug, Default)]
pub struct GroupAssembler {
    open: Option<Open>,
    /// Groups that could not be completed (their `XTR_BURST` or `XTR_XC` was lost).
    pub incomplete: u64,
}

impl GroupAssembler {
    /// Feeds one `NAMED_VALUE_FLOAT`; returns the burst it completes.
    pub fn push(&mut self, name: &str, value: f32, time_boot_ms: u32) -> Option<BurstRow> {
        if name == "XTR_BURST" {
            if self.open.is_some() {
                self.incomplete += 1; // its XTR_XC never came
            }
            self.open = value.is_finite().then_some(Open {
                burst: value as i64,
                time_boot_ms,
                unc: None,
                cnr: None,
                wdg: None,
                lost: None,
            });
            return None;
        }
        let is_group = matches!(
            name,
            "XTR_CNR" | "XTR_WDG" | "XTR_LOST" | "XTR_UNC" | "XTR_XC"
        );
        if !is_group {
            return None;
        }
        let Some(open) = self
            .open
            .as_mut()
            .filter(|o| o.time_boot_ms == time_boot_ms)
        else {
            if name == "XTR_XC" {
                self.incomplete += 1; // its XTR_BURST was lost
                self.open = None;
            }
            return None;
        };
        match name {
            "XTR_CNR" => open.cnr = Some(value),
            "XTR_WDG" => open.wdg = Some(value),
            "XTR_LOST" => open.lost = Some(value),
            "XTR_UNC" => open.unc = Some(value),
            _ => {
                let o = *open;
                self.open = None;
                return Some(BurstRow {
                    burst: o.burst,
                    dominant_xc: value,
                    uncertainty_xc: o.unc,
                    cnr: o.cnr,
                    wedges: o.wdg,
                    span_lost: o.lost,
                    time_boot_ms,
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_group_makes_a_row() {
        let mut a = GroupAssembler::default();
        assert!(a.push("XTR_BURST", 7.0, 100).is_none());
        assert!(a.push("XTR_CNR", f32::NAN, 100).is_none());
        assert!(a.push("XTR_WDG", 1.0, 100).is_none());
        assert!(a.push("XTR_LOST", 0.25, 100).is_none());
        assert!(a.push("OAT", 3.0, 100).is_none());
        assert!(a.push("XTR_UNC", 0.002, 100).is_none());
        let r = a.push("XTR_XC", 0.35, 100).unwrap();
        assert_eq!((r.burst, r.dominant_xc, r.time_boot_ms), (7, 0.35, 100));
        assert!(r.cnr.unwrap().is_nan());
        assert_eq!(
            (r.wedges, r.span_lost, r.uncertainty_xc),
            (Some(1.0), Some(0.25), Some(0.002))
        );
    }

    #[test]
    fn lost_parts_are_counted_or_left_empty_never_mixed() {
        let mut a = GroupAssembler::default();
        // XTR_BURST lost: the XC of another time cannot be placed.
        a.push("XTR_BURST", 1.0, 100);
        a.push("XTR_UNC", 0.1, 200);
        assert!(a.push("XTR_XC", 0.3, 200).is_none());
        assert_eq!(a.incomplete, 1);
        // XTR_XC lost: the next XTR_BURST starts afresh.
        a.push("XTR_BURST", 2.0, 300);
        a.push("XTR_BURST", 3.0, 400);
        assert_eq!(a.incomplete, 2);
        // A middle value lost: the row says so.
        a.push("XTR_UNC", 0.004, 400);
        let r = a.push("XTR_XC", 0.36, 400).unwrap();
        assert_eq!(r.burst, 3);
        assert_eq!(r.cnr, None);
        assert_eq!(r.uncertainty_xc, Some(0.004));
    }
}
