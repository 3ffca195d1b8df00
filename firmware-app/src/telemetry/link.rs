//! The transports under MAVLink: a serial device (57600 baud by default) or UDP (bench).
//! Opening returns a reader and a writer half; the telemetry thread reopens with backoff
//! when either fails.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::time::Duration;

/// Read timeout on either transport (the telemetry loop's tick).
pub const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// Where telemetry goes.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkSpec {
    /// A serial device.
    Serial {
        /// Device path, e.g. `/dev/ttyS1`.
        path: PathBuf,
        /// Baud rate.
        baud: u32,
    },
    /// UDP (bench alternative): bind locally, send to `remote`.
    Udp {
        /// Local address.
        bind: SocketAddr,
        /// Ground station address.
        remote: SocketAddr,
    },
}

impl std::fmt::Display for LinkSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Serial { path, baud } => write!(f, "{} @ {baud} baud", path.display()),
            Self::Udp { bind, remote } => write!(f, "udp {bind} -> {remote}"),
        }
    }
}

/// The two halves of an open link.
pub type Halves = (Box<dyn Read + Send>, Box<dyn Write + Send>);

/// Opens the link.
pub fn open(spec: &LinkSpec) -> io::Result<Halves> {
    match spec {
        LinkSpec::Serial { path, baud } => {
            let port = serialport::new(path.to_string_lossy(), *baud)
                .timeout(READ_TIMEOUT)
                .open_native()
                .map_err(io::Error::other)?;
            let w = port.try_clone_native().map_err(io::Error::other)?;
            Ok((Box::new(port), Box::new(w)))
        }
        LinkSpec::Udp { bind, remote } => {
            let s = UdpSocket::bind(bind)?;
            s.set_read_timeout(Some(READ_TIMEOUT))?;
            let w = s.try_clone()?;
            Ok((
                Box::new(UdpReader {
                    s,
                    buf: vec![0; 2048],
                    start: 0,
                    end: 0,
                }),
                Box::new(UdpWriter {
                    s: w,
                    remote: *remote,
                }),
            ))
        }
    }
}

/// Datagrams as a byte stream (each datagram holds whole MAVLink frames).
struct UdpReader {
    s: UdpSocket,
    buf: Vec<u8>,
    start: usize,
    end: usize,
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

/// One datagram per write (one MAVLink frame per datagram).
struct UdpWriter {
    s: UdpSocket,
    remote: SocketAddr,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn udp_round_trip_on_loopback() {
        let peer = UdpSocket::bind("127.0.0.1:0").unwrap();
        peer.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let spec = LinkSpec::Udp {
            bind: "127.0.0.1:0".parse().unwrap(),
            remote: peer.local_addr().unwrap(),
        };
        let (_r, mut w) = open(&spec).unwrap();
        w.write_all(b"hello").unwrap();
        let mut b = [0u8; 16];
        let (n, _) = peer.recv_from(&mut b).unwrap();
        assert_eq!(&b[..n], b"hello");
    }

    #[test]
    fn missing_serial_device_is_an_error_not_a_panic() {
        let spec = LinkSpec::Serial {
            path: "/nonexistent/tty".into(),
            baud: 57600,
        };
        assert!(open(&spec).is_err());
    }
}
