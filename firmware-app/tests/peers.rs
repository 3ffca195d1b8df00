//! Tests against real peers: a pymavlink ground station on the other end of a `socat`
//! pty pair, and the Python `mcap` reader. They FAIL when python3 / socat / the pip
//! packages are missing (CI installs them), unless `IRFRONT_SKIP_PEERS=1`.
#![allow(clippy::unwrap_used)]

mod common;

use common::{Killed, ground, json_of, pty_pair, spawn_socat};

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The `[bursts]` table of a burst every 5 frames.
const FIVE_FRAME_BURSTS: &str = "mode = \"frames\"\nframes_per_burst = 5";

/// Writes the rig and `dir/flight.toml` for `irfront run`: the 64×48 pattern source at
/// `fps`, identity calibration, MCAP files in `dir/mcap` flushed every 0.2 s, MAVLink
/// on the pty `serial` if given, and `bursts` as the `[bursts]` table's lines.
fn flight_config(dir: &Path, fps: u32, serial: Option<&Path>, bursts: &str) -> PathBuf {
    let rig = common::write_rig(dir, &common::small_rig(64, 48));
    let telemetry = serial
        .map(|s| format!("[telemetry]\nserial = \"{}\"\n", s.display()))
        .unwrap_or_default();
    let cfg = dir.join("flight.toml");
    std::fs::write(
        &cfg,
        format!(
            r#"
rig = "{rig}"
[source]
kind = "pattern"
width = 64
height = 48
fps = {fps}
[calibration]
identity = true
[mcap]
dir = "{mcap}"
flush_s = 0.2
{telemetry}[bursts]
{bursts}
"#,
            rig = rig.display(),
            mcap = dir.join("mcap").display(),
        ),
    )
    .unwrap();
    cfg
}

/// Starts `irfront run --config cfg`, its stderr to `stderr`.
fn irfront_run(cfg: &Path, stderr: impl Into<Stdio>) -> Child {
    Command::new(env!("CARGO_BIN_EXE_irfront"))
        .arg("run")
        .arg("--config")
        .arg(cfg)
        .stderr(stderr)
        .spawn()
        .expect("irfront run starts")
}

/// Sends SIGTERM (what systemd sends) to `child` and waits up to 10 s for it to exit.
fn sigterm_and_wait(child: &mut Child) -> std::process::ExitStatus {
    let k = Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(k.success());
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "irfront did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The one MCAP file `irfront run` wrote into `dir/mcap`.
fn only_mcap(dir: &Path) -> PathBuf {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("mcap"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    files.remove(0)
}

#[test]
fn demo_downlinks_over_a_serial_pty_and_its_mcap_reads_back() {
    if !common::peers_or_skip(&["socat", "python3"]) {
        return;
    }
    let dir = common::scratch("demo-serial");
    let (_socat, air, gnd) = pty_pair(&dir);
    let g = ground(&gnd, &["--bursts", "3", "--timeout", "60"]);
    let mcap = dir.join("demo.mcap");
    let demo = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .args(["demo", "--serial"])
        .arg(&air)
        .arg("--output")
        .arg(&mcap)
        .args(["--sensor-px", "128"])
        .output()
        .expect("irfront demo runs");
    let stdout = String::from_utf8_lossy(&demo.stdout);
    assert!(
        demo.status.success(),
        "demo failed: {stdout}\n{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    assert!(stdout.contains(&mcap.display().to_string()), "{stdout}");
    assert_eq!(stdout.matches("XTR_XC=").count(), 3, "{stdout}");
    let out = g.wait_with_output().expect("ground script ends");
    let seen = json_of(&out);
    assert!(out.status.success(), "ground saw too little: {seen}");
    assert!(seen["heartbeats"].as_u64().unwrap() >= 1, "{seen}");
    assert_eq!(seen["heartbeat_src"][0], 1);
    assert_eq!(seen["heartbeat_src"][1], 100);
    assert_eq!(seen["heartbeat_src"][2], 30, "MAV_TYPE_CAMERA");
    let named = seen["named"].as_array().unwrap();
    let names: Vec<&str> = named.iter().map(|n| n[0].as_str().unwrap()).collect();
    let group = [
        "XTR_BURST",
        "XTR_CNR",
        "XTR_WDG",
        "XTR_LOST",
        "XTR_UNC",
        "XTR_XC",
    ];
    assert_eq!(names, group.repeat(3), "FORMAT.md §4 group order");
    for (b, g) in named.chunks(6).enumerate() {
        assert!(
            g.iter().all(|n| n[2] == g[0][2]),
            "one time_boot_ms per burst: {g:?}"
        );
        assert_eq!(
            g[0][1].as_f64(),
            Some(b as f64),
            "XTR_BURST is the burst id"
        );
        // Quality figures: NaN (JSON null) until measured, else plausible.
        for n in &g[1..4] {
            assert!(n[1].is_null() || n[1].as_f64().unwrap() >= 0.0, "{n:?}");
        }
        // (the 128 px demo camera finds no pose: x/c NaN, sent as NaN)
        let xc = &g[5][1];
        assert!(
            xc.is_null() || (0.2..0.5).contains(&xc.as_f64().unwrap()),
            "XTR_XC {xc}"
        );
    }
    // Without quality figures past the thresholds, no warning is sent.
    let warned = seen["statustext"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t.as_str().unwrap_or("").contains("raise heating"))
        .count();
    let low_cnr = named
        .chunks(6)
        .filter(|g| g[1][1].as_f64().is_some_and(|c| c < 3.0))
        .count();
    // (the script may stop at the last XTR_XC, before that burst's warning)
    assert!(
        warned <= low_cnr && warned + 1 >= low_cnr,
        "{warned} warnings for {low_cnr} low-CNR bursts: {seen}"
    );

    let m = common::read_mcap(&mcap, false);
    assert_eq!(m["topics"]["/irfront/front"], 30, "{m}");
    assert_eq!(m["topics"]["/irfront/pose"], 30, "{m}");
    assert_eq!(m["topics"]["/irfront/burst/summary"], 3, "{m}");
    assert_eq!(m["topics"]["/irfront/burst/front"], 3, "{m}");
    assert_eq!(m["topics"]["/irfront/burst/pdf"], 3, "{m}");
    assert_eq!(m["schemas"]["irfront.BurstFront"], "jsonschema");
    assert_eq!(m["schemas"]["irfront.BurstPdf"], "jsonschema");
    assert_eq!(m["schemas"]["foxglove.RawImage"], "protobuf");
    assert_eq!(m["schemas"]["irfront.FrontLine"], "jsonschema");
    assert_eq!(m["png"].as_array().unwrap().len(), 3, "{m}");
    assert_eq!(m["raw"].as_array().unwrap().len(), 3, "{m}");
    assert_eq!(m["png"][0][2], 16, "16-bit PNG");
    assert_eq!(m["raw"][0][2], "32FC1");
    assert_eq!(m["png"][0][0], m["raw"][0][0], "both images on the grid");
    assert!(
        m["metadata"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n == "irfront.rig")
    );
    assert_eq!(m["attachments"][0][0], "rig.toml");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `irfront run` with bursts by MAVLink command: the ground requests 5 images, gets the
/// ACK, 5 CAMERA_IMAGE_CAPTURED and the burst's numbers; then irfront is killed with
/// SIGKILL and its MCAP still reads back up to the last complete chunk.
#[test]
fn run_captures_on_command_and_survives_kill_9() {
    if !common::peers_or_skip(&["socat", "python3"]) {
        return;
    }
    let dir = common::scratch("run-command");
    let (_socat, air, gnd) = pty_pair(&dir);
    let cfg = flight_config(&dir, 50, Some(&air), r#"mode = "command""#);
    let irfront = Killed(irfront_run(&cfg, Stdio::piped()));
    let g = ground(
        &gnd,
        &["--bursts", "1", "--capture", "5", "--timeout", "20"],
    );
    let out = g.wait_with_output().expect("ground ends");
    let seen = json_of(&out);
    assert!(out.status.success(), "ground saw too little: {seen}");
    assert_eq!(seen["captured"], 5, "{seen}");
    assert!(seen["capture_status"].as_u64().unwrap() >= 1, "{seen}");
    // Let a diagnostics tick and a chunk flush happen, then SIGKILL.
    std::thread::sleep(Duration::from_millis(1500));
    let mut child = irfront;
    child.0.kill().expect("kill -9");
    let _ = child.0.wait();
    let m = common::read_mcap(&only_mcap(&dir), true);
    assert_eq!(m["topics"]["/irfront/front"], 5, "{m}");
    assert_eq!(m["topics"]["/irfront/burst/summary"], 1, "{m}");
    assert_eq!(m["summary_burst"][0][1], 5, "{m}");
    assert!(
        m["topics"]["/irfront/diagnostics"].as_u64().unwrap() >= 1,
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `irfront run` stops cleanly on SIGTERM (what systemd sends): exit status 0 and an
/// MCAP that is complete (summary and footer), readable by the non-streaming reader.
#[test]
fn run_stops_cleanly_on_sigterm() {
    if !common::peers_or_skip(&["python3", "kill"]) {
        return;
    }
    let dir = common::scratch("run-sigterm");
    let cfg = flight_config(&dir, 50, None, FIVE_FRAME_BURSTS);
    let mut child = irfront_run(&cfg, Stdio::piped());
    std::thread::sleep(Duration::from_millis(1500));
    let status = sigterm_and_wait(&mut child);
    assert!(status.success(), "exit status {status:?}");
    let m = common::read_mcap(&only_mcap(&dir), false);
    assert!(m["topics"]["/irfront/front"].as_u64().unwrap() >= 5, "{m}");
    assert!(
        m["topics"]["/irfront/burst/summary"].as_u64().unwrap() >= 1,
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The telemetry link is pulled mid-run: `socat` is SIGKILLed, so both ptys vanish
/// (writes and reads on irfront's end fail with a hang-up). A new `socat` then serves
/// the same link path; irfront must reopen it by itself, the ground must get HEARTBEAT,
/// the per-burst XTR_XC/XTR_UNC and a STATUSTEXT reporting the outage, and the MCAP
/// diagnostics must count the failure, the reconnect and the messages not sent.
#[test]
fn run_reopens_the_serial_link_after_the_pty_vanishes() {
    if !common::peers_or_skip(&["socat", "python3", "kill"]) {
        return;
    }
    let dir = common::scratch("link-loss");
    let (socat, air, gnd) = pty_pair(&dir);
    let cfg = flight_config(&dir, 25, Some(&air), FIVE_FRAME_BURSTS);
    let stderr_path = dir.join("irfront.stderr");
    let mut irfront = Killed(irfront_run(
        &cfg,
        std::fs::File::create(&stderr_path).unwrap(),
    ));

    // 1. The link works.
    let g = ground(&gnd, &["--bursts", "1", "--timeout", "20"]);
    let out = g.wait_with_output().expect("ground ends");
    let before = json_of(&out);
    assert!(
        out.status.success(),
        "no telemetry before the loss: {before}"
    );

    // 2. Pull the link: the ptys disappear under irfront; bursts go on meanwhile. A
    //    SIGKILLed socat leaves its links dangling, and a dangling link could come to
    //    point at a reused pty number: remove them, as a vanished device node would be.
    drop(socat);
    let _ = std::fs::remove_file(&air);
    let _ = std::fs::remove_file(&gnd);
    std::thread::sleep(Duration::from_millis(1500));

    // 3. A new pty pair on the same link path. Its air end is linked under a temporary
    //    name and moved onto the link path only once the ground listens, so the
    //    ground cannot miss irfront's first messages after the reconnect.
    let staged = dir.join("air.new");
    let _socat2 = spawn_socat(&staged, &gnd);
    let g = ground(
        &gnd,
        &[
            "--bursts",
            "12",
            "--statustext",
            "link back after",
            "--timeout",
            "30",
        ],
    );
    std::fs::rename(&staged, &air).unwrap();
    let out = g.wait_with_output().expect("ground ends");
    let after = json_of(&out);
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    assert!(
        out.status.success(),
        "irfront did not come back on the new pty: {after}\n{stderr}"
    );
    assert!(after["heartbeats"].as_u64().unwrap() >= 1, "{after}");
    assert!(
        after["named"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n[0] == "XTR_XC"),
        "{after}"
    );

    // The bursts closed during the outage come after the link is back (the backlog):
    // the ids the new ground saw have no gap.
    let mut ids: Vec<i64> = after["named"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n[0] == "XTR_BURST")
        .map(|n| n[1].as_f64().unwrap() as i64)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    assert!(
        ids.windows(2).all(|w| w[1] == w[0] + 1),
        "bursts missing after the link came back: {ids:?}"
    );

    // 4. Stop cleanly and read the counters back from the MCAP.
    let status = sigterm_and_wait(&mut irfront.0);
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    assert!(status.success(), "exit status {status:?}\n{stderr}");
    assert!(stderr.contains("lost; reopening"), "{stderr}");
    let m = common::read_mcap(&only_mcap(&dir), false);
    let last = m["diagnostics"].as_array().unwrap().last().unwrap().clone();
    let n = |k: &str| last[k].as_u64().unwrap();
    assert!(n("link_errors") >= 1, "{last}");
    assert!(n("link_reconnects") >= 1, "{last}");
    // At 5 frames per burst and 25 fps, a burst closes every 0.2 s: the bursts of
    // the ≥ 1.5 s outage could not be downlinked.
    assert!(n("mav_unsent") >= 2, "{last}");
    assert!(n("mav_sent") >= 4, "{last}");
    // … and went out late, from the backlog; none was given up.
    assert!(n("bursts_resent") >= 2, "{last}");
    assert_eq!(n("bursts_unsent"), 0, "{last}");
    assert!(ids.len() as u64 >= n("bursts_resent"), "{ids:?} {last}");
    let _ = std::fs::remove_dir_all(&dir);
}
