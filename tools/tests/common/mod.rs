//! Shared helpers of the ground-tool tests: scratch directories, the real `irfront`
//! binary (built on demand when only this package's tests were built), the Python
//! helpers, socat pty pairs.
#![allow(clippy::unwrap_used, dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A fresh scratch directory.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("irfront-gt-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `tests/python` of the repository.
pub fn python_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python")
}

/// The `irfront` binary of this target directory. `cargo test --workspace` builds it
/// before any test runs; `cargo test -p irfront-tools` alone does not (build it first
/// with `cargo build -p irfront`).
pub fn irfront_bin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    // target/<profile>/deps/<test> → target/<profile>/irfront
    let bin = exe.parent().and_then(Path::parent).unwrap().join("irfront");
    assert!(
        bin.exists(),
        "{} missing: run `cargo build -p irfront` first (cargo test --workspace does)",
        bin.display()
    );
    bin
}

/// Runs `cmd`, asserting success; returns its output.
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `irfront demo` of `bursts` bursts of 4 frames on the 256 px simulated camera,
/// MCAP to `mcap`, telemetry to `serial` if given.
pub fn demo(mcap: &Path, bursts: usize, serial: Option<&Path>) -> Output {
    let mut c = Command::new(irfront_bin());
    c.arg("demo").arg("--output").arg(mcap).args([
        "--bursts",
        &bursts.to_string(),
        "--frames-per-burst",
        "4",
    ]);
    if let Some(s) = serial {
        c.arg("--serial").arg(s);
    }
    run_ok(&mut c)
}

/// True unless `IRFRONT_SKIP_PEERS=1`; a missing tool fails the test.
pub fn peers_or_skip(tools: &[&str]) -> bool {
    if std::env::var("IRFRONT_SKIP_PEERS").is_ok_and(|v| v == "1") {
        eprintln!("IRFRONT_SKIP_PEERS=1: skipping the test with real peers");
        return false;
    }
    for t in tools {
        let ok = Command::new("sh")
            .arg("-c")
            .arg(format!("command -v {t}"))
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        assert!(
            ok,
            "{t} is required for this test (tools/scripts/setup.sh installs it; IRFRONT_SKIP_PEERS=1 skips)"
        );
    }
    true
}

/// A child killed when dropped.
pub struct Killed(pub Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `socat` linking two ptys at `a` and `b`; waits for both.
pub fn pty_pair(a: &Path, b: &Path) -> Killed {
    let child = Command::new("socat")
        .arg(format!("pty,raw,echo=0,link={}", a.display()))
        .arg(format!("pty,raw,echo=0,link={}", b.display()))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let k = Killed(child);
    wait_for(
        Duration::from_secs(5),
        || a.exists() && b.exists(),
        "socat ptys",
    );
    k
}

/// Polls `f` every 50 ms until true; panics naming `what` after `timeout`.
pub fn wait_for(timeout: Duration, mut f: impl FnMut() -> bool, what: &str) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Parses a CSV with a header into rows of cells.
pub fn csv_rows(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}
