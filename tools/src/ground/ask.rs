//! The receiver's one uplink message: `MAV_CMD_REQUEST_MESSAGE` for `NAMED_VALUE_FLOAT`
//! (`param1` 251) with `param2` the burst id, which irfront answers with that burst's
//! group again ([`super::resend`] decides which ids). Sent as MAVLink 2 from a ground
//! station's ids (system 255, component 190).

use std::io::{self, Write};

use mavlink::MavHeader;
use mavlink::dialects::common::{COMMAND_LONG_DATA, MavCmd, MavMessage};

/// `NAMED_VALUE_FLOAT`'s message id.
pub const NAMED_VALUE_FLOAT_ID: f32 = 251.0;
/// Our system id (a ground station's).
pub const GROUND_SYSTEM: u8 = 255;
/// Our component id (`MAV_COMP_ID_MISSIONPLANNER`).
pub const GROUND_COMPONENT: u8 = 190;

/// The request for burst `id`'s group, to the processor `target` (system, component).
pub fn request(target: (u8, u8), id: i64) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: NAMED_VALUE_FLOAT_ID,
        param2: id as f32,
        target_system: target.0,
        target_component: target.1,
        ..Default::default()
    })
}

/// Writes requests, numbering them.
#[derive(Debug, Default)]
pub struct Asker {
    seq: u8,
}

impl Asker {
    /// Writes the request for burst `id` to `w`.
    pub fn ask<W: Write + ?Sized>(
        &mut self,
        w: &mut W,
        target: (u8, u8),
        id: i64,
    ) -> io::Result<()> {
        let h = MavHeader {
            system_id: u32::from(GROUND_SYSTEM),
            component_id: GROUND_COMPONENT,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        // One buffer, one write: a frame never goes out in pieces.
        let mut frame = Vec::with_capacity(64);
        mavlink::write_v2_msg(&mut frame, h, &request(target, id))
            .map_err(|e| io::Error::other(e.to_string()))?;
        w.write_all(&frame)?;
        w.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::MavlinkReader;

    #[test]
    fn a_request_reads_back_as_irfront_expects_it() {
        let mut buf = Vec::new();
        let mut a = Asker::default();
        a.ask(&mut buf, (1, 100), 41).unwrap();
        a.ask(&mut buf, (1, 100), 42).unwrap();
        let mut r = MavlinkReader::new(&buf[..]);
        for (seq, id) in [(0, 41.0), (1, 42.0)] {
            let (h, m) = r.read_any_message::<MavMessage>().unwrap();
            assert_eq!((h.system_id, h.component_id, h.sequence), (255, 190, seq));
            let MavMessage::COMMAND_LONG(c) = m else {
                panic!("{m:?}")
            };
            assert_eq!(c.command, MavCmd::MAV_CMD_REQUEST_MESSAGE);
            assert_eq!((c.param1, c.param2, c.target_component), (251.0, id, 100));
        }
    }
}
