//! A missing or unreadable frame file is a bad frame (reported, named, counted and
//! skipped), not a bad bundle (FORMAT.md §3): `irfront replay` on simulated bundles.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::process::Command;

/// Replays `b`; returns stderr lines and the summary CSV's rows (header dropped).
fn replay(dir: &Path, b: &Path) -> (Vec<String>, Vec<String>) {
    let out = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .arg("replay")
        .arg(b)
        .arg("--output")
        .arg(dir.join("run.mcap"))
        .arg("--summary")
        .arg(dir.join("s.csv"))
        .output()
        .unwrap();
    // The last line is the run's own summary.
    let mut stderr: Vec<String> = String::from_utf8_lossy(&out.stderr)
        .lines()
        .map(str::to_string)
        .collect();
    assert!(
        stderr.last().is_some_and(|l| l.contains(" frames, ")),
        "{stderr:#?}"
    );
    stderr.pop();
    assert!(out.status.success(), "{stderr:#?}");
    let s = std::fs::read_to_string(dir.join("s.csv")).unwrap();
    (stderr, s.lines().skip(1).map(str::to_string).collect())
}

#[test]
fn a_missing_frame_file_is_skipped_and_named() {
    let dir = common::scratch("bad-frame-missing");
    let b = common::small_bundle(&dir);
    let rows = irfront_bundle::read_frames_csv(&b.join("frames.csv")).unwrap();
    std::fs::remove_file(b.join(&rows[2].file)).unwrap();
    let (stderr, summary) = replay(&dir, &b);
    // One line, naming the frame and its file.
    assert_eq!(stderr.len(), 1, "{stderr:#?}");
    assert_eq!(
        stderr[0],
        format!(
            "irfront: skipping frame 2 ({}): No such file or directory (os error 2)",
            rows[2].file
        )
    );
    // Burst 0 summarised from its two good frames; burst 1 whole.
    assert_eq!(summary.len(), 2, "{summary:?}");
    assert!(summary[0].starts_with("0,2,"), "{summary:?}");
    assert!(summary[1].starts_with("1,3,"), "{summary:?}");
    if common::peers_or_skip(&["python3"]) {
        let m = common::read_mcap(&dir.join("run.mcap"), false);
        let last = m["diagnostics"].as_array().unwrap().last().unwrap().clone();
        assert_eq!(last["corrupt"], 1, "{last}");
        assert_eq!(last["processed"], 5, "{last}");
        // Every processed frame's fiducial search is counted once: tracked, full or
        // fallen back.
        let searched = ["fiducials_tracked", "fiducials_full", "fiducials_fallback"]
            .map(|k| last[k].as_u64().unwrap());
        assert_eq!(searched.iter().sum::<u64>(), 5, "{last}");
        assert!(searched[1] >= 1, "the first frame is a full search: {last}");
        let logs = m["logs"].as_array().unwrap();
        assert!(
            logs.iter()
                .any(|l| l[1].as_str().unwrap().contains(&rows[2].file)),
            "{logs:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unreadable_frame_file_is_skipped_and_named() {
    let dir = common::scratch("bad-frame-unreadable");
    let b = common::small_bundle(&dir);
    let rows = irfront_bundle::read_frames_csv(&b.join("frames.csv")).unwrap();
    // A directory where the frame should be: it opens, but cannot be read (as root,
    // permissions would not stop the read).
    let f = b.join(&rows[4].file);
    std::fs::remove_file(&f).unwrap();
    std::fs::create_dir(&f).unwrap();
    let (stderr, summary) = replay(&dir, &b);
    assert_eq!(stderr.len(), 1, "{stderr:#?}");
    assert_eq!(
        stderr[0],
        format!(
            "irfront: skipping frame 4 ({}): Is a directory (os error 21)",
            rows[4].file
        )
    );
    assert!(summary[0].starts_with("0,3,"), "{summary:?}");
    assert!(summary[1].starts_with("1,2,"), "{summary:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_frame_missing_is_still_a_run_not_a_crash() {
    let dir = common::scratch("bad-frame-all");
    let b = common::small_bundle(&dir);
    for r in irfront_bundle::read_frames_csv(&b.join("frames.csv")).unwrap() {
        std::fs::remove_file(b.join(&r.file)).unwrap();
    }
    let (stderr, summary) = replay(&dir, &b);
    assert_eq!(stderr.len(), 6, "{stderr:#?}");
    assert!(summary.is_empty(), "{summary:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
