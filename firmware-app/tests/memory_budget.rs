//! Peak resident set of `irfront replay` at the rig's sizes (1024² sensor onto the
//! 1649×813 grid) against the bound of docs/memory.md. Slow in the dev profile (it
//! renders a 1024² bundle): runs only with `IRFRONT_SLOW=1`.
#![allow(clippy::unwrap_used)]

use std::process::Command;

use irfront_sim::{SimOptions, write::write_bundle};

/// The bound, MiB: the measured peak of docs/memory.md (141.1–144.1 MiB, dev build,
/// 2026-12-20; the highest of 4 runs) plus 10 %, under the target (peak RSS
/// ≤ 160 MiB at 1024² and the 1649×813 grid).
const BOUND_MIB: f64 = 158.0;

#[test]
fn replay_peak_rss_within_budget() {
    if std::env::var_os("IRFRONT_SLOW").is_none() {
        eprintln!("skipped: set IRFRONT_SLOW=1 (renders a 1024² bundle)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("irfront-memory-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = SimOptions {
        seed: 4,
        bursts: 2,
        frames_per_burst: 4,
        sensor_px: Some(1024),
        truth_samples: 0,
        ..SimOptions::default()
    };
    write_bundle("flight", &opts, &dir.join("b")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .arg("replay")
        .arg(dir.join("b"))
        .arg("--output")
        .arg(dir.join("r.mcap"))
        .env("IRFRONT_REPORT_RSS", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let kib: f64 = stderr
        .lines()
        .find_map(|l| l.strip_prefix("irfront: peak RSS "))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    let mib = kib / 1024.0;
    eprintln!("peak RSS {mib:.1} MiB (bound {BOUND_MIB} MiB)");
    assert!(mib <= BOUND_MIB, "peak RSS {mib:.1} MiB > {BOUND_MIB} MiB");
    std::fs::remove_dir_all(&dir).unwrap();
}
