//! The burst's median front and aggregate transition PDF (`/irfront/burst/front`,
//! `/irfront/burst/pdf`): what `irfront-log export` and `plot` need beside the summary
//! and the images. JSON with a JSON Schema stored in the file, like the other irfront
//! records; non-finite numbers are `null`.

use serde::Serialize;

use crate::records::BurstRecord;

pub use irfront_wire::topics::{TOPIC_BURST_FRONT, TOPIC_BURST_PDF};
/// Schema name of `/irfront/burst/front`.
pub const BURST_FRONT_SCHEMA_NAME: &str = "irfront.BurstFront";
/// Schema name of `/irfront/burst/pdf`.
pub const BURST_PDF_SCHEMA_NAME: &str = "irfront.BurstPdf";

const NUM_OR_NULL: &str = r#"{"type":["number","null"]}"#;

/// JSON Schema of `irfront.BurstFront`.
pub fn burst_front_schema() -> String {
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"irfront.BurstFront","description":"Median transition front of one burst on the model grid (the front the human-readable image shows); row i is z_mm[i]; null = no front on that row.","type":"object","properties":{{"burst":{{"type":"integer"}},"t_s":{n},"n_valid":{{"type":"integer"}},"z_mm":{{"type":"array","items":{{"type":"number"}}}},"x_mm":{{"type":"array","items":{n}}},"xc":{{"type":"array","items":{n}}}}},"required":["burst","z_mm","x_mm","xc"]}}"#,
        n = NUM_OR_NULL
    )
}

/// JSON Schema of `irfront.BurstPdf`.
pub fn burst_pdf_schema() -> String {
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"irfront.BurstPdf","description":"Aggregate transition PDF of one burst over x/c (kernel density of every front point of the burst): bin k is at xc0 + k*step_xc; integrates to 1; all zero when the burst had no front point.","type":"object","properties":{{"burst":{{"type":"integer"}},"t_s":{n},"dominant_xc":{n},"xc0":{n},"step_xc":{n},"density":{{"type":"array","items":{n}}}}},"required":["burst","xc0","step_xc","density"]}}"#,
        n = NUM_OR_NULL
    )
}

/// The `/irfront/burst/front` message.
#[derive(Serialize)]
pub struct BurstFrontMsg<'a> {
    burst: i64,
    t_s: f64,
    n_valid: usize,
    z_mm: &'a [f32],
    x_mm: &'a [f32],
    xc: &'a [f32],
}

impl<'a> BurstFrontMsg<'a> {
    /// From a burst record and the grid's row stations.
    pub fn new(rec: &'a BurstRecord, z_mm: &'a [f32]) -> Self {
        Self {
            burst: rec.summary.burst,
            t_s: rec.summary.t_end_s,
            n_valid: rec.front.n_valid(),
            z_mm,
            x_mm: &rec.front.x_mm,
            xc: &rec.front.xc,
        }
    }
}

/// The `/irfront/burst/pdf` message.
#[derive(Serialize)]
pub struct BurstPdfMsg<'a> {
    burst: i64,
    t_s: f64,
    dominant_xc: f64,
    xc0: f64,
    step_xc: f64,
    density: &'a [f64],
}

impl<'a> BurstPdfMsg<'a> {
    /// From a burst record.
    pub fn new(rec: &'a BurstRecord) -> Self {
        Self {
            burst: rec.summary.burst,
            t_s: rec.summary.t_end_s,
            dominant_xc: rec.summary.dominant_xc,
            xc0: rec.pdf.xc0,
            step_xc: rec.pdf.step_xc,
            density: &rec.pdf.density,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_json() {
        for s in [burst_front_schema(), burst_pdf_schema()] {
            let v: serde_json::Value = serde_json::from_str(&s).unwrap_or_default();
            assert!(v["properties"]["burst"].is_object(), "{s}");
        }
    }
}
