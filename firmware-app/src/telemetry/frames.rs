//! MAVLink 2 frame building into caller-owned bytes (testable byte for byte), and the
//! messages irfront sends (FORMAT.md §4 and the camera protocol).

use mavlink::dialects::common::{
    CAMERA_CAPTURE_STATUS_DATA, CAMERA_IMAGE_CAPTURED_DATA, COMMAND_ACK_DATA, HEARTBEAT_DATA,
    MavAutopilot, MavBool, MavCmd, MavMessage, MavModeFlag, MavResult, MavSeverity, MavState,
    MavType, NAMED_VALUE_FLOAT_DATA, STATUSTEXT_DATA,
};
use mavlink::{MavHeader, MavlinkVersion};
use mavlink::{SigningConfig, SigningData};

/// Largest MAVLink 2 frame (header 10 + payload 255 + CRC 2 + signature 13).
pub const MAX_FRAME: usize = 280;

/// `MAV_COMP_ID_CAMERA`.
pub const COMP_ID_CAMERA: u8 = 100;

/// Builds MAVLink 2 frames from irfront's component, with sequence numbers and optional
/// signing.
pub struct MavFramer {
    system_id: u8,
    component_id: u8,
    seq: u8,
    signing: Option<SigningData>,
}

impl std::fmt::Debug for MavFramer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MavFramer")
            .field("system_id", &self.system_id)
            .field("component_id", &self.component_id)
            .field("signed", &self.signing.is_some())
            .finish()
    }
}

impl MavFramer {
    /// A framer for `(system_id, component_id)`; with `key`, outgoing frames are signed
    /// on `link_id`.
    pub fn new(system_id: u8, component_id: u8, key: Option<[u8; 32]>, link_id: u8) -> Self {
        Self {
            system_id,
            component_id,
            seq: 0,
            signing: key
                .map(|k| SigningData::from_config(SigningConfig::new(k, link_id, true, false))),
        }
    }

    /// Our system id.
    pub fn system_id(&self) -> u8 {
        self.system_id
    }

    /// Our component id.
    pub fn component_id(&self) -> u8 {
        self.component_id
    }

    /// Encodes `msg` as the next MAVLink 2 frame into `out`; returns its length.
    pub fn encode(&mut self, msg: &MavMessage, out: &mut [u8; MAX_FRAME]) -> usize {
        let header = MavHeader {
            system_id: self.system_id.into(),
            component_id: self.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let mut w: &mut [u8] = &mut out[..];
        let room = w.len();
        match mavlink::write_versioned_msg_signed(
            &mut w,
            MavlinkVersion::V2,
            header,
            msg,
            self.signing.as_ref(),
        ) {
            Ok(_) => room - w.len(),
            Err(_) => 0,
        }
    }
}

/// `HEARTBEAT` of an active camera component (`custom_mode` 0).
pub fn heartbeat() -> MavMessage {
    heartbeat_with(0)
}

/// `HEARTBEAT` whose `custom_mode` is the newest burst id closed plus one (0: none yet),
/// so that the ground can tell it missed the last bursts even when no newer one follows.
pub fn heartbeat_with(custom_mode: u32) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode,
        mavtype: MavType::MAV_TYPE_CAMERA,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// `NAMED_VALUE_FLOAT` (`name` up to 10 characters).
pub fn named_value_float(name: &str, value: f32, time_boot_ms: u32) -> MavMessage {
    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
        time_boot_ms,
        value,
        name: name.into(),
    })
}

/// `STATUSTEXT` (text cut to 50 bytes).
pub fn statustext(severity: MavSeverity, text: &str) -> MavMessage {
    let mut end = text.len().min(50);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: text[..end].into(),
    })
}

/// `COMMAND_ACK`.
pub fn command_ack(command: MavCmd, result: MavResult) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA { command, result })
}

/// `CAMERA_IMAGE_CAPTURED` for image `image_index` of the running capture.
pub fn camera_image_captured(time_boot_ms: u32, time_utc_us: u64, image_index: i32) -> MavMessage {
    MavMessage::CAMERA_IMAGE_CAPTURED(CAMERA_IMAGE_CAPTURED_DATA {
        time_utc: time_utc_us,
        time_boot_ms,
        q: [1.0, 0.0, 0.0, 0.0],
        image_index,
        camera_id: 0,
        capture_result: MavBool::MAV_BOOL_TRUE,
        ..Default::default()
    })
}

/// `CAMERA_CAPTURE_STATUS` (image_status 1 while capturing).
pub fn camera_capture_status(time_boot_ms: u32, capturing: bool) -> MavMessage {
    MavMessage::CAMERA_CAPTURE_STATUS(CAMERA_CAPTURE_STATUS_DATA {
        time_boot_ms,
        image_status: u8::from(capturing),
        available_capacity: f32::NAN,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames produced by pymavlink 2.4.50 (MAVLink 2, common dialect) for the same
    /// messages: `tests/python/golden_frames.py` prints them.
    const GOLDEN_HEARTBEAT: &str = "fd090000000164000000000000001e080004036188";
    const GOLDEN_XTR_XC: &str = "fd0e0000010164fb0000d2040000cdcccc3e5854525f58439c9d";

    fn hex(b: &[u8]) -> String {
        b.iter().map(|x| format!("{x:02x}")).collect()
    }

    #[test]
    fn heartbeat_and_named_value_match_pymavlink_byte_for_byte() {
        let mut f = MavFramer::new(1, COMP_ID_CAMERA, None, 0);
        let mut out = [0u8; MAX_FRAME];
        let n = f.encode(&heartbeat(), &mut out);
        assert_eq!(hex(&out[..n]), GOLDEN_HEARTBEAT);
        let n = f.encode(&named_value_float("XTR_XC", 0.4, 1234), &mut out);
        assert_eq!(hex(&out[..n]), GOLDEN_XTR_XC);
    }

    #[test]
    fn signed_frames_carry_a_signature() {
        let mut f = MavFramer::new(1, COMP_ID_CAMERA, Some([7; 32]), 1);
        let mut out = [0u8; MAX_FRAME];
        let n = f.encode(&heartbeat(), &mut out);
        assert_eq!(out[2] & 1, 1, "incompat flag MAVLINK_IFLAG_SIGNED");
        assert_eq!(n, 12 + 9 + 13);
    }

    #[test]
    fn statustext_is_cut_at_a_char_boundary() {
        let long = "é".repeat(40);
        match statustext(MavSeverity::MAV_SEVERITY_WARNING, &long) {
            MavMessage::STATUSTEXT(d) => assert!(d.text.to_str().is_ok()),
            _ => unreachable!(),
        }
    }
}
