//! The receiving end of the telemetry link: a serial device (telemetry radio) or a UDP
//! port, read on a thread of its own that parses MAVLink and reopens the link with
//! backoff whenever it fails (radio unplugged, pty gone). It never stops on bad bytes:
//! the `mavlink` parser skips garbage and frames with a bad CRC.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::Duration;

pub use irfront_wire::transport::READ_TIMEOUT;
use irfront_wire::transport::{
    PeerSlot, UdpReader, UdpReplyWriter, is_timeout, open_serial, sleep_unless,
};
use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{MavHeader, MavlinkReader};
const BACKOFF_MIN: Duration = Duration::from_millis(100);
const BACKOFF_MAX: Duration = Duration::from_secs(2);

/// Where the telemetry arrives.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkSpec {
    /// A serial device.
    Serial {
        /// Device path.
        path: PathBuf,
        /// Baud rate.
        baud: u32,
    },
    /// A UDP address to listen on.
    Udp(SocketAddr),
}

impl std::fmt::Display for LinkSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Serial { path, baud } => write!(f, "{} @ {baud} baud", path.display()),
            Self::Udp(a) => write!(f, "udp {a}"),
        }
    }
}

/// What the reader thread reports.
#[derive(Debug, Clone)]
pub enum LinkEvent {
    /// The link opened.
    Up,
    /// The link failed or could not be opened; it is retried.
    Down(String),
    /// A valid MAVLink message.
    Message(MavHeader, Box<MavMessage>),
}

/// The way back to the aircraft while the link is open (`None` while it is down): the
/// receiver writes its requests for missed bursts there.
pub type Uplink = Arc<Mutex<Option<Box<dyn Write + Send>>>>;

/// Opens the link: its reader, and a writer back to the aircraft (for UDP, to the
/// address the telemetry last came from).
pub fn open(spec: &LinkSpec) -> io::Result<(Box<dyn Read + Send>, Box<dyn Write + Send>)> {
    match spec {
        LinkSpec::Serial { path, baud } => open_serial(path, *baud),
        LinkSpec::Udp(addr) => {
            let s = UdpSocket::bind(addr)?;
            s.set_read_timeout(Some(READ_TIMEOUT))?;
            let peer = PeerSlot::default();
            let w = UdpReplyWriter::new(s.try_clone()?, peer.clone());
            Ok((Box::new(UdpReader::with_peer(s, 65_536, peer)), Box::new(w)))
        }
    }
}

/// Reads `spec` until `stop`, sending every event to `tx` and keeping `uplink` set to
/// the open link's writer; returns when `stop` is set or the receiver is gone.
pub fn run(spec: &LinkSpec, stop: &Arc<AtomicBool>, tx: &Sender<LinkEvent>, uplink: &Uplink) {
    let set = |w: Option<Box<dyn Write + Send>>| {
        *uplink.lock().unwrap_or_else(|p| p.into_inner()) = w;
    };
    let mut backoff = BACKOFF_MIN;
    let mut last_down: Option<String> = None;
    while !stop.load(Ordering::Relaxed) {
        let (port, back) = match open(spec) {
            Ok(p) => p,
            Err(e) => {
                let why = format!("{spec}: {e}");
                if last_down.as_deref() != Some(&why) {
                    if tx.send(LinkEvent::Down(why.clone())).is_err() {
                        return;
                    }
                    last_down = Some(why);
                }
                sleep_unless(stop, backoff);
                backoff = (backoff * 2).min(BACKOFF_MAX);
                continue;
            }
        };
        backoff = BACKOFF_MIN;
        last_down = None;
        set(Some(back));
        if tx.send(LinkEvent::Up).is_err() {
            return;
        }
        let mut rd = MavlinkReader::new(port);
        let why = loop {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            match rd.read_any_message::<MavMessage>() {
                Ok((h, m)) => {
                    if tx.send(LinkEvent::Message(h, Box::new(m))).is_err() {
                        return;
                    }
                }
                Err(MessageReadError::Io(e)) if is_timeout(&e) => {}
                Err(MessageReadError::Io(e)) => break format!("{spec}: {e}"),
                Err(MessageReadError::Parse(_)) => {}
            }
        };
        set(None);
        if tx.send(LinkEvent::Down(why)).is_err() {
            return;
        }
        sleep_unless(stop, backoff);
    }
}
