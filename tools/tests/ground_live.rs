//! `irfront-ground` against the real aircraft side: `irfront demo --serial` into one end
//! of a `socat` pty pair, the receiver on the other end inside `tmux` (its screen read
//! with `tmux capture-pane`), and through a relay that drops and corrupts bytes. The
//! CSV must hold exactly the numbers the aircraft sent: the log's burst summaries as
//! the 32-bit floats MAVLink carries.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{Killed, csv_rows, pty_pair, run_ok, scratch, wait_for};

fn ground_bin() -> &'static str {
    env!("CARGO_BIN_EXE_irfront-ground")
}

/// The burst summaries of `mcap` as `irfront-log summary --csv` prints them.
fn sent(mcap: &Path) -> Vec<Vec<String>> {
    let out = run_ok(
        Command::new(env!("CARGO_BIN_EXE_irfront-log"))
            .args(["summary", "--csv"])
            .arg(mcap),
    );
    csv_rows(&String::from_utf8_lossy(&out.stdout)).1
}

fn same_f32(csv_cell: &str, sent_f64: &str) -> bool {
    let a: f32 = csv_cell.parse().unwrap();
    let b = sent_f64.parse::<f64>().unwrap() as f32;
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Every received row equals the sent burst of its id, field by field (an empty cell
/// is a value lost on the link); returns how many rows were complete.
fn assert_rows_are_what_was_sent(csv: &str, sent: &[Vec<String>]) -> usize {
    let (header, rows) = csv_rows(csv);
    assert_eq!(
        header.join(","),
        "burst,dominant_xc,uncertainty_xc,cnr,wedges,span_lost,time_boot_ms,received_unix_s"
    );
    let mut complete = 0;
    // A burst asked for again comes late with its first time_boot_ms: in burst order the
    // aircraft's stamps go forward.
    let mut stamps: Vec<(i64, u64)> = rows
        .iter()
        .map(|r| (r[0].parse().unwrap(), r[6].parse().unwrap()))
        .collect();
    stamps.sort_unstable();
    assert!(
        stamps.windows(2).all(|w| w[1].1 >= w[0].1),
        "time_boot_ms goes forward with the burst id: {stamps:?}"
    );
    for r in &rows {
        let s = sent
            .iter()
            .find(|s| s[0] == r[0])
            .unwrap_or_else(|| panic!("burst {} was never sent: {r:?}", r[0]));
        // (csv column, summary.csv column): xc, unc, cnr, wedges, span_lost
        for (c, k) in [(1, 3), (2, 4), (3, 12), (4, 13), (5, 14)] {
            if !r[c].is_empty() {
                assert!(
                    same_f32(&r[c], &s[k]),
                    "burst {}: column {c} {} vs sent {}",
                    r[0],
                    r[c],
                    s[k]
                );
            }
        }
        if r[1..6].iter().all(|c| !c.is_empty()) {
            complete += 1;
        }
        let unix: f64 = r[7].parse().unwrap();
        assert!(unix > 1.0e9, "received_unix_s {unix}");
    }
    complete
}

/// A private tmux server, killed when dropped.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn new(name: &str) -> Self {
        Self {
            socket: format!("irfront-gt-{name}-{}", std::process::id()),
        }
    }

    fn cmd(&self) -> Command {
        let mut c = Command::new("tmux");
        c.arg("-L").arg(&self.socket);
        c
    }

    fn screen(&self) -> String {
        let out = self
            .cmd()
            .args(["capture-pane", "-p", "-t", "g"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn alive(&self) -> bool {
        self.cmd()
            .args(["has-session", "-t", "g"])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.cmd().arg("kill-server").stderr(Stdio::null()).status();
    }
}

#[test]
fn crew_sees_each_burst_on_screen_and_the_csv_holds_what_was_sent() {
    if !common::peers_or_skip(&["socat", "tmux"]) {
        return;
    }
    let dir = scratch("ground-tmux");
    let (air, gnd) = (dir.join("air"), dir.join("ground"));
    let _socat = pty_pair(&air, &gnd);
    let csv = dir.join("bursts.csv");
    let tmux = Tmux::new("screen");
    let st = tmux
        .cmd()
        .args(["new-session", "-d", "-s", "g", "-x", "140", "-y", "40"])
        .arg(format!(
            "{} --serial {} --csv {}",
            ground_bin(),
            gnd.display(),
            csv.display()
        ))
        .status()
        .unwrap();
    assert!(st.success());
    let mcap = dir.join("demo.mcap");
    common::demo(&mcap, 3, Some(&air));
    let sent = sent(&mcap);
    assert_eq!(sent.len(), 3);
    let rows = || {
        std::fs::read_to_string(&csv)
            .map(|t| csv_rows(&t).1.len())
            .unwrap_or(0)
    };
    wait_for(Duration::from_secs(15), || rows() >= 3, "3 CSV rows");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(assert_rows_are_what_was_sent(&text, &sent), 3, "{text}");
    // The screen: every burst with its x/c ± uncertainty, the link healthy.
    let want: Vec<String> = sent
        .iter()
        .map(|s| {
            let xc = s[3].parse::<f64>().unwrap() as f32;
            let unc = s[4].parse::<f64>().unwrap() as f32;
            format!("{}      {xc:.4}  {unc:.4}", s[0])
        })
        .collect();
    let mut screen = String::new();
    wait_for(
        Duration::from_secs(5),
        || {
            screen = tmux.screen();
            want.iter().all(|w| screen.contains(w.as_str()))
        },
        "the bursts on screen",
    );
    assert!(screen.contains("link UP"), "{screen}");
    assert!(screen.contains("heartbeat"), "{screen}");
    assert!(screen.contains(" 0 lost"), "{screen}");
    assert!(screen.contains("bursts: 3 received"), "{screen}");
    // Newest first.
    let at = |w: &String| screen.find(w.as_str()).unwrap();
    assert!(
        at(&want[2]) < at(&want[1]) && at(&want[1]) < at(&want[0]),
        "{screen}"
    );
    std::fs::write(dir.join("screen.txt"), &screen).unwrap();
    run_ok(tmux.cmd().args(["send-keys", "-t", "g", "q"]));
    wait_for(
        Duration::from_secs(5),
        || !tmux.alive(),
        "irfront-ground to quit on q",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A radio between two pty pairs (aircraft ↔ `relay_in`, `relay_out` ↔ ground) run by
/// `mangle_relay.py` with `args`.
struct Radio {
    air: std::path::PathBuf,
    gnd: std::path::PathBuf,
    relay: Killed,
    _pairs: (Killed, Killed),
}

impl Radio {
    fn start(dir: &Path, args: &[&str]) -> Self {
        let (air, relay_in) = (dir.join("air"), dir.join("relay_in"));
        let (relay_out, gnd) = (dir.join("relay_out"), dir.join("ground"));
        let pairs = (pty_pair(&air, &relay_in), pty_pair(&relay_out, &gnd));
        let ready = dir.join("relay.ready");
        let relay = Killed(
            Command::new("python3")
                .arg(common::python_dir().join("mangle_relay.py"))
                .arg(&relay_in)
                .arg(&relay_out)
                .args(args)
                .arg("--ready")
                .arg(&ready)
                .stdout(Stdio::piped())
                .spawn()
                .unwrap(),
        );
        wait_for(Duration::from_secs(10), || ready.exists(), "the relay");
        Self {
            air,
            gnd,
            relay,
            _pairs: pairs,
        }
    }

    /// Stops the relay; its statistics.
    fn stop(&mut self) -> serde_json::Value {
        run_ok(
            Command::new("kill")
                .arg("-TERM")
                .arg(self.relay.0.id().to_string()),
        );
        let mut out = String::new();
        std::io::Read::read_to_string(self.relay.0.stdout.as_mut().unwrap(), &mut out).unwrap();
        serde_json::from_str(out.trim()).unwrap()
    }
}

/// `irfront-ground --serial gnd --csv csv` with `args`, its output piped.
fn ground_to_csv(gnd: &Path, csv: &Path, args: &[&str]) -> Killed {
    Killed(
        Command::new(ground_bin())
            .arg("--serial")
            .arg(gnd)
            .arg("--csv")
            .arg(csv)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    )
}

#[test]
fn csv_holds_exactly_what_was_sent_through_a_link_that_drops_and_corrupts_bytes() {
    if !common::peers_or_skip(&["socat", "python3"]) {
        return;
    }
    let dir = scratch("ground-mangled");
    let csv = dir.join("bursts.csv");
    // The receiver starts before its radio exists: it must wait for it, not give up.
    let ground = ground_to_csv(&dir.join("ground"), &csv, &[]);
    std::thread::sleep(Duration::from_millis(300));
    let mut radio = Radio::start(&dir, &["--every", "200", "--seed", "7", "--timeout", "60"]);
    assert_eq!(radio.gnd, dir.join("ground"));
    let mcap = dir.join("demo.mcap");
    common::demo(&mcap, 6, Some(&radio.air));
    let sent = sent(&mcap);
    assert_eq!(sent.len(), 6);
    std::thread::sleep(Duration::from_secs(1));
    let stats = radio.stop();
    for k in ["dropped", "flipped", "garbage"] {
        assert!(
            stats[k].as_u64().unwrap() > 0,
            "the link really mangled: {stats}"
        );
    }
    let text = std::fs::read_to_string(&csv).unwrap_or_default();
    let complete = assert_rows_are_what_was_sent(&text, &sent);
    let (_, rows) = csv_rows(&text);
    assert!(!rows.is_empty(), "no burst came through: {text}");
    assert!(rows.len() <= 6, "{text}");
    eprintln!(
        "{} of 6 bursts received ({complete} complete) through the mangling link {stats}",
        rows.len()
    );
    drop(ground);
}

fn send_group(dev: &Path, groups: &[&str], warns: &[&str], t0: u32) {
    let mut c = Command::new("python3");
    c.arg(common::python_dir().join("send_group.py")).arg(dev);
    for g in groups {
        c.arg("--group").arg(g);
    }
    for w in warns {
        c.arg("--warn").arg(w);
    }
    run_ok(c.args(["--time-boot-ms", &t0.to_string()]));
}

#[test]
fn warnings_are_highlighted_and_the_receiver_survives_a_link_drop() {
    if !common::peers_or_skip(&["socat", "tmux", "python3"]) {
        return;
    }
    let dir = scratch("ground-warn");
    let (air, gnd) = (dir.join("air"), dir.join("ground"));
    let socat = pty_pair(&air, &gnd);
    let csv = dir.join("bursts.csv");
    let tmux = Tmux::new("warn");
    run_ok(
        tmux.cmd()
            .args(["new-session", "-d", "-s", "g", "-x", "150", "-y", "40"])
            .arg(format!(
                "{} --serial {} --csv {}",
                ground_bin(),
                gnd.display(),
                csv.display()
            )),
    );
    let rows = || {
        std::fs::read_to_string(&csv)
            .map(|t| csv_rows(&t).1)
            .unwrap_or_default()
    };
    std::thread::sleep(Duration::from_millis(500));
    let warn = [
        "burst 9: CNR 1.5 too low, raise heating",
        "burst 9: wedges cut 40% of span, clean wing",
    ];
    send_group(&air, &["9,0.41,0.003,1.5,2,0.4"], &warn, 5000);
    wait_for(
        Duration::from_secs(10),
        || !rows().is_empty(),
        "burst 9 in the CSV",
    );
    let mut screen = String::new();
    wait_for(
        Duration::from_secs(5),
        || {
            let out = tmux
                .cmd()
                .args(["capture-pane", "-e", "-p", "-t", "g"])
                .output()
                .unwrap();
            screen = String::from_utf8_lossy(&out.stdout).into_owned();
            screen.contains("clean wing")
        },
        "the warning on screen",
    );
    let line = screen
        .lines()
        .find(|l| l.contains("0.4100") && l.contains("raise heating"))
        .unwrap_or_else(|| panic!("no burst row with its warning:\n{screen}"));
    assert!(line.contains("0.0030") && line.contains("1.5"), "{line}");
    assert!(
        line.contains("\u{1b}[33m") || line.contains("38;5;3m") || line.contains(";33m"),
        "the warned burst is highlighted (yellow): {line:?}"
    );
    // The radio goes away and comes back (same device path): the receiver reopens it.
    drop(socat);
    wait_for(Duration::from_secs(5), || !air.exists(), "socat gone");
    std::thread::sleep(Duration::from_millis(500));
    let _socat = pty_pair(&air, &gnd);
    wait_for(
        Duration::from_secs(10),
        || tmux.screen().contains("link UP"),
        "link UP again",
    );
    std::thread::sleep(Duration::from_millis(300));
    send_group(&air, &["10,0.38,0.002,7.25,0,0"], &[], 9000);
    wait_for(
        Duration::from_secs(10),
        || rows().len() >= 2,
        "burst 10 after the drop",
    );
    let r = rows();
    assert_eq!(r[0][..7], ["9", "0.41", "0.003", "1.5", "2", "0.4", "5000"]);
    assert_eq!(r[1][..7], ["10", "0.38", "0.002", "7.25", "0", "0", "9000"]);
    let s = tmux.screen();
    assert!(s.contains("1 drops") || s.contains("2 drops"), "{s}");
    run_ok(tmux.cmd().args(["send-keys", "-t", "g", "q"]));
    wait_for(Duration::from_secs(5), || !tmux.alive(), "quit on q");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn udp_receiver_records_a_burst_and_exits_after_bursts_n() {
    if !common::peers_or_skip(&["python3"]) {
        return;
    }
    let dir = scratch("ground-udp");
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let csv = dir.join("bursts.csv");
    let mut ground = Killed(
        Command::new(ground_bin())
            .args(["--udp", &format!("127.0.0.1:{port}"), "--bursts", "1"])
            .arg("--csv")
            .arg(&csv)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(300));
    send_group(
        Path::new(&format!("udpout:127.0.0.1:{port}")),
        &["4,0.3125,0.001,12.5,0,0.05"],
        &[],
        700,
    );
    wait_for(
        Duration::from_secs(10),
        || ground.0.try_wait().unwrap().is_some(),
        "irfront-ground to exit after --bursts 1",
    );
    let mut out = String::new();
    std::io::Read::read_to_string(ground.0.stdout.as_mut().unwrap(), &mut out).unwrap();
    assert!(
        out.contains("burst 4: x/c 0.3125"),
        "plain line without a terminal: {out}"
    );
    let (_, rows) = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(rows.len(), 1);
    assert_eq!(
        rows[0][..7],
        ["4", "0.3125", "0.001", "12.5", "0", "0.05", "700"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The MCAP files `irfront run` wrote into `dir`, one summary row list.
fn sent_in_dir(dir: &Path) -> Vec<Vec<String>> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort();
    files.iter().flat_map(|p| sent(p)).collect()
}

#[test]
fn bursts_lost_on_a_link_that_stays_up_are_asked_for_and_recorded_once() {
    if !common::peers_or_skip(&["socat", "python3"]) {
        return;
    }
    let dir = scratch("ground-resend");
    let (csv, mcap) = (dir.join("bursts.csv"), dir.join("mcap"));
    // The radio loses bursts 2 and 5 whole (both ports stay up: irfront's backlog never
    // sees an outage); what the ground writes goes back to the aircraft.
    let mut radio = Radio::start(&dir, &["--drop-bursts", "2,5", "--timeout", "90"]);
    let (air, gnd) = (radio.air.clone(), radio.gnd.clone());
    let bursts = 8;
    let ground = ground_to_csv(&gnd, &csv, &["--bursts", &bursts.to_string()]);
    let cfg = dir.join("flight.toml");
    std::fs::write(
        &cfg,
        format!(
            "[source]\nkind = \"sim\"\nbursts = {bursts}\nframes_per_burst = 5\nsensor_px = 256\npace = \"fast\"\n\
             [mcap]\ndir = \"{}\"\n[telemetry]\nserial = \"{}\"\nlinger_s = 6\n",
            mcap.display(),
            air.display()
        ),
    )
    .unwrap();
    let run = Command::new(common::irfront_bin())
        .args(["run", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // The ground exits once it has every burst.
    let mut ground = ground;
    let t = std::time::Instant::now();
    while ground.0.try_wait().unwrap().is_none() && t.elapsed() < Duration::from_secs(15) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let stats = radio.stop();
    assert_eq!(
        stats["groups_dropped"],
        serde_json::json!([2, 5]),
        "{stats}"
    );
    assert!(
        stats["back"].as_u64().unwrap() > 0,
        "the ground asked: {stats}"
    );

    let sent = sent_in_dir(&mcap);
    assert_eq!(sent.len(), bursts, "irfront closed every burst");
    let text = std::fs::read_to_string(&csv).unwrap_or_default();
    let complete = assert_rows_are_what_was_sent(&text, &sent);
    let (_, rows) = csv_rows(&text);
    let ids: Vec<i64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    let mut sorted = ids.clone();
    sorted.sort_unstable();
    assert_eq!(
        sorted,
        (0..bursts as i64).collect::<Vec<_>>(),
        "every burst once, the lost ones asked for again: {ids:?}\n{text}"
    );
    assert_eq!(complete, bursts, "{text}");
    for late in [2, 5] {
        let at = ids.iter().position(|&i| i == late).unwrap();
        assert!(
            ids[..at].iter().any(|&i| i > late),
            "burst {late} came late (asked for), not in its turn: {ids:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
