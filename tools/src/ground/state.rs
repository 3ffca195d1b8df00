//! What the receiver knows: the latest bursts, the crew's warnings and the link's
//! health (heartbeat age, packets lost from the MAVLink sequence numbers).

use std::collections::{HashMap, VecDeque};
use std::time::Instant;

use mavlink::MavHeader;
use mavlink::dialects::common::{MavMessage, MavType};

use super::group::{BurstRow, GroupAssembler};
use super::link::LinkEvent;
use super::resend::{Arrival, Resend};

/// Bursts kept for the view.
pub const KEEP_BURSTS: usize = 200;
/// Warnings kept for the view.
pub const KEEP_WARNINGS: usize = 50;

/// A received burst and when it arrived.
#[derive(Debug, Clone)]
pub struct Received {
    /// The numbers.
    pub row: BurstRow,
    /// Arrival (for the age column).
    pub at: Instant,
    /// Arrival, Unix seconds.
    pub unix_s: f64,
    /// STATUSTEXT warnings that followed this burst.
    pub warnings: Vec<String>,
    /// It arrived after newer bursts (asked for again, or from the aircraft's backlog).
    pub late: bool,
}

/// A `STATUSTEXT` received.
#[derive(Debug, Clone)]
pub struct Warning {
    /// MAVLink severity (0 emergency … 7 debug).
    pub severity: u8,
    /// The text.
    pub text: String,
    /// Arrival.
    pub at: Instant,
}

/// Sequence gaps at least this large are taken for a restarted sender, not losses.
pub const SEQ_RESET_GAP: u8 = 128;

/// Per-source sequence tracking.
#[derive(Debug, Default, Clone, Copy)]
struct Seq {
    last: u8,
}

/// The receiver's state.
#[derive(Debug)]
pub struct GroundState {
    /// Latest bursts, newest last.
    pub bursts: VecDeque<Received>,
    /// Latest warnings, newest last.
    pub warnings: VecDeque<Warning>,
    /// Bursts received in all.
    pub bursts_total: u64,
    /// Last heartbeat from the processor (`MAV_TYPE_CAMERA`).
    pub last_heartbeat: Option<Instant>,
    /// Valid messages received.
    pub received: u64,
    /// Messages missing from the sequence numbers (lost or corrupted on the link; a
    /// jump of [`SEQ_RESET_GAP`] or more is a restarted sender and not counted).
    pub lost: u64,
    /// Link up?
    pub link_up: bool,
    /// Last link failure, in words.
    pub link_error: Option<String>,
    /// Link drops seen.
    pub link_drops: u64,
    /// The group assembler.
    pub groups: GroupAssembler,
    /// The bursts missed and asked for again.
    pub resend: Resend,
    /// System and component id of the processor (from its heartbeat): where requests go.
    pub processor: Option<(u8, u8)>,
    seqs: HashMap<(u32, u8), Seq>,
    started: Instant,
}

impl Default for GroundState {
    fn default() -> Self {
        Self::new()
    }
}

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

impl GroundState {
    /// Nothing received yet.
    pub fn new() -> Self {
        Self {
            bursts: VecDeque::new(),
            warnings: VecDeque::new(),
            bursts_total: 0,
            last_heartbeat: None,
            received: 0,
            lost: 0,
            link_up: false,
            link_error: None,
            link_drops: 0,
            groups: GroupAssembler::default(),
            resend: Resend::default(),
            processor: None,
            seqs: HashMap::new(),
            started: Instant::now(),
        }
    }

    /// When the receiver started.
    pub fn started(&self) -> Instant {
        self.started
    }

    /// Packet loss as a fraction of what was sent (received + lost).
    pub fn loss_fraction(&self) -> f64 {
        let n = self.received + self.lost;
        if n == 0 {
            0.0
        } else {
            self.lost as f64 / n as f64
        }
    }

    /// Takes one event in; returns the burst it completed, if any.
    pub fn on_event(&mut self, ev: LinkEvent) -> Option<Received> {
        match ev {
            LinkEvent::Up => {
                self.link_up = true;
                None
            }
            LinkEvent::Down(why) => {
                if self.link_up {
                    self.link_drops += 1;
                }
                self.link_up = false;
                self.link_error = Some(why);
                None
            }
            LinkEvent::Message(h, m) => self.on_message(&h, &m),
        }
    }

    fn on_message(&mut self, h: &MavHeader, m: &MavMessage) -> Option<Received> {
        self.received += 1;
        self.link_up = true;
        let key = (h.system_id, h.component_id);
        match self.seqs.get_mut(&key) {
            Some(s) => {
                let gap = h.sequence.wrapping_sub(s.last).wrapping_sub(1);
                // A gap of half the sequence space or more is a sender that restarted
                // (its sequence begins at 0 again) or a duplicate, not 128+ lost frames.
                if gap < SEQ_RESET_GAP {
                    self.lost += u64::from(gap);
                }
                s.last = h.sequence;
            }
            None => {
                self.seqs.insert(key, Seq { last: h.sequence });
            }
        }
        match m {
            MavMessage::HEARTBEAT(d) if d.mavtype == MavType::MAV_TYPE_CAMERA => {
                // The processor's (a camera component); an autopilot sharing the radio
                // does not make a dead processor look alive.
                self.last_heartbeat = Some(Instant::now());
                self.processor = u8::try_from(h.system_id).ok().map(|s| (s, h.component_id));
                self.resend.on_heartbeat_mode(d.custom_mode, Instant::now());
                None
            }
            MavMessage::STATUSTEXT(d) => {
                let text = String::from_utf8_lossy(d.text.as_slice())
                    .trim_end_matches('\0')
                    .to_string();
                let w = Warning {
                    severity: d.severity as u8,
                    text: text.clone(),
                    at: Instant::now(),
                };
                if let Some(b) = self.bursts.back_mut() {
                    // A quality warning names its burst; it follows the burst's group.
                    if text.starts_with(&format!("burst {}:", b.row.burst)) {
                        b.warnings.push(text);
                    }
                }
                self.warnings.push_back(w);
                while self.warnings.len() > KEEP_WARNINGS {
                    self.warnings.pop_front();
                }
                None
            }
            MavMessage::NAMED_VALUE_FLOAT(d) => {
                let name = String::from_utf8_lossy(d.name.as_slice())
                    .trim_end_matches('\0')
                    .to_string();
                let row = self.groups.push(&name, d.value, d.time_boot_ms)?;
                let late = match self
                    .resend
                    .on_burst(row.burst, row.time_boot_ms, Instant::now())
                {
                    Arrival::Duplicate => return None, // recorded once
                    Arrival::Late => true,
                    Arrival::Fresh => false,
                };
                let r = Received {
                    row,
                    at: Instant::now(),
                    unix_s: unix_now(),
                    warnings: Vec::new(),
                    late,
                };
                self.bursts_total += 1;
                self.bursts.push_back(r.clone());
                while self.bursts.len() > KEEP_BURSTS {
                    self.bursts.pop_front();
                }
                Some(r)
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::HEARTBEAT_DATA;

    fn hb(seq: u8) -> LinkEvent {
        LinkEvent::Message(
            MavHeader {
                system_id: 1,
                component_id: 100,
                sequence: seq,
            },
            Box::new(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                mavtype: MavType::MAV_TYPE_CAMERA,
                ..HEARTBEAT_DATA::default()
            })),
        )
    }

    fn nvf(seq: u8, name: &str, value: f32, t: u32) -> LinkEvent {
        use mavlink::dialects::common::NAMED_VALUE_FLOAT_DATA;
        let mut n = [0u8; 10];
        n[..name.len()].copy_from_slice(name.as_bytes());
        LinkEvent::Message(
            MavHeader {
                system_id: 1,
                component_id: 100,
                sequence: seq,
            },
            Box::new(MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                time_boot_ms: t,
                name: n.into(),
                value,
            })),
        )
    }

    #[test]
    fn a_burst_sent_twice_is_recorded_once_and_a_late_one_is_marked() {
        let mut st = GroundState::new();
        let group = |st: &mut GroundState, id: f32, t: u32| {
            st.on_event(nvf(0, "XTR_BURST", id, t));
            st.on_event(nvf(0, "XTR_XC", 0.4, t))
        };
        assert!(group(&mut st, 0.0, 10).is_some_and(|r| !r.late));
        assert!(group(&mut st, 2.0, 30).is_some());
        assert_eq!(st.resend.missing(), 1);
        assert!(group(&mut st, 1.0, 20).is_some_and(|r| r.late));
        assert!(
            group(&mut st, 1.0, 20).is_none(),
            "a duplicate: not recorded again"
        );
        assert_eq!((st.bursts_total, st.resend.duplicates), (3, 1));
        st.on_event(hb(1));
        assert_eq!(st.processor, Some((1, 100)));
    }

    #[test]
    fn losses_from_sequence_gaps_with_wraparound_and_restarts() {
        let mut st = GroundState::new();
        for s in [250, 251, 254, 1, 2] {
            st.on_event(hb(s));
        }
        assert_eq!(st.lost, 2 + 2, "252, 253 and 255, 0 lost across the wrap");
        st.on_event(hb(200)); // the sender restarted elsewhere in its sequence
        st.on_event(hb(0));
        assert_eq!(st.lost, 4 + 55);
        st.on_event(hb(0)); // a duplicate: gap 255
        assert_eq!(st.lost, 59);
        assert_eq!(st.received, 8);
        assert!(st.last_heartbeat.is_some());
    }
}
