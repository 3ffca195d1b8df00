//! Shared helpers of the integration tests.
#![allow(clippy::unwrap_used)]
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use irfront_core::Rig;

/// A small valid rig whose camera is `w × h` and whose grid is 40 × 21 cells.
pub fn small_rig(w: usize, h: usize) -> Rig {
    let text = format!(
        r#"
[camera]
width = {w}
height = {h}
fx = 300.0
fy = 300.0
cx = {cx}
cy = {cy}

[model]
chord_mm = 1000.0
le_x0_mm = 0.0
le_dxdz = 0.0

[[fiducial]]
corners_mm = [[100.0, 0.0, 100.0], [140.0, 0.0, 100.0], [140.0, 0.0, 140.0], [100.0, 0.0, 140.0]]
[[fiducial]]
corners_mm = [[100.0, 0.0, -140.0], [140.0, 0.0, -140.0], [140.0, 0.0, -100.0], [100.0, 0.0, -100.0]]
[[fiducial]]
corners_mm = [[800.0, 0.0, -20.0], [840.0, 0.0, -20.0], [840.0, 0.0, 20.0], [800.0, 0.0, 20.0]]

[grid]
x_min_mm = 200.0
x_max_mm = 600.0
z_min_mm = -100.0
z_max_mm = 100.0
pitch_mm = 10.0
"#,
        cx = (w as f64 - 1.0) / 2.0,
        cy = (h as f64 - 1.0) / 2.0
    );
    let rig: Rig = toml::from_str(&text).expect("rig parses");
    rig.validate().expect("rig valid");
    rig
}

/// Writes the rig as TOML into `dir/rig.toml`.
pub fn write_rig(dir: &Path, rig: &Rig) -> PathBuf {
    let p = dir.join("rig.toml");
    std::fs::write(&p, toml::to_string(rig).expect("rig serializes")).expect("write rig");
    p
}

/// A fresh scratch directory under the target dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("irfront-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Python interpreter for the peer tests, or `None` (skip) when
/// `IRFRONT_SKIP_PEERS=1`; missing tools otherwise fail the test.
pub fn peers_or_skip(tools: &[&str]) -> bool {
    if std::env::var("IRFRONT_SKIP_PEERS").is_ok_and(|v| v == "1") {
        eprintln!("IRFRONT_SKIP_PEERS=1: skipping the test with real peers");
        return false;
    }
    for t in tools {
        let ok = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("command -v {t}"))
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        assert!(
            ok,
            "{t} is required for this test (set IRFRONT_SKIP_PEERS=1 to skip)"
        );
    }
    let py = std::process::Command::new("python3")
        .args(["-c", "import pymavlink, mcap, serial"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(
        py,
        "python3 with pymavlink, pyserial and mcap is required (pip install pymavlink pyserial mcap mcap-protobuf-support), or set IRFRONT_SKIP_PEERS=1"
    );
    true
}

/// The repository's `tests/python` directory.
pub fn python_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python")
}

/// The MCAP at `path` read back by the reference Python `mcap` reader
/// (tests/python/read_mcap.py; `truncated` for a file whose writer was killed), as its
/// JSON summary. Panics with the reader's stderr if it fails.
pub fn read_mcap(path: &Path, truncated: bool) -> serde_json::Value {
    let mut c = std::process::Command::new("python3");
    c.arg(python_dir().join("read_mcap.py")).arg(path);
    if truncated {
        c.arg("--truncated");
    }
    let out = c.output().expect("python3 runs");
    assert!(
        out.status.success(),
        "read_mcap.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"))
}
