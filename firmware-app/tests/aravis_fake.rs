//! The Aravis source against `arv-fake-gv-camera-0.8` inside a private network
//! namespace (only `lo`), through `tests/python/run_aravis_test.sh`. Built only with
//! `--features aravis`; needs root, iproute2 and aravis-tools.
#![cfg(feature = "aravis")]

use std::path::Path;
use std::process::Command;

#[test]
fn fake_gige_camera_streams_through_the_runtime() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python/run_aravis_test.sh");
    let out = Command::new("sh")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_irfront"))
        .output()
        .expect("sh runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("aravis fake camera:"),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The fake camera is SIGKILLed mid-stream and restarted: irfront reconnects by itself,
/// frames flow through the pipeline again, and the outage is logged and counted.
#[test]
fn fake_gige_camera_loss_is_survived() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python/run_aravis_test.sh");
    let out = Command::new("sh")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_irfront"))
        .arg("loss")
        .output()
        .expect("sh runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("aravis fake camera loss:"),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
