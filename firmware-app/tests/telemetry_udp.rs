//! Telemetry over UDP on loopback: heartbeats, REQUEST_MESSAGE answered, and with
//! signing on, unsigned commands rejected and counted while signed ones are answered.
#![allow(clippy::unwrap_used)]

use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use irfront::burst::CaptureControl;
use irfront::diagnostics::Stats;
use irfront::telemetry::frames::{MAX_FRAME, MavFramer};
use irfront::telemetry::{LinkSpec, Telemetry, TelemetryConfig};
use mavlink::dialects::common::{COMMAND_LONG_DATA, MavCmd, MavMessage, MavResult};
use mavlink::{MavlinkReader, Message};

fn request_status() -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: 262.0,
        target_system: 1,
        target_component: 100,
        ..Default::default()
    })
}

/// Reads messages from `sock` for `d`, returning their ids.
fn collect(sock: &UdpSocket, d: Duration) -> Vec<MavMessage> {
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let mut out = Vec::new();
    let t = Instant::now();
    let mut buf = [0u8; 2048];
    while t.elapsed() < d {
        if let Ok(n) = sock.recv(&mut buf) {
            let mut r = MavlinkReader::new(&buf[..n]);
            while let Ok((_, m)) = r.read_any_message::<MavMessage>() {
                out.push(m);
            }
        }
    }
    out
}

fn start(key: Option<[u8; 32]>) -> (Telemetry, UdpSocket, Arc<Stats>, std::net::SocketAddr) {
    let ground = UdpSocket::bind("127.0.0.1:0").unwrap();
    let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
    let air = probe.local_addr().unwrap();
    drop(probe); // free the port for the telemetry to bind
    let stats = Arc::new(Stats::default());
    let t = Telemetry::start(
        TelemetryConfig {
            link: LinkSpec::Udp {
                bind: air,
                remote: ground.local_addr().unwrap(),
            },
            system_id: 1,
            component_id: 100,
            signing_key: key,
            link_id: 1,
            command_mode: false,
            freestream_name: None,
            echo: false,
            warnings: Default::default(),
        },
        stats.clone(),
        CaptureControl::new(),
        Arc::new(AtomicU64::new(0)),
    )
    .unwrap();
    assert!(t.wait_connected(Duration::from_secs(2)));
    (t, ground, stats, air)
}

fn send(sock: &UdpSocket, to: std::net::SocketAddr, f: &mut MavFramer, m: &MavMessage) {
    let mut b = [0u8; MAX_FRAME];
    let n = f.encode(m, &mut b);
    sock.send_to(&b[..n], to).unwrap();
}

fn acked(msgs: &[MavMessage]) -> bool {
    msgs.iter().any(|m| {
        matches!(m, MavMessage::COMMAND_ACK(a)
            if a.command == MavCmd::MAV_CMD_REQUEST_MESSAGE && a.result == MavResult::MAV_RESULT_ACCEPTED)
    })
}

#[test]
fn heartbeat_and_request_message_unsigned() {
    let (_t, ground, _stats, air) = start(None);
    let mut gcs = MavFramer::new(255, 190, None, 0);
    send(&ground, air, &mut gcs, &request_status());
    let msgs = collect(&ground, Duration::from_millis(1300));
    assert!(msgs.iter().any(|m| m.message_id() == 0), "no HEARTBEAT");
    assert!(acked(&msgs), "no COMMAND_ACK");
    assert!(
        msgs.iter()
            .any(|m| matches!(m, MavMessage::CAMERA_CAPTURE_STATUS(_)))
    );
}

#[test]
fn signing_rejects_and_counts_unsigned_commands() {
    let key = [0x5a; 32];
    let (_t, ground, stats, air) = start(Some(key));
    let mut unsigned = MavFramer::new(255, 190, None, 0);
    send(&ground, air, &mut unsigned, &request_status());
    let msgs = collect(&ground, Duration::from_millis(400));
    assert!(!acked(&msgs), "an unsigned command was answered");
    assert_eq!(stats.mav_rejected.load(Ordering::Relaxed), 1);
    let mut signed = MavFramer::new(255, 190, Some(key), 1);
    send(&ground, air, &mut signed, &request_status());
    let msgs = collect(&ground, Duration::from_millis(600));
    assert!(acked(&msgs), "a signed command was not answered");
    assert_eq!(stats.mav_rejected.load(Ordering::Relaxed), 1);
}

fn request_burst(id: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: 251.0,
        param2: id,
        target_system: 1,
        target_component: 100,
        ..Default::default()
    })
}

/// `(name, value, time_boot_ms)` of the `NAMED_VALUE_FLOAT`s in `msgs`.
fn named(msgs: &[MavMessage]) -> Vec<(String, f32, u32)> {
    msgs.iter()
        .filter_map(|m| match m {
            MavMessage::NAMED_VALUE_FLOAT(n) => Some((
                String::from_utf8_lossy(n.name.as_slice())
                    .trim_end_matches('\0')
                    .to_string(),
                n.value,
                n.time_boot_ms,
            )),
            _ => None,
        })
        .collect()
}

#[test]
fn a_burst_the_ground_missed_is_sent_again_on_request() {
    use irfront::records::BurstRecord;
    use irfront::sink::RecordSink;
    let (t, ground, stats, air) = start(None);
    let grid = irfront_core::grid::Grid {
        x_min: 0.0,
        z_max: 0.0,
        pitch: 1.0,
        width: 4,
        height: 4,
    };
    let mut sink = t.sink();
    let mut rec = BurstRecord::new(&grid);
    for id in [3, 4] {
        rec.summary.burst = id;
        rec.summary.dominant_xc = 0.3 + id as f64 / 100.0;
        sink.burst(&rec).unwrap();
    }
    let first = named(&collect(&ground, Duration::from_millis(1300)));
    let stamp_of_3 = first
        .iter()
        .find(|(n, v, _)| n == "XTR_BURST" && *v == 3.0)
        .unwrap()
        .2;
    std::thread::sleep(Duration::from_millis(50));
    let mut gcs = MavFramer::new(255, 190, None, 0);
    send(&ground, air, &mut gcs, &request_burst(3.0));
    send(&ground, air, &mut gcs, &request_burst(99.0));
    let msgs = collect(&ground, Duration::from_millis(1300));
    assert!(acked(&msgs), "ACCEPTED for the burst kept");
    assert!(
        msgs.iter().any(|m| matches!(m, MavMessage::COMMAND_ACK(a)
            if a.result == MavResult::MAV_RESULT_FAILED)),
        "FAILED for the burst never closed"
    );
    let again = named(&msgs);
    let names: Vec<&str> = again.iter().map(|(n, _, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "XTR_BURST",
            "XTR_CNR",
            "XTR_WDG",
            "XTR_LOST",
            "XTR_UNC",
            "XTR_XC"
        ],
        "the whole group, once"
    );
    assert!(
        again.iter().all(|(_, _, t)| *t == stamp_of_3),
        "its first time_boot_ms"
    );
    assert_eq!(again[0].1, 3.0);
    assert_eq!(again[5].1, 0.33f32);
    // The heartbeat tells the newest burst closed (+1).
    assert!(
        msgs.iter()
            .any(|m| matches!(m, MavMessage::HEARTBEAT(h) if h.custom_mode == 5))
    );
    let d = stats.snapshot();
    assert_eq!((d.bursts_requested, d.bursts_request_unknown), (1, 1));
}
