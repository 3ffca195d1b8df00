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

/// A child process killed (and reaped) when dropped: a failing test leaves no peer
/// running.
pub struct Killed(pub std::process::Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `socat` with two linked ptys at the paths `a` and `b` and waits for both.
pub fn spawn_socat(a: &Path, b: &Path) -> Killed {
    use std::time::{Duration, Instant};
    let child = std::process::Command::new("socat")
        .arg(format!("pty,raw,echo=0,link={}", a.display()))
        .arg(format!("pty,raw,echo=0,link={}", b.display()))
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("socat starts");
    let child = Killed(child);
    let t = Instant::now();
    while !(a.exists() && b.exists()) {
        assert!(t.elapsed() < Duration::from_secs(5), "socat made no ptys");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

/// `socat` with two linked ptys `dir/air` and `dir/ground`.
pub fn pty_pair(dir: &Path) -> (Killed, PathBuf, PathBuf) {
    let air = dir.join("air");
    let ground = dir.join("ground");
    (spawn_socat(&air, &ground), air, ground)
}

/// The pymavlink ground (tests/python/ground_mavlink.py) on the pty `dev` with `args`,
/// started and listening (its stdout piped: the JSON it prints at the end).
pub fn ground(dev: &Path, args: &[&str]) -> std::process::Child {
    use std::time::{Duration, Instant};
    let ready = dev.with_extension("ready");
    let _ = std::fs::remove_file(&ready);
    let child = std::process::Command::new("python3")
        .arg(python_dir().join("ground_mavlink.py"))
        .arg(dev)
        .args(args)
        .arg("--ready")
        .arg(&ready)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("python3 starts");
    let t = Instant::now();
    while !ready.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "ground script never got ready"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

/// A process's stdout as one JSON value (the ground script's report).
pub fn json_of(out: &std::process::Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// A simulated flight bundle in `dir/bundle`: two bursts of three 96 px frames.
#[cfg(feature = "sim")]
pub fn small_bundle(dir: &Path) -> PathBuf {
    let b = dir.join("bundle");
    let opts = irfront_sim::SimOptions {
        bursts: 2,
        frames_per_burst: 3,
        sensor_px: Some(96),
        ..irfront_sim::SimOptions::default()
    };
    irfront_sim::write::write_bundle("flight", &opts, &b).expect("sim writes a bundle");
    b
}
