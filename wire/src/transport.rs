//! The byte streams under MAVLink, for both ends of the link: a serial device
//! (telemetry radio, pty) and UDP datagrams read as a stream. The reopen-with-backoff
//! loops stay with their ends (the aircraft's link thread, the ground's reader thread):
//! they differ in what they do between attempts; the helpers they share are here.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Read timeout on either transport (how often a reader thread looks up from the link).
pub const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// The reader and the writer half of a serial device opened with [`READ_TIMEOUT`].
pub type SerialHalves = (Box<dyn Read + Send>, Box<dyn Write + Send>);

/// Opens a serial device at `baud` with [`READ_TIMEOUT`]: its reader and a second
/// handle for writing.
pub fn open_serial(path: &Path, baud: u32) -> io::Result<SerialHalves> {
    let port = serialport::new(path.to_string_lossy(), baud)
        .timeout(READ_TIMEOUT)
        .open_native()
        .map_err(io::Error::other)?;
    let w = port.try_clone_native().map_err(io::Error::other)?;
    Ok((Box::new(port), Box::new(w)))
}

/// The address datagrams last came from, shared by a [`UdpReader`] that records it and
/// a [`UdpReplyWriter`] that answers there.
pub type PeerSlot = Arc<Mutex<Option<SocketAddr>>>;

/// Datagrams as a byte stream (each datagram holds whole MAVLink frames).
#[derive(Debug)]
pub struct UdpReader {
    s: UdpSocket,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    peer: Option<PeerSlot>,
}

impl UdpReader {
    /// Reads datagrams of up to `max_datagram` bytes from `s` (larger ones are cut).
    pub fn new(s: UdpSocket, max_datagram: usize) -> Self {
        Self {
            s,
            buf: vec![0; max_datagram],
            start: 0,
            end: 0,
            peer: None,
        }
    }

    /// As [`UdpReader::new`], recording each datagram's sender in `peer`.
    pub fn with_peer(s: UdpSocket, max_datagram: usize, peer: PeerSlot) -> Self {
        Self {
            peer: Some(peer),
            ..Self::new(s, max_datagram)
        }
    }
}

impl Read for UdpReader {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        if self.start == self.end {
            let n = match &self.peer {
                None => self.s.recv(&mut self.buf)?,
                Some(slot) => {
                    let (n, from) = self.s.recv_from(&mut self.buf)?;
                    *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(from);
                    n
                }
            };
            self.start = 0;
            self.end = n;
        }
        let n = out.len().min(self.end - self.start);
        out[..n].copy_from_slice(&self.buf[self.start..self.start + n]);
        self.start += n;
        Ok(n)
    }
}

/// One datagram per write (one MAVLink frame per datagram) to a fixed peer.
#[derive(Debug)]
pub struct UdpWriter {
    s: UdpSocket,
    remote: SocketAddr,
}

impl UdpWriter {
    /// Sends through `s` to `remote`.
    pub fn new(s: UdpSocket, remote: SocketAddr) -> Self {
        Self { s, remote }
    }
}

impl Write for UdpWriter {
    fn write(&mut self, b: &[u8]) -> io::Result<usize> {
        self.s.send_to(b, self.remote)
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// One datagram per write to the address a [`UdpReader::with_peer`] last heard from;
/// while nobody has been heard, writes are dropped (and reported written).
#[derive(Debug)]
pub struct UdpReplyWriter {
    s: UdpSocket,
    peer: PeerSlot,
}

impl UdpReplyWriter {
    /// Sends through `s` to whoever `peer` names.
    pub fn new(s: UdpSocket, peer: PeerSlot) -> Self {
        Self { s, peer }
    }
}

impl Write for UdpReplyWriter {
    fn write(&mut self, b: &[u8]) -> io::Result<usize> {
        let to = *self.peer.lock().unwrap_or_else(|p| p.into_inner());
        match to {
            Some(a) => self.s.send_to(b, a),
            None => Ok(b.len()),
        }
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// True for the errors a read timeout produces.
pub fn is_timeout(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
    )
}

/// Sleeps `d`, or less if `stop` is set meanwhile (checked every 20 ms).
pub fn sleep_unless(stop: &AtomicBool, d: Duration) {
    let t = Instant::now();
    while t.elapsed() < d && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn udp_datagrams_read_as_a_stream_on_loopback() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut w = UdpWriter::new(tx, rx.local_addr().unwrap());
        w.write_all(b"hello").unwrap();
        w.write_all(b"world").unwrap();
        let mut r = UdpReader::new(rx, 2048);
        let mut b = [0u8; 3];
        let mut got = Vec::new();
        while got.len() < 10 {
            let n = r.read(&mut b).unwrap();
            got.extend_from_slice(&b[..n]);
        }
        assert_eq!(got, b"helloworld");
    }

    #[test]
    fn a_reply_goes_to_whoever_last_sent() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let peer = PeerSlot::default();
        let mut back = UdpReplyWriter::new(rx.try_clone().unwrap(), peer.clone());
        back.write_all(b"nobody yet").unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        tx.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        tx.send_to(b"hi", rx.local_addr().unwrap()).unwrap();
        let mut r = UdpReader::with_peer(rx, 2048, peer);
        let mut b = [0u8; 8];
        assert_eq!(r.read(&mut b).unwrap(), 2);
        back.write_all(b"ask").unwrap();
        let n = tx.recv(&mut b).unwrap();
        assert_eq!(&b[..n], b"ask");
    }

    #[test]
    fn missing_serial_device_is_an_error_not_a_panic() {
        assert!(open_serial(Path::new("/nonexistent/tty"), 57600).is_err());
    }

    #[test]
    fn sleep_returns_early_on_stop() {
        let stop = AtomicBool::new(true);
        let t = Instant::now();
        sleep_unless(&stop, Duration::from_secs(5));
        assert!(t.elapsed() < Duration::from_secs(1));
    }
}
