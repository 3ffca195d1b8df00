//! irfront's own JSON records in the log, as the log tools read them. Every quality
//! field is optional so that logs written before it existed still read (a missing or
//! `null` number is NaN).

use serde::Deserialize;

/// Deserializes a number that may be `null` or absent as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn nan() -> f64 {
    f64::NAN
}

/// Deserializes an array of numbers or `null`s (NaN).
fn nan_vec<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect())
}

/// `/irfront/burst/summary` (`irfront.BurstSummary`): the summary.csv row.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Summary {
    /// Burst id.
    pub burst: i64,
    /// Frames in the burst.
    pub n_frames: u64,
    /// Frames that produced a front.
    pub n_used: u64,
    /// Dominant x/c.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub dominant_xc: f64,
    /// Its uncertainty.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub uncertainty_xc: f64,
    /// SEM of the per-frame dominant x/c.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub sem_xc: f64,
    /// Mean x/c of the burst's front points.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub mean_xc: f64,
    /// Median x/c of the burst's front points.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub median_xc: f64,
    /// First frame's time, s.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub t_start_s: f64,
    /// Last frame's time, s.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub t_end_s: f64,
    /// Fraction of rows decided.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub rows_decided: f64,
    /// Front contrast, K.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub contrast_k: f64,
    /// Contrast-to-noise ratio.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub cnr: f64,
    /// Turbulent wedges.
    #[serde(default)]
    pub wedges: u32,
    /// Fraction of the span cut off by wedges.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub span_lost: f64,
    /// Per-frame dominant x/c of the frames used.
    #[serde(default, deserialize_with = "nan_vec")]
    pub frame_dominants_xc: Vec<f64>,
}

/// Header of summary.csv (FORMAT.md §3).
pub const SUMMARY_HEADER: &str = "burst,n_frames,n_used,dominant_xc,uncertainty_xc,sem_xc,mean_xc,median_xc,t_start_s,t_end_s,rows_decided,contrast_k,cnr,wedges,span_lost";

impl Summary {
    /// The summary.csv row (shortest round-trip numbers, `NaN` where missing: the
    /// format `irfront replay --summary` writes).
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.burst,
            self.n_frames,
            self.n_used,
            self.dominant_xc,
            self.uncertainty_xc,
            self.sem_xc,
            self.mean_xc,
            self.median_xc,
            self.t_start_s,
            self.t_end_s,
            self.rows_decided,
            self.contrast_k,
            self.cnr,
            self.wedges,
            self.span_lost
        )
    }
}

/// `/irfront/front` (`irfront.FrontLine`), the fields the tools use.
#[derive(Debug, Clone, Deserialize)]
pub struct FrameFront {
    /// Frame index.
    pub frame: u64,
    /// Burst.
    pub burst: i64,
    /// Rows with a front.
    #[serde(default)]
    pub n_valid: u64,
}

/// `/irfront/burst/front` (`irfront.BurstFront`): the burst's median front.
#[derive(Debug, Clone, Deserialize)]
pub struct BurstFront {
    /// Burst.
    pub burst: i64,
    /// z of every grid row, mm.
    #[serde(deserialize_with = "nan_vec")]
    pub z_mm: Vec<f64>,
    /// Front x per row, mm (NaN = none).
    #[serde(deserialize_with = "nan_vec")]
    pub x_mm: Vec<f64>,
    /// x/c per row (NaN = none).
    #[serde(deserialize_with = "nan_vec")]
    pub xc: Vec<f64>,
}

/// `/irfront/burst/pdf` (`irfront.BurstPdf`): the aggregate transition PDF.
#[derive(Debug, Clone, Deserialize)]
pub struct BurstPdf {
    /// Burst.
    pub burst: i64,
    /// x/c of bin 0.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub xc0: f64,
    /// Bin step, x/c.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub step_xc: f64,
    /// Densities.
    #[serde(deserialize_with = "nan_vec")]
    pub density: Vec<f64>,
}

impl BurstPdf {
    /// x/c of bin `k`.
    pub fn xc(&self, k: usize) -> f64 {
        self.xc0 + k as f64 * self.step_xc
    }

    /// x/c of the highest bin (NaN when the PDF is empty or all zero).
    pub fn peak_xc(&self) -> f64 {
        let mut best: Option<(usize, f64)> = None;
        for (k, &d) in self.density.iter().enumerate() {
            if d.is_finite() && d > 0.0 && best.is_none_or(|(_, b)| d > b) {
                best = Some((k, d));
            }
        }
        best.map_or(f64::NAN, |(k, _)| self.xc(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_summaries_without_quality_read_as_nan() {
        let s: Summary = serde_json::from_str(
            r#"{"burst":2,"n_frames":10,"n_used":9,"dominant_xc":0.35,"uncertainty_xc":null}"#,
        )
        .unwrap();
        assert!(s.uncertainty_xc.is_nan() && s.cnr.is_nan());
        assert_eq!(s.wedges, 0);
        assert!(s.csv_row().starts_with("2,10,9,0.35,NaN,"));
    }

    #[test]
    fn pdf_peak() {
        let p = BurstPdf {
            burst: 0,
            xc0: 0.1,
            step_xc: 0.01,
            density: vec![0.0, 1.0, 3.0, 2.0],
        };
        assert!((p.peak_xc() - 0.12).abs() < 1e-12);
    }
}
