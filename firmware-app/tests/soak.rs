//! Fixed memory at the process level: `irfront demo` (the aircraft path: simulated
//! camera → fixed ring → pipeline → MCAP writer + telemetry) flies many bursts while the
//! test samples its resident set from `/proc/PID/status`. After the warm-up (first
//! third of the run) the resident set must stay flat: the largest RSS of the last third
//! within [`SLACK_KIB`] of the largest of the middle third. 20 bursts × 10 frames by
//! default, 60 × 10 with `IRFRONT_SLOW=1` (CI). The MCAP must read back complete.
#![allow(clippy::unwrap_used)]

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Allowed growth of the resident set between the middle and the last third, KiB
/// (allocator noise; the MCAP summary's chunk index grows by ~100 B per chunk). Measured:
/// 0 KiB over 200 frames. Before the fixes this test found, the resident set grew by
/// ~12 KB per frame (the simulator's truth table committed page by page) and mcap's
/// multithreaded zstd held ~40 MB more.
const SLACK_KIB: u64 = 256;

fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn demo_resident_set_stays_flat_over_many_bursts() {
    if !std::path::Path::new("/proc/self/status").exists() {
        eprintln!("no /proc: skipping the resident-set soak");
        return;
    }
    let slow = std::env::var("IRFRONT_SLOW").is_ok_and(|v| v == "1");
    let bursts = if slow { 60 } else { 20 };
    let dir = common::scratch("soak");
    let mcap = dir.join("soak.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .args([
            "demo",
            "--bursts",
            &bursts.to_string(),
            "--frames-per-burst",
            "10",
        ])
        .arg("--output")
        .arg(&mcap)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let t0 = Instant::now();
    let mut samples: Vec<(f64, u64)> = Vec::new();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if let Some(kib) = rss_kib(pid) {
            samples.push((t0.elapsed().as_secs_f64(), kib));
        }
        assert!(t0.elapsed() < Duration::from_secs(600), "demo hangs");
        std::thread::sleep(Duration::from_millis(50));
    };
    // Both pipes hold a few lines per burst, far below a pipe's capacity: reading them
    // after the exit cannot have blocked the child.
    let (mut out, mut err) = (String::new(), String::new());
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut out).unwrap();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    assert!(
        out.contains(&format!("{} frames, {bursts} bursts", bursts * 10)),
        "{out}{err}"
    );
    assert!(samples.len() >= 30, "{} RSS samples", samples.len());
    let end = samples.last().unwrap().0;
    if let Ok(path) = std::env::var("IRFRONT_SOAK_TRACE") {
        let text: String = samples
            .iter()
            .map(|(t, k)| format!("{t:.2} {k}\n"))
            .collect();
        std::fs::write(path, text).unwrap();
    }
    let max_in = |a: f64, b: f64| {
        samples
            .iter()
            .filter(|(t, _)| *t >= a * end && *t < b * end)
            .map(|s| s.1)
            .max()
            .unwrap()
    };
    let (mid, last) = (max_in(1.0 / 3.0, 2.0 / 3.0), max_in(2.0 / 3.0, 1.01));
    eprintln!(
        "{} samples over {end:.1} s; max RSS middle third {mid} KiB, last third {last} KiB",
        samples.len()
    );
    assert!(
        last <= mid + SLACK_KIB,
        "resident set grew from {mid} to {last} KiB in steady state"
    );

    // The log is complete: every front and every burst summary.
    if common::peers_or_skip(&["python3"]) {
        let m = common::read_mcap(&mcap, false);
        assert_eq!(
            m["topics"]["/irfront/front"],
            bursts * 10,
            "{}",
            m["topics"]
        );
        assert_eq!(
            m["topics"]["/irfront/burst/summary"], bursts,
            "{}",
            m["topics"]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
