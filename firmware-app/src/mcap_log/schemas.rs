//! irfront's own MCAP records: JSON messages with a JSON Schema stored in the file
//! (self-describing, readable by any MCAP reader). Non-finite numbers are written as
//! `null` (serde_json's rule), so `null` in `x_mm`/`xc` means "no front on that row".

use serde::Serialize;
use serde::ser::{SerializeSeq, Serializer};

use crate::records::{BurstRecord, FrameRecord};

/// Schema name of `/irfront/front`.
pub const FRONT_SCHEMA_NAME: &str = "irfront.FrontLine";
/// Schema name of `/irfront/pose`.
pub const POSE_SCHEMA_NAME: &str = "irfront.Pose";
/// Schema name of `/irfront/burst/summary`.
pub const SUMMARY_SCHEMA_NAME: &str = "irfront.BurstSummary";
/// Schema name of `/irfront/diagnostics`.
pub const DIAGNOSTICS_SCHEMA_NAME: &str = "irfront.Diagnostics";

const NUM_OR_NULL: &str = r#"{"type":["number","null"]}"#;

/// JSON Schema of `irfront.FrontLine`.
pub fn front_schema() -> String {
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"irfront.FrontLine","description":"Transition front of one frame on the model grid; row i is z_mm[i]; null = no front on that row.","type":"object","properties":{{"frame":{{"type":"integer","description":"zero-based frame index (row of frames.csv)"}},"burst":{{"type":"integer"}},"t_s":{{"type":["number","null"]}},"n_valid":{{"type":"integer"}},"dominant_xc":{n},"z_mm":{{"type":"array","items":{{"type":"number"}}}},"x_mm":{{"type":"array","items":{n}}},"xc":{{"type":"array","items":{n}}},"valid":{{"type":"array","items":{{"type":"boolean"}}}}}},"required":["frame","burst","z_mm","x_mm","xc","valid"]}}"#,
        n = NUM_OR_NULL
    )
}

/// JSON Schema of `irfront.Pose`.
pub fn pose_schema() -> String {
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"irfront.Pose","description":"Model-to-camera pose of one frame (x_c = R X + t, R as Rodrigues vector) and the 12 detected fiducial corners in pixels, or why there is none.","type":"object","properties":{{"frame":{{"type":"integer"}},"burst":{{"type":"integer"}},"t_s":{n},"valid":{{"type":"boolean"}},"reason":{{"type":["string","null"],"enum":["fiducials_not_found","ambiguous","high_reprojection","solver_failed",null]}},"rvec":{{"type":["array","null"],"items":{{"type":"number"}},"minItems":3,"maxItems":3}},"t_mm":{{"type":["array","null"],"items":{{"type":"number"}},"minItems":3,"maxItems":3}},"reproj_rms_px":{n},"mapping_sigma_mm":{n},"covariance":{{"type":["array","null"],"items":{n},"description":"6x6 of (rvec, t), row-major"}},"corners_px":{{"type":["array","null"],"items":{{"type":"array","items":{n},"minItems":2,"maxItems":2}}}}}},"required":["frame","burst","valid"]}}"#,
        n = NUM_OR_NULL
    )
}

/// JSON Schema of `irfront.BurstSummary`.
pub fn summary_schema() -> String {
    let mut props = String::new();
    for k in [
        "dominant_xc",
        "uncertainty_xc",
        "sem_xc",
        "mean_xc",
        "median_xc",
        "t_start_s",
        "t_end_s",
        "rows_decided",
        "contrast_k",
        "cnr",
        "span_lost",
    ] {
        props.push_str(&format!(r#""{k}":{NUM_OR_NULL},"#));
    }
    props.push_str(r#""wedges":{"type":"integer","minimum":0},"#);
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"irfront.BurstSummary","description":"Per-burst summary (the summary.csv row of FORMAT.md plus the per-frame dominant x/c).","type":"object","properties":{{"burst":{{"type":"integer"}},"n_frames":{{"type":"integer"}},"n_used":{{"type":"integer"}},{props}"frame_dominants_xc":{{"type":"array","items":{NUM_OR_NULL}}}}},"required":["burst","n_frames","n_used","dominant_xc","uncertainty_xc"]}}"#
    )
}

/// JSON Schema of `irfront.Diagnostics`.
pub fn diagnostics_schema() -> String {
    let mut props = String::new();
    for k in [
        "acquired",
        "dropped",
        "corrupt",
        "skipped",
        "processed",
        "pipeline_errors",
        "with_pose",
        "bursts",
        "source_lost",
        "source_reconnects",
        "sink_errors",
        "mav_sent",
        "mav_received",
        "mav_rejected",
        "link_errors",
        "link_reconnects",
        "mav_unsent",
        "mcap_failures",
        "mcap_reopens",
        "mcap_records_lost",
        "images_skipped",
        "fiducials_tracked",
        "fiducials_full",
        "fiducials_fallback",
        "bursts_resent",
        "bursts_unsent",
        "bursts_requested",
        "bursts_request_unknown",
        "frames_overlapped",
        "burst_faults",
        "front_coarse_failures",
        "log_lines_dropped",
    ] {
        props.push_str(&format!(r#""{k}":{{"type":"integer","minimum":0}},"#));
    }
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"irfront.Diagnostics","description":"Run counters since start, mean per-stage time (ms) and CPU temperature.","type":"object","properties":{{{props}"mean_stage_ms":{{"type":"object","properties":{{"radiometry":{{"type":"number"}},"fiducials":{{"type":"number"}},"pose":{{"type":"number"}},"resample":{{"type":"number"}},"front":{{"type":"number"}}}}}},"cpu_temp_c":{NUM_OR_NULL}}},"required":["acquired","dropped","corrupt","processed"]}}"#
    )
}

/// Serializes `is_finite` of each value as a boolean array without building one.
struct Valid<'a>(&'a [f32]);

impl Serialize for Valid<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for v in self.0 {
            seq.serialize_element(&v.is_finite())?;
        }
        seq.end()
    }
}

/// The `/irfront/front` message of one frame.
#[derive(Serialize)]
pub struct FrontMsg<'a> {
    frame: u64,
    burst: i64,
    t_s: f64,
    n_valid: usize,
    dominant_xc: f64,
    z_mm: &'a [f32],
    x_mm: &'a [f32],
    xc: &'a [f32],
    valid: Valid<'a>,
}

impl<'a> FrontMsg<'a> {
    /// From a frame record and the grid's row stations.
    pub fn new(rec: &'a FrameRecord, z_mm: &'a [f32]) -> Self {
        Self {
            frame: rec.meta.index,
            burst: rec.meta.burst,
            t_s: rec.meta.t_s,
            n_valid: rec.front.n_valid(),
            dominant_xc: rec.dominant_xc,
            z_mm,
            x_mm: &rec.front.x_mm,
            xc: &rec.front.xc,
            valid: Valid(&rec.front.x_mm),
        }
    }
}

/// The `/irfront/pose` message of one frame.
#[derive(Serialize)]
pub struct PoseMsg<'a> {
    frame: u64,
    burst: i64,
    t_s: f64,
    valid: bool,
    reason: Option<&'static str>,
    rvec: Option<[f64; 3]>,
    t_mm: Option<[f64; 3]>,
    reproj_rms_px: Option<f64>,
    mapping_sigma_mm: Option<f64>,
    covariance: Option<&'a [f64]>,
    corners_px: Option<&'a [[f64; 2]]>,
}

impl<'a> PoseMsg<'a> {
    /// From a frame record.
    pub fn new(rec: &'a FrameRecord) -> Self {
        use irfront_core::records::NoPoseReason as R;
        let m = &rec.meta;
        match &rec.pose {
            Ok(p) => Self {
                frame: m.index,
                burst: m.burst,
                t_s: m.t_s,
                valid: true,
                reason: None,
                rvec: Some([p.pose.rvec[0], p.pose.rvec[1], p.pose.rvec[2]]),
                t_mm: Some([p.pose.t[0], p.pose.t[1], p.pose.t[2]]),
                reproj_rms_px: Some(p.reproj_rms_px),
                mapping_sigma_mm: Some(p.mapping_sigma_mm),
                covariance: Some(&p.covariance),
                corners_px: Some(&p.corners_px),
            },
            Err(r) => Self {
                frame: m.index,
                burst: m.burst,
                t_s: m.t_s,
                valid: false,
                reason: Some(match r {
                    R::FiducialsNotFound => "fiducials_not_found",
                    R::Ambiguous => "ambiguous",
                    R::HighReprojection => "high_reprojection",
                    R::SolverFailed => "solver_failed",
                }),
                rvec: None,
                t_mm: None,
                reproj_rms_px: None,
                mapping_sigma_mm: None,
                covariance: None,
                corners_px: None,
            },
        }
    }
}

/// The `/irfront/burst/summary` message.
#[derive(Serialize)]
pub struct SummaryMsg<'a> {
    burst: i64,
    n_frames: usize,
    n_used: usize,
    dominant_xc: f64,
    uncertainty_xc: f64,
    sem_xc: f64,
    mean_xc: f64,
    median_xc: f64,
    t_start_s: f64,
    t_end_s: f64,
    rows_decided: f64,
    contrast_k: f64,
    cnr: f64,
    wedges: u32,
    span_lost: f64,
    frame_dominants_xc: &'a [f64],
}

impl<'a> SummaryMsg<'a> {
    /// From a burst record.
    pub fn new(rec: &'a BurstRecord) -> Self {
        let s = &rec.summary;
        Self {
            burst: s.burst,
            n_frames: s.n_frames,
            n_used: s.n_used,
            dominant_xc: s.dominant_xc,
            uncertainty_xc: s.uncertainty_xc,
            sem_xc: s.sem_xc,
            mean_xc: s.mean_xc,
            median_xc: s.median_xc,
            t_start_s: s.t_start_s,
            t_end_s: s.t_end_s,
            rows_decided: s.quality.rows_decided,
            contrast_k: s.quality.contrast_k,
            cnr: s.quality.cnr,
            wedges: s.quality.wedges,
            span_lost: s.quality.span_lost,
            frame_dominants_xc: &s.frame_dominants_xc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_json_and_messages_use_null_for_nan() {
        for s in [
            front_schema(),
            pose_schema(),
            summary_schema(),
            diagnostics_schema(),
        ] {
            let v: serde_json::Value = serde_json::from_str(&s).unwrap();
            assert_eq!(v["type"], "object");
        }
        let mut rec = FrameRecord::new(2);
        rec.front.x_mm[0] = 1.5;
        rec.front.xc[0] = 0.5;
        let z = [1.0f32, 0.5];
        let j = serde_json::to_string(&FrontMsg::new(&rec, &z)).unwrap();
        assert!(j.contains(r#""x_mm":[1.5,null]"#), "{j}");
        assert!(j.contains(r#""valid":[true,false]"#), "{j}");
        let p = serde_json::to_string(&PoseMsg::new(&rec)).unwrap();
        assert!(p.contains(r#""reason":"fiducials_not_found""#), "{p}");
    }

    #[test]
    fn diagnostics_schema_lists_every_counter() {
        let v: serde_json::Value = serde_json::from_str(&diagnostics_schema()).unwrap();
        let d = serde_json::to_value(crate::diagnostics::Diagnostics::default()).unwrap();
        for k in d.as_object().unwrap().keys() {
            assert!(
                v["properties"].get(k).is_some(),
                "{k} missing from the schema"
            );
        }
    }
}
