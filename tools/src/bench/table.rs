//! The one comparison table and the accuracy lines, as plain text.

use std::fmt::Write;

use super::kernels::KERNELS;
use super::{BenchReport, Timing};

/// The OpenCV row compared with each of our kernels (`None`: no OpenCV equivalent).
pub fn opencv_id(ours: &str) -> Option<&'static str> {
    Some(match ours {
        "gauss_s2" => "gauss_s2",
        "gauss_s8" => "gauss_s8",
        "gauss_s24" | "lowpass_dec_s24" => "gauss_s24",
        "median3" => "median3",
        "median5" => "median5",
        "sobel" => "sobel",
        "histeq_f32" | "equalize_u16" => "equalize_hist_8u",
        "remap" => "remap_lanczos4",
        "fiducial_full" => "fiducial_contours",
        "pose" => "solvepnp_iterative",
        _ => return None,
    })
}

fn cell(t: Option<&Timing>) -> String {
    match t {
        Some(t) if t.n > 0 => format!("{:.3} ({:.3})", t.median_ms, t.p90_ms),
        _ => "—".into(),
    }
}

/// Formats the table: one row per pipeline stage and kernel; columns ours at each
/// thread count, OpenCV at each thread count, and the ratio ours / OpenCV of the
/// medians per thread count (< 1: ours is faster). Cells are `median (p90)` ms.
pub fn format_table(r: &BenchReport) -> String {
    let mut s = String::new();
    let th = &r.threads;
    let _ = write!(s, "{:<30}", "kernel  [ms: median (p90)]");
    for t in th {
        let _ = write!(s, " {:>17}", format!("ours {t}T"));
    }
    for t in th {
        let _ = write!(s, " {:>17}", format!("OpenCV {t}T"));
    }
    let _ = writeln!(s, "  ratio ours/cv");
    let width = 30 + 18 * 2 * th.len() + 16;
    let _ = writeln!(s, "{}", "-".repeat(width));
    let row = |s: &mut String, name: &str, ours: Vec<Option<Timing>>, cv: Vec<Option<Timing>>| {
        let _ = write!(s, "{name:<30}");
        for o in &ours {
            let _ = write!(s, " {:>17}", cell(o.as_ref()));
        }
        for c in &cv {
            let _ = write!(s, " {:>17}", cell(c.as_ref()));
        }
        let ratios: Vec<String> = ours
            .iter()
            .zip(&cv)
            .filter_map(|(o, c)| match (o, c) {
                (Some(o), Some(c)) if o.n > 0 && c.n > 0 => {
                    Some(format!("{:.2}", o.median_ms / c.median_ms))
                }
                _ => None,
            })
            .collect();
        let _ = writeln!(
            s,
            "  {}",
            if ratios.is_empty() {
                "—".into()
            } else {
                ratios.join(" / ")
            }
        );
    };
    let none = vec![None; th.len()];
    type Pick = fn(&super::PipelineTimings) -> Timing;
    let stages: [(&str, Pick); 8] = [
        ("pipeline: radiometry", |p| p.radiometry),
        ("pipeline: fiducials", |p| p.fiducials),
        ("pipeline: pose", |p| p.pose),
        ("pipeline: resample", |p| p.resample),
        ("pipeline: front+stats", |p| p.front),
        ("pipeline: frame end-to-end", |p| p.frame_total),
        ("pipeline: frame overlapped", |p| p.frame_overlapped),
        ("pipeline: finish_burst (1×)", |p| p.finish_burst),
    ];
    for (name, pick) in stages {
        let ours = th
            .iter()
            .map(|t| r.pipeline.iter().find(|p| p.threads == *t).map(pick))
            .collect();
        row(&mut s, name, ours, none.clone());
    }
    for (id, name) in KERNELS {
        let ours = th
            .iter()
            .map(|t| {
                r.kernels
                    .iter()
                    .find(|k| k.threads == *t && k.id == id)
                    .map(|k| k.timing)
            })
            .collect();
        let cv = th
            .iter()
            .map(|t| {
                let cv = r.opencv.as_ref()?;
                cv.timings.get(t)?.get(opencv_id(id)?).copied()
            })
            .collect();
        row(&mut s, name, ours, cv);
    }
    s
}

/// The accuracy lines.
pub fn format_accuracy(r: &BenchReport) -> String {
    let a = &r.accuracy;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "accuracy ({} frames, {} posed):",
        a.frames, a.frames_posed
    );
    let _ = writeln!(
        s,
        "  fiducial corner RMS vs truth      {:.4} px",
        a.corner_rms_px
    );
    let _ = writeln!(
        s,
        "  pose mapping error                median {:.4} px, max {:.4} px",
        a.pose_mapping_median_px, a.pose_mapping_max_px
    );
    let _ = writeln!(
        s,
        "  per-frame front median |error|    median {:.3} mm, worst frame {:.3} mm ({:.1}% rows decided)",
        a.front_median_abs_err_mm,
        a.front_worst_frame_err_mm,
        100.0 * a.rows_decided
    );
    let _ = writeln!(
        s,
        "  dominant x/c                      {:.4} vs truth {:.4} (error {:+.4})",
        a.dominant_xc, a.true_dominant_xc, a.dominant_xc_err
    );
    if let Some(cv) = &r.opencv
        && let Some(obj) = cv.accuracy.as_object()
    {
        for (k, v) in obj {
            let v = match (v.as_f64(), v.as_str()) {
                (Some(x), _) => format!("{x:.4}"),
                (None, Some(t)) => t.to_owned(),
                _ => v.to_string(),
            };
            let _ = writeln!(s, "  OpenCV {k:<27} {v}");
        }
    }
    s
}
