//! The byte streams under MAVLink, for both ends of the link: a serial device
//! (telemetry radio, pty) and UDP datagrams read as a stream. The reopen-with-backoff
//! loops stay with their ends (the aircraft's link thread, the ground's reader thread):
//! they differ in what they do between attempts; the helpers they share are here.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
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

/// Datagrams as a byte stream (each datagram holds whole MAVLink frames).
#[derive(Debug)]
pub struct UdpReader {
    s: UdpSocket,
    buf: Vec<u8>,
    start: usize,
    end: usize,
}

impl UdpReader {
    /// Reads datagrams of up to `max_datagram` bytes from `s` (larger ones are cut).
    pub fn new(s: UdpSocket, max_datagram: usize) -> Self {
        Self {
            s,
            buf: vec![0; max_datagram],
            start: 0,
            end: 0,
        }
    }
}

impl Read for UdpReader {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        if self.start == self.end {
            let n = self.s.recv(&mut self.buf)?;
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
