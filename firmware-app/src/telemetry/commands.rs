//! What irfront does with an incoming message: pure logic (no I/O) returning the
//! replies, so that tests can drive it directly.

use mavlink::dialects::common::{MavCmd, MavMessage, MavResult};

use super::{frames, history};
use crate::burst::CaptureControl;

/// Message ids answerable through `MAV_CMD_REQUEST_MESSAGE`.
pub const HEARTBEAT_ID: u32 = 0;
/// `CAMERA_CAPTURE_STATUS` id.
pub const CAMERA_CAPTURE_STATUS_ID: u32 = 262;
/// `NAMED_VALUE_FLOAT` id: requested with `param2` = a burst id, it asks for that
/// burst's group again (the ground missed it).
pub const NAMED_VALUE_FLOAT_ID: u32 = 251;

/// Up to three replies to one message.
pub type Replies = heapless::Vec<MavMessage, 3>;

/// The state commands act on.
#[derive(Debug)]
pub struct CommandContext<'a> {
    /// Our system id.
    pub system_id: u8,
    /// Our component id.
    pub component_id: u8,
    /// True when bursts are delimited by capture commands.
    pub command_mode: bool,
    /// The capture control the acquisition thread reads.
    pub capture: &'a CaptureControl,
    /// ms since boot.
    pub time_boot_ms: u32,
    /// Name of a `NAMED_VALUE_FLOAT` carrying the freestream temperature (°C), if any.
    pub freestream_name: Option<&'a str>,
    /// The heartbeat's `custom_mode`: the newest burst id closed plus one (0: none yet).
    pub heartbeat_mode: u32,
}

/// The effect of one message besides its replies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Effect {
    /// Nothing.
    None,
    /// A new freestream temperature, °C.
    Freestream(f64),
    /// The ground asks for the group of this burst again; the caller acks it
    /// (`ACCEPTED` and the group if kept, `FAILED` if not) — the history is not here.
    Resend(u32),
}

fn addressed_to_us(ctx: &CommandContext<'_>, sys: u8, comp: u8) -> bool {
    (sys == 0 || sys == ctx.system_id) && (comp == 0 || comp == ctx.component_id)
}

/// Handles one accepted incoming message.
pub fn handle(ctx: &CommandContext<'_>, msg: &MavMessage) -> (Replies, Effect) {
    let mut out = Replies::new();
    let mut effect = Effect::None;
    match msg {
        MavMessage::COMMAND_LONG(c)
            if addressed_to_us(ctx, c.target_system, c.target_component) =>
        {
            let ack = |r| frames::command_ack(c.command, r);
            match c.command {
                MavCmd::MAV_CMD_IMAGE_START_CAPTURE => {
                    if ctx.command_mode {
                        let total = if c.param3.is_finite() && c.param3 > 0.0 {
                            c.param3 as u64
                        } else {
                            0
                        };
                        ctx.capture.start(total);
                        let _ = out.push(ack(MavResult::MAV_RESULT_ACCEPTED));
                        let _ = out.push(frames::camera_capture_status(ctx.time_boot_ms, true));
                    } else {
                        let _ = out.push(ack(MavResult::MAV_RESULT_DENIED));
                    }
                }
                MavCmd::MAV_CMD_IMAGE_STOP_CAPTURE => {
                    ctx.capture.stop();
                    let _ = out.push(ack(MavResult::MAV_RESULT_ACCEPTED));
                    let _ = out.push(frames::camera_capture_status(ctx.time_boot_ms, false));
                }
                MavCmd::MAV_CMD_REQUEST_MESSAGE => match c.param1 as u32 {
                    HEARTBEAT_ID => {
                        let _ = out.push(ack(MavResult::MAV_RESULT_ACCEPTED));
                        let _ = out.push(frames::heartbeat_with(ctx.heartbeat_mode));
                    }
                    NAMED_VALUE_FLOAT_ID => match history::whole_id(c.param2) {
                        Some(id) => effect = Effect::Resend(id),
                        None => {
                            let _ = out.push(ack(MavResult::MAV_RESULT_DENIED));
                        }
                    },
                    CAMERA_CAPTURE_STATUS_ID => {
                        let _ = out.push(ack(MavResult::MAV_RESULT_ACCEPTED));
                        let _ = out.push(frames::camera_capture_status(
                            ctx.time_boot_ms,
                            ctx.capture.is_active(),
                        ));
                    }
                    _ => {
                        let _ = out.push(ack(MavResult::MAV_RESULT_UNSUPPORTED));
                    }
                },
                _ => {
                    let _ = out.push(ack(MavResult::MAV_RESULT_UNSUPPORTED));
                }
            }
        }
        MavMessage::NAMED_VALUE_FLOAT(n) => {
            if let (Some(want), Ok(name)) = (ctx.freestream_name, n.name.to_str())
                && name == want
                && n.value.is_finite()
            {
                effect = Effect::Freestream(n.value as f64);
            }
        }
        _ => {}
    }
    (out, effect)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::COMMAND_LONG_DATA;

    fn cmd(command: MavCmd, p1: f32, p3: f32, comp: u8) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command,
            param1: p1,
            param3: p3,
            target_system: 1,
            target_component: comp,
            ..Default::default()
        })
    }

    fn ctx(c: &CaptureControl, command_mode: bool) -> CommandContext<'_> {
        CommandContext {
            system_id: 1,
            component_id: 100,
            command_mode,
            capture: c,
            time_boot_ms: 5,
            freestream_name: Some("OAT"),
            heartbeat_mode: 8,
        }
    }

    #[test]
    fn start_capture_is_acked_and_arms_the_capture() {
        let c = CaptureControl::default();
        let (r, _) = handle(
            &ctx(&c, true),
            &cmd(MavCmd::MAV_CMD_IMAGE_START_CAPTURE, 0.0, 5.0, 100),
        );
        assert!(
            matches!(&r[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED)
        );
        assert!(c.is_active());
        let (r, _) = handle(
            &ctx(&c, false),
            &cmd(MavCmd::MAV_CMD_IMAGE_START_CAPTURE, 0.0, 5.0, 0),
        );
        assert!(
            matches!(&r[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_DENIED)
        );
    }

    #[test]
    fn other_components_and_unknown_commands() {
        let c = CaptureControl::default();
        let (r, _) = handle(
            &ctx(&c, true),
            &cmd(MavCmd::MAV_CMD_IMAGE_START_CAPTURE, 0.0, 5.0, 1),
        );
        assert!(r.is_empty());
        let (r, _) = handle(
            &ctx(&c, true),
            &cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, 262.0, 0.0, 100),
        );
        assert!(matches!(&r[1], MavMessage::CAMERA_CAPTURE_STATUS(_)));
        let (r, _) = handle(
            &ctx(&c, true),
            &cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, 9999.0, 0.0, 100),
        );
        assert!(
            matches!(&r[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_UNSUPPORTED)
        );
    }

    #[test]
    fn a_burst_asked_for_again_is_an_effect_and_a_bad_id_is_denied() {
        let c = CaptureControl::default();
        let mut m = cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, 251.0, 0.0, 100);
        if let MavMessage::COMMAND_LONG(d) = &mut m {
            d.param2 = 7.0;
        }
        let (r, e) = handle(&ctx(&c, false), &m);
        assert!(r.is_empty(), "acked by the caller, who has the history");
        assert_eq!(e, Effect::Resend(7));
        for bad in [-1.0, 2.5, f32::NAN, 1e9] {
            if let MavMessage::COMMAND_LONG(d) = &mut m {
                d.param2 = bad;
            }
            let (r, e) = handle(&ctx(&c, false), &m);
            assert_eq!(e, Effect::None, "{bad}");
            assert!(
                matches!(&r[0], MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_DENIED)
            );
        }
        let (r, _) = handle(
            &ctx(&c, false),
            &cmd(MavCmd::MAV_CMD_REQUEST_MESSAGE, 0.0, 0.0, 100),
        );
        assert!(matches!(&r[1], MavMessage::HEARTBEAT(h) if h.custom_mode == 8));
    }

    #[test]
    fn freestream_from_named_value() {
        let c = CaptureControl::default();
        let (_, e) = handle(&ctx(&c, true), &frames::named_value_float("OAT", -21.5, 0));
        assert_eq!(e, Effect::Freestream(-21.5));
    }
}
