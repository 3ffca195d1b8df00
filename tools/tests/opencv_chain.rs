//! The OpenCV chain of the end-to-end bench (`tools/bench/opencv_chain.py`) runs on a
//! tiny bundle rendered the way the bench renders its own (flight, vibration), poses
//! every frame and finds a front; skipped (with a note) when cv2 is not importable.
#![allow(clippy::unwrap_used)]

use std::process::Command;

use irfront_tools::bench::e2e::{default_chain_script, ensure_bundle, parse_chain, subset_bundle};
use irfront_tools::bench::opencv::opencv_available;

#[test]
fn chain_script_runs_on_a_tiny_bundle() {
    if !opencv_available("python3") {
        eprintln!("skipped: python3 cannot import cv2 and numpy");
        return;
    }
    let dir = std::env::temp_dir().join(format!("irfront-chain-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let full = dir.join("full");
    ensure_bundle(&full, 256, 5, 3).unwrap();
    // The subset bundle the replay side uses reads the same.
    subset_bundle(&full, &dir.join("n3"), 3).unwrap();
    let out = Command::new("python3")
        .arg(default_chain_script())
        .arg(dir.join("n3"))
        .args(["--frames", "1,3", "--threads", "1"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let (runs, version, quality) =
        parse_chain(&String::from_utf8_lossy(&out.stdout), (1, 3)).unwrap();
    assert!(!version.is_empty());
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0].threads, 1);
    assert!(runs[0].per_frame_ms.unwrap() > 0.0, "{runs:?}");
    assert_eq!(quality["posed"], 1.0, "{quality}");
    let xc = quality["median_front_xc"].as_f64().unwrap();
    assert!((0.2..0.5).contains(&xc), "front x/c {xc}");
    std::fs::remove_dir_all(&dir).unwrap();
}
