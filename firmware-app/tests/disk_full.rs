//! A full card in flight: `irfront run` with its MCAP directory on a small tmpfs (the
//! test mounts it; needs root, as CI runs) and MAVLink on a `socat` pty pair with a
//! pymavlink ground on the other end.
//!
//! * `images_fill_the_card`: the simulated flight's burst images (a 5.4 MB float
//!   average each) cannot all fit on 6 MiB. Below the low-water mark images stop; every
//!   burst summary and front is in the log, the ground gets every burst, stderr stays
//!   short, and the log reads back with the reference reader.
//! * `a_failed_write_does_not_end_logging`: the card is filled by another file until
//!   a write fails, then space is freed. The failed file is closed cleanly (it reads
//!   back to its end), a new file opens, the burst summaries of the outage are written
//!   into it, and the fault is said once and counted.
#![allow(clippy::unwrap_used)]

mod common;

use common::{Killed, ground, json_of, pty_pair};

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A tmpfs mounted for the test; unmounted on drop.
struct Tmpfs(PathBuf);

impl Tmpfs {
    /// Mounts a tmpfs of `size` (e.g. `6m`) at `dir`, or `None` when not root.
    fn mount(dir: &Path, size: &str) -> Option<Self> {
        let uid = Command::new("id").arg("-u").output().unwrap();
        if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
            eprintln!("not root: skipping the tmpfs test (CI runs it as root)");
            return None;
        }
        std::fs::create_dir_all(dir).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .status()
            .unwrap();
        assert!(ok.success(), "mount -t tmpfs failed");
        Some(Self(dir.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Every MCAP file in `dir`, oldest first (the names carry a sequence number).
fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    v.sort_by_key(|p| {
        let s = p.file_stem().unwrap().to_string_lossy().to_string();
        s.rsplit('-').next().unwrap().parse::<u32>().unwrap()
    });
    v
}

/// What the logs of a run hold, over all its files.
#[derive(Debug, Default)]
struct Logs {
    summaries: Vec<i64>,
    fronts: u64,
    averages: u64,
    logs: Vec<String>,
    last_diag: serde_json::Value,
}

/// Reads every file with the reference reader: complete files strictly (a cleanly
/// closed failed file included), only the last one as possibly cut short.
fn read_logs(files: &[PathBuf], strict: bool) -> Logs {
    let mut l = Logs::default();
    for f in files {
        let m = common::read_mcap(f, !strict);
        let topics = &m["topics"];
        l.fronts += topics["/irfront/front"].as_u64().unwrap_or(0);
        l.averages += topics["/irfront/burst/average"].as_u64().unwrap_or(0);
        for b in m["summary_burst"].as_array().unwrap() {
            l.summaries.push(b[0].as_i64().unwrap());
        }
        for t in m["logs"].as_array().unwrap() {
            l.logs.push(t[1].as_str().unwrap().to_string());
        }
        if let Some(d) = m["diagnostics"].as_array().unwrap().last() {
            l.last_diag = d.clone();
        }
    }
    l
}

fn write_config(dir: &Path, source: &str, mcap_dir: &Path, air: &Path, extra: &str) -> PathBuf {
    let cfg = dir.join("flight.toml");
    std::fs::write(
        &cfg,
        format!(
            "{source}\n[mcap]\ndir = \"{}\"\nflush_s = 0.2\nlow_water_mb = 1\n{extra}\n[telemetry]\nserial = \"{}\"\n",
            mcap_dir.display(),
            air.display()
        ),
    )
    .unwrap();
    cfg
}

fn stderr_lines(s: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(s)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn images_fill_the_card() {
    if !common::peers_or_skip(&["socat", "python3", "mount"]) {
        return;
    }
    let dir = common::scratch("disk-full-images");
    let Some(card) = Tmpfs::mount(&dir.join("card"), "6m") else {
        return;
    };
    let (_socat, air, gnd) = pty_pair(&dir);
    let bursts = 8;
    let mut g = ground(
        &gnd,
        &[
            "--bursts",
            "8",
            "--statustext",
            "mcap: disk low",
            "--timeout",
            "150",
        ],
    );
    let cfg = write_config(
        &dir,
        &format!(
            "[source]\nkind = \"sim\"\nbursts = {bursts}\nframes_per_burst = 5\nsensor_px = 384\npace = \"fast\""
        ),
        &card.0.join("mcap"),
        &air,
        "",
    );
    let run = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .args(["run", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    let stderr = stderr_lines(&run.stderr);
    assert!(run.status.success(), "{stderr:?}");
    let gout = {
        // The ground exits once it has every burst (or at its timeout).
        let t = Instant::now();
        while g.try_wait().unwrap().is_none() && t.elapsed() < Duration::from_secs(30) {
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = g.kill();
        g.wait_with_output().unwrap()
    };
    let seen = json_of(&gout);

    // Telemetry carried on: every burst reached the ground.
    let xc: Vec<f64> = seen["named"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n[0] == "XTR_XC")
        .map(|n| n[1].as_f64().unwrap_or(f64::NAN))
        .collect();
    assert_eq!(xc.len(), bursts, "{seen}");
    assert!(seen["heartbeats"].as_u64().unwrap() >= 1, "{seen}");
    // The fault was said on the link.
    let texts: Vec<&str> = seen["statustext"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("mcap: disk low, images off")),
        "{texts:?}"
    );

    // Every burst summary and every front is in the log, which reads back whole.
    let files = mcap_files(&card.0.join("mcap"));
    let logs = read_logs(&files, true);
    assert_eq!(
        logs.summaries,
        (0..bursts as i64).collect::<Vec<_>>(),
        "{logs:?}"
    );
    assert_eq!(logs.fronts, 5 * bursts as u64, "{logs:?}");
    // Images were dropped first: not all burst averages fit.
    assert!(logs.averages < bursts as u64, "{logs:?}");
    let d = &logs.last_diag;
    assert!(d["images_skipped"].as_u64().unwrap() >= 1, "{d}");
    assert_eq!(d["mav_unsent"], 0, "{d}");
    assert!(
        logs.logs.iter().any(|t| t.starts_with("mcap: disk low")),
        "{:?}",
        logs.logs
    );
    // Said once, not per message.
    assert!(stderr.len() <= 10, "{stderr:#?}");
    assert_eq!(
        stderr.iter().filter(|l| l.contains("disk low")).count(),
        1,
        "{stderr:#?}"
    );
    assert!(!stderr.iter().any(|l| l.contains("attempted another write")));
    drop(card);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_write_does_not_end_logging() {
    if !common::peers_or_skip(&["socat", "python3", "mount"]) {
        return;
    }
    let dir = common::scratch("disk-full-write");
    let Some(card) = Tmpfs::mount(&dir.join("card"), "4m") else {
        return;
    };
    let rig = common::write_rig(&dir, &common::small_rig(64, 48));
    let (_socat, air, gnd) = pty_pair(&dir);
    // The ground exits once it has seen a burst and the fault's STATUSTEXT.
    let g = ground(
        &gnd,
        &[
            "--bursts",
            "1",
            "--statustext",
            "mcap: write failed",
            "--timeout",
            "90",
        ],
    );
    let mcap_dir = card.0.join("mcap");
    let cfg = write_config(
        &dir,
        &format!(
            "rig = \"{}\"\n[source]\nkind = \"pattern\"\nwidth = 64\nheight = 48\nfps = 40\n[calibration]\nidentity = true",
            rig.display()
        ),
        &mcap_dir,
        &air,
        "[bursts]\nmode = \"frames\"\nframes_per_burst = 5",
    );
    let stderr_path = dir.join("irfront.stderr");
    let mut run = Killed(
        Command::new(env!("CARGO_BIN_EXE_irfront"))
            .args(["run", "--config"])
            .arg(&cfg)
            .stderr(std::fs::File::create(&stderr_path).unwrap())
            .spawn()
            .unwrap(),
    );
    let wait_for = |what: &str, secs: u64| {
        let t = Instant::now();
        loop {
            let s = std::fs::read_to_string(&stderr_path).unwrap_or_default();
            if s.contains(what) {
                return;
            }
            assert!(
                t.elapsed() < Duration::from_secs(secs),
                "no `{what}` on stderr: {s}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    // Let a few bursts go to the log, then fill the card with another file.
    std::thread::sleep(Duration::from_secs(2));
    let filler = card.0.join("filler");
    let fill = Command::new("dd")
        .args(["if=/dev/zero", "bs=64k"])
        .arg(format!("of={}", filler.display()))
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(!fill.success(), "dd should stop at a full disk");
    wait_for("mcap: write failed", 30);
    // Bursts close while no file can be written; then space comes back.
    std::thread::sleep(Duration::from_secs(2));
    std::fs::remove_file(&filler).unwrap();
    wait_for("mcap: logging again", 30);
    std::thread::sleep(Duration::from_secs(2));
    let k = Command::new("kill")
        .arg("-TERM")
        .arg(run.0.id().to_string())
        .status()
        .unwrap();
    assert!(k.success());
    let status = run.0.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let stderr = stderr_lines(&std::fs::read(&stderr_path).unwrap());
    let gout = g.wait_with_output().unwrap();
    let seen = json_of(&gout);
    assert!(gout.status.success(), "{seen}");

    let files = mcap_files(&mcap_dir);
    assert!(files.len() >= 2, "{files:?}");
    // Every file, the failed one too, is a complete MCAP (strict read).
    let logs = read_logs(&files, true);
    let d = &logs.last_diag;
    let closed = d["bursts"].as_i64().unwrap();
    assert!(closed >= 10, "{d}");
    // Every burst summary up to the last diagnostics is in the logs, once, in order
    // (those of the outage written into the new file).
    let mut s = logs.summaries.clone();
    s.dedup();
    assert_eq!(s, logs.summaries, "a summary written twice");
    assert!(
        s.windows(2).all(|w| w[1] > w[0]),
        "summaries out of order: {s:?}"
    );
    assert_eq!(
        s[..closed as usize],
        (0..closed).collect::<Vec<_>>()[..],
        "{s:?}"
    );
    assert!(d["mcap_failures"].as_u64().unwrap() >= 1, "{d}");
    assert!(d["mcap_reopens"].as_u64().unwrap() >= 1, "{d}");
    assert!(d["mcap_records_lost"].as_u64().unwrap() >= 1, "{d}");
    assert!(
        logs.logs
            .iter()
            .any(|t| t.starts_with("mcap: logging again")),
        "{:?}",
        logs.logs
    );
    // Telemetry never stopped: nothing was left unsent or failed on the link, and the
    // ground got the fault as a STATUSTEXT.
    assert_eq!(
        (&d["mav_unsent"], &d["link_errors"]),
        (&0.into(), &0.into()),
        "{d}"
    );
    assert!(d["mav_sent"].as_u64().unwrap() >= 2 * closed as u64, "{d}");
    let texts = seen["statustext"].as_array().unwrap();
    assert!(
        texts
            .iter()
            .any(|t| t.as_str().unwrap().starts_with("mcap: write failed")),
        "{texts:?}"
    );
    // The fault said once, not per message.
    assert!(stderr.len() <= 12, "{stderr:#?}");
    assert_eq!(
        stderr.iter().filter(|l| l.contains("write failed")).count(),
        1,
        "{stderr:#?}"
    );
    assert!(!stderr.iter().any(|l| l.contains("attempted another write")));
    drop(card);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `irfront replay` onto a card too small for its log: a one-line error naming the
/// file and a non-zero status (FORMAT.md §6), the fault said once, and the log left
/// is a complete MCAP up to its last complete chunk.
#[test]
fn replay_onto_a_full_card_is_a_one_line_error() {
    if !common::peers_or_skip(&["python3", "mount"]) {
        return;
    }
    let dir = common::scratch("disk-full-replay");
    let b = common::small_bundle(&dir);
    let Some(card) = Tmpfs::mount(&dir.join("card"), "1m") else {
        return;
    };
    // Leave about 12 KiB: room for the header and schemas, not for the whole log.
    std::fs::write(card.0.join("filler"), vec![0u8; 1012 << 10]).unwrap();
    let out_path = card.0.join("run.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_irfront"))
        .arg("replay")
        .arg(&b)
        .arg("--output")
        .arg(&out_path)
        .output()
        .unwrap();
    let stderr = stderr_lines(&out.stderr);
    let size = out_path.metadata().map(|m| m.len()).unwrap_or(0);
    assert!(!out.status.success(), "{size} bytes: {stderr:#?}");
    let last = stderr.last().unwrap();
    assert!(
        last.contains(&out_path.display().to_string()) && last.contains("No space left"),
        "{stderr:#?}"
    );
    assert!(
        stderr
            .iter()
            .filter(|l| l.contains("No space left"))
            .count()
            <= 2,
        "{stderr:#?}"
    );
    assert!(!stderr.iter().any(|l| l.contains("attempted another write")));
    // The file is a complete MCAP (strict read): schemas, rig metadata, fronts.
    let m = common::read_mcap(&out_path, false);
    assert!(m["metadata"].as_array().unwrap().len() >= 3, "{m}");
    drop(card);
    let _ = std::fs::remove_dir_all(&dir);
}
