//! The transports under MAVLink: a serial device (57600 baud by default) or UDP (bench).
//! Opening returns a reader and a writer half; the telemetry thread reopens with backoff
//! when either fails.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;

pub use irfront_wire::transport::{READ_TIMEOUT, is_timeout};
use irfront_wire::transport::{UdpReader, UdpWriter, open_serial};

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
        LinkSpec::Serial { path, baud } => open_serial(path, *baud),
        LinkSpec::Udp { bind, remote } => {
            let s = UdpSocket::bind(bind)?;
            s.set_read_timeout(Some(READ_TIMEOUT))?;
            let w = s.try_clone()?;
            Ok((
                Box::new(UdpReader::new(s, 2048)),
                Box::new(UdpWriter::new(w, *remote)),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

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
