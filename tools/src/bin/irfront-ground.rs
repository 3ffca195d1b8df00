//! `irfront-ground`: the ground crew's live receiver (FORMAT.md §3–4).
//!
//! ```text
//! irfront-ground (--serial DEVICE [--baud N] | --udp ADDR:PORT) [--csv OUT.csv] [--bursts N]
//! ```
//!
//! Shows the latest bursts (dominant x/c ± uncertainty, CNR, wedges, span lost, age,
//! warnings) and the link's health in the terminal, and appends one CSV row per burst.
//! Without a terminal on stdout it prints one line per burst instead. Bursts missed on
//! the link are asked for again (`MAV_CMD_REQUEST_MESSAGE`, see
//! `irfront_tools::ground::resend`) and recorded once, when they come.

use std::io::IsTerminal;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use irfront_tools::ground::ask::Asker;
use irfront_tools::ground::csv::BurstCsv;
use irfront_tools::ground::link::{self, LinkEvent, LinkSpec};
use irfront_tools::ground::state::{GroundState, Received};
use irfront_tools::ground::ui::{self, HEARTBEAT_STALE, ViewInfo};
use std::sync::Arc;

/// The ground crew's live receiver of irfront telemetry.
#[derive(Debug, Parser)]
#[command(name = "irfront-ground", version, about)]
#[command(group(clap::ArgGroup::new("link").required(true).args(["serial", "udp"])))]
struct Args {
    /// Serial device of the telemetry radio.
    #[arg(long)]
    serial: Option<PathBuf>,
    /// Baud rate of `--serial`.
    #[arg(long, default_value_t = 57600)]
    baud: u32,
    /// UDP address to listen on (e.g. 0.0.0.0:14550).
    #[arg(long)]
    udp: Option<SocketAddr>,
    /// Append one row per burst to this CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Exit after this many bursts.
    #[arg(long)]
    bursts: Option<u64>,
}

/// How often the view is redrawn.
const FRAME: Duration = Duration::from_millis(250);
/// How often missed bursts are asked for.
const ASK_EVERY: Duration = Duration::from_millis(500);

/// Asks the processor for the bursts due (only while the link is up and the processor
/// beats: a request into a dead link would spend a try for nothing).
fn ask_missed(st: &mut GroundState, uplink: &link::Uplink, asker: &mut Asker) {
    let now = Instant::now();
    let beating = st
        .last_heartbeat
        .is_some_and(|t| now.duration_since(t) < HEARTBEAT_STALE);
    let Some(target) = st.processor.filter(|_| beating) else {
        return;
    };
    let mut up = uplink.lock().unwrap_or_else(|p| p.into_inner());
    let Some(w) = up.as_mut() else {
        return;
    };
    for id in st.resend.due(now) {
        if asker.ask(w.as_mut(), target, id).is_err() {
            return; // the reader thread sees the link fail and reopens it
        }
    }
}

fn plain_line(r: &Received) -> String {
    let b = &r.row;
    let f = |v: Option<f32>| v.map_or("lost".to_string(), |v| format!("{v}"));
    let mut s = format!(
        "burst {}: x/c {:.4} ± {} CNR {} wedges {} span lost {} (time_boot_ms {})",
        b.burst,
        b.dominant_xc,
        f(b.uncertainty_xc),
        f(b.cnr),
        f(b.wedges),
        f(b.span_lost),
        b.time_boot_ms
    );
    if r.late {
        s.push_str(" (late)");
    }
    for w in &r.warnings {
        s.push_str(&format!(" WARNING: {w}"));
    }
    s
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let spec = match (&args.serial, args.udp) {
        (Some(p), _) => LinkSpec::Serial {
            path: p.clone(),
            baud: args.baud,
        },
        (None, Some(a)) => LinkSpec::Udp(a),
        (None, None) => anyhow::bail!("give --serial DEVICE or --udp ADDR:PORT"),
    };
    let mut csv = match &args.csv {
        Some(p) => Some(BurstCsv::open(p).with_context(|| format!("opening {}", p.display()))?),
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let uplink = link::Uplink::default();
    let reader = {
        let (spec, stop, up) = (spec.clone(), stop.clone(), uplink.clone());
        std::thread::Builder::new()
            .name("irfront-ground-link".into())
            .spawn(move || link::run(&spec, &stop, &tx, &up))
            .context("starting the link thread")?
    };
    let info = ViewInfo {
        link: spec.to_string(),
        csv: args.csv.as_ref().map(|p| p.display().to_string()),
    };
    let tty = std::io::stdout().is_terminal();
    let mut term = if tty { Some(ratatui::init()) } else { None };
    let mut st = GroundState::new();
    let mut last_draw = Instant::now() - FRAME;
    let (mut asker, mut last_ask) = (Asker::default(), Instant::now());
    let result = (|| -> anyhow::Result<()> {
        loop {
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(ev) => {
                    let down = match &ev {
                        LinkEvent::Down(why) => Some(why.clone()),
                        _ => None,
                    };
                    if let Some(r) = st.on_event(ev) {
                        if let Some(c) = csv.as_mut() {
                            c.append(&r.row, r.unix_s)
                                .with_context(|| format!("writing {}", c.path().display()))?;
                        }
                        if term.is_none() {
                            println!("{}", plain_line(&r));
                        }
                    }
                    if let (None, Some(why)) = (&term, down) {
                        eprintln!("irfront-ground: link down: {why}; retrying");
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => anyhow::bail!("the link thread ended"),
            }
            if last_ask.elapsed() >= ASK_EVERY {
                ask_missed(&mut st, &uplink, &mut asker);
                last_ask = Instant::now();
            }
            if let Some(t) = term.as_mut() {
                while event::poll(Duration::ZERO)? {
                    if let Event::Key(k) = event::read()? {
                        let ctrl_c = k.code == KeyCode::Char('c')
                            && k.modifiers.contains(KeyModifiers::CONTROL);
                        if k.kind == KeyEventKind::Press
                            && (matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) || ctrl_c)
                        {
                            return Ok(());
                        }
                    }
                }
                if last_draw.elapsed() >= FRAME {
                    t.draw(|f| ui::draw(f, &st, &info))?;
                    last_draw = Instant::now();
                }
            }
            if args.bursts.is_some_and(|n| st.bursts_total >= n) {
                return Ok(());
            }
        }
    })();
    if term.take().is_some() {
        ratatui::restore();
    }
    stop.store(true, Ordering::Relaxed);
    let _ = reader.join();
    result
}
