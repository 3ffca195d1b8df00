//! `irfront replay` end to end on a simulated bundle: CSVs per FORMAT.md §3, a corrupt
//! frame reported and skipped, an unprocessable bundle → one-line error, non-zero exit.
#![allow(clippy::unwrap_used)]

mod common;

use std::process::Command;

#[test]
fn replay_writes_csvs_and_skips_a_corrupt_frame() {
    let dir = common::scratch("replay");
    let b = common::small_bundle(&dir);
    // Corrupt the third frame (row 2 of frames.csv).
    let rows = irfront_bundle::read_frames_csv(&b.join("frames.csv")).unwrap();
    std::fs::write(b.join(&rows[2].file), b"P5\n96 96\n65535\nshort").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .arg("replay")
        .arg(&b)
        .arg("--output")
        .arg(dir.join("run.mcap"))
        .arg("--summary")
        .arg(dir.join("s.csv"))
        .arg("--fronts")
        .arg(dir.join("f.csv"))
        .arg("--poses")
        .arg(dir.join("p.csv"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("skipping frame 2"), "{stderr}");
    let s = std::fs::read_to_string(dir.join("s.csv")).unwrap();
    let lines: Vec<&str> = s.lines().collect();
    assert_eq!(
        lines[0],
        "burst,n_frames,n_used,dominant_xc,uncertainty_xc,sem_xc,mean_xc,median_xc,t_start_s,t_end_s,rows_decided,contrast_k,cnr,wedges,span_lost"
    );
    assert_eq!(lines.len(), 3, "{s}");
    assert!(lines[1].starts_with("0,2,"), "{s}");
    assert!(lines[2].starts_with("1,3,"), "{s}");
    let f = std::fs::read_to_string(dir.join("f.csv")).unwrap();
    assert!(f.starts_with("frame,burst,z_mm,x_mm,xc\n"), "{f}");
    let p = std::fs::read_to_string(dir.join("p.csv")).unwrap();
    assert!(
        p.starts_with("frame,rx,ry,rz,tx,ty,tz,reproj_rms_px\n"),
        "{p}"
    );
    assert!(
        !p.lines().any(|l| l.starts_with("2,")),
        "no pose for the corrupt frame"
    );
    assert!(dir.join("run.mcap").metadata().unwrap().len() > 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unprocessable_bundle_is_a_one_line_error() {
    let dir = common::scratch("replay-bad");
    let out = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .arg("replay")
        .arg(dir.join("missing"))
        .arg("--output")
        .arg(dir.join("run.mcap"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("missing"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `irfront replay BUNDLE --output MCAP ARGS…` (must succeed), then the MCAP read back
/// by the Python reader (tests/python/read_mcap.py) as its JSON summary.
fn replay_and_read(
    bundle: &std::path::Path,
    mcap: &std::path::Path,
    args: &[&str],
) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .arg("replay")
        .arg(bundle)
        .arg("--output")
        .arg(mcap)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    common::read_mcap(mcap, false)
}

#[test]
fn replay_superres_writes_the_refined_average_to_the_mcap() {
    if !common::peers_or_skip(&["python3"]) {
        return;
    }
    let dir = common::scratch("replay-superres");
    let b = common::small_bundle(&dir);
    let m = replay_and_read(&b, &dir.join("run.mcap"), &["--superres", "2"]);
    let raw = m["raw"].as_array().unwrap();
    let of =
        |topic: &str| -> Vec<&serde_json::Value> { raw.iter().filter(|r| r[4] == topic).collect() };
    let (avg, sr) = (of("/irfront/burst/average"), of("/irfront/burst/superres"));
    assert_eq!(avg.len(), 2, "{m}");
    assert_eq!(sr.len(), 2, "one super-resolved average per burst: {m}");
    for (a, s) in avg.iter().zip(&sr) {
        let (w, h) = (a[0].as_u64().unwrap(), a[1].as_u64().unwrap());
        assert_eq!(s[0].as_u64().unwrap(), 2 * (w - 1) + 1, "{s}");
        assert_eq!(s[1].as_u64().unwrap(), 2 * (h - 1) + 1, "{s}");
        assert_eq!(s[2], "32FC1");
        assert_eq!(s[5], "model_grid_superres");
    }

    // Without the flag (the rig's default): no super-resolved images.
    let m = replay_and_read(&b, &dir.join("run.mcap"), &[]);
    assert!(
        !m["raw"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r[4] == "/irfront/burst/superres"),
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
