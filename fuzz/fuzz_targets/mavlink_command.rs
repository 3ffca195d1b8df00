//! The MAVLink command handler behind the telemetry link: any byte stream read as
//! MAVLink 1/2 frames, every parsed message handed to `commands::handle` in command
//! mode (capture start/stop, message requests, freestream values). Replies must fit a
//! frame; capture state must stay consistent.
#![no_main]

use irfront::burst::CaptureControl;
use irfront::telemetry::commands::{CommandContext, Effect, handle};
use irfront::telemetry::frames::{MAX_FRAME, MavFramer};
use libfuzzer_sys::fuzz_target;
use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkMessageRaw, MavlinkReader, MavlinkVersion, Message as _};

fuzz_target!(|data: &[u8]| {
    let capture = CaptureControl::new();
    let mut framer = MavFramer::new(1, 100, None, 0);
    let mut rd = MavlinkReader::new(data);
    for _ in 0..64 {
        let Ok(raw) = rd.read_any_raw_message::<MavMessage>() else {
            break;
        };
        let (version, id, payload) = match &raw {
            MAVLinkMessageRaw::V1(m) => {
                (MavlinkVersion::V1, u32::from(m.message_id()), m.payload())
            }
            MAVLinkMessageRaw::V2(m) => (MavlinkVersion::V2, m.message_id(), m.payload()),
        };
        let Ok(msg) = MavMessage::parse(version, id, payload) else {
            continue;
        };
        let ctx = CommandContext {
            system_id: 1,
            component_id: 100,
            command_mode: true,
            capture: &capture,
            time_boot_ms: 1234,
            freestream_name: Some("OAT"),
            heartbeat_mode: 7,
        };
        let (replies, effect) = handle(&ctx, &msg);
        for r in &replies {
            let mut buf = [0u8; MAX_FRAME];
            let n = framer.encode(r, &mut buf);
            assert!(n <= MAX_FRAME);
        }
        match effect {
            Effect::Freestream(v) => assert!(v.is_finite()),
            Effect::Resend(id) => assert!(id <= 16_777_216),
            Effect::None => {}
        }
    }
});
