//! Asking the aircraft again for the bursts the receiver missed. The burst ids
//! (`XTR_BURST`) count up; a newer id than expected, or a heartbeat whose
//! `custom_mode` (the newest burst id closed plus one) is ahead of what arrived, means
//! bursts were lost on the way (a radio dropping packets while the port stays up, a
//! receiver that was looking at a dead device). Each is asked for with
//! `MAV_CMD_REQUEST_MESSAGE` (`param1` 251 `NAMED_VALUE_FLOAT`, `param2` the id) after a
//! grace period (the group may still be on its way), again after [`RETRY`], and given up
//! after [`MAX_TRIES`] (the aircraft no longer keeps it, or that id never closed a
//! burst). A burst that arrives twice (asked for and arriving late anyway) is told by
//! its id and `time_boot_ms` and recorded once.

use std::collections::{BTreeMap, HashSet, VecDeque};
use std::time::{Duration, Instant};

/// Wait after a gap is seen before asking (the group may be a moment behind).
pub const GRACE: Duration = Duration::from_secs(2);
/// Wait between two requests for the same burst.
pub const RETRY: Duration = Duration::from_secs(3);
/// Requests per burst before it is given up.
pub const MAX_TRIES: u8 = 3;
/// Requests at most per round (the link to the aircraft is slow: each answer is seven
/// messages).
pub const MAX_PER_ROUND: usize = 4;
/// Bursts the aircraft keeps for asking (irfront's telemetry history): older gaps are
/// given up at once.
pub const AIR_HISTORY: i64 = 256;
/// Bursts remembered to tell a duplicate.
const SEEN: usize = 1024;

/// How a burst arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrival {
    /// In order, or the first burst.
    Fresh,
    /// A burst that was missing (asked for, or resent from the aircraft's backlog).
    Late,
    /// Already recorded: ignore it.
    Duplicate,
}

#[derive(Debug, Clone, Copy)]
struct Missing {
    tries: u8,
    next: Instant,
}

/// The missing bursts and what became of them.
#[derive(Debug, Default)]
pub struct Resend {
    top: Option<i64>,
    missing: BTreeMap<i64, Missing>,
    seen: HashSet<(i64, u32)>,
    order: VecDeque<(i64, u32)>,
    /// Missing bursts that arrived after all.
    pub recovered: u64,
    /// Missing bursts given up (not kept by the aircraft, or never closed).
    pub given_up: u64,
    /// Bursts that arrived twice.
    pub duplicates: u64,
    /// Requests sent.
    pub requests: u64,
}

impl Resend {
    /// Bursts missing now.
    pub fn missing(&self) -> usize {
        self.missing.len()
    }

    /// Takes in a completed burst `id` with its group's `time_boot_ms`.
    pub fn on_burst(&mut self, id: i64, time_boot_ms: u32, now: Instant) -> Arrival {
        let key = (id, time_boot_ms);
        if self.seen.contains(&key) {
            self.duplicates += 1;
            return Arrival::Duplicate;
        }
        self.seen.insert(key);
        self.order.push_back(key);
        if self.order.len() > SEEN
            && let Some(old) = self.order.pop_front()
        {
            self.seen.remove(&old);
        }
        if self.missing.remove(&id).is_some() {
            self.recovered += 1;
            return Arrival::Late;
        }
        match self.top {
            Some(t) if id <= t => {
                // Not missing, not seen: the sender started its burst numbers again.
                self.given_up += self.missing.len() as u64;
                self.missing.clear();
                self.top = Some(id);
            }
            _ => self.ahead_to(id, now, false),
        }
        Arrival::Fresh
    }

    /// Takes in a heartbeat's `custom_mode`: the newest burst id closed plus one.
    pub fn on_heartbeat_mode(&mut self, mode: u32, now: Instant) {
        if mode == 0 {
            return;
        }
        let newest = i64::from(mode) - 1;
        match self.top {
            // Started mid-flight: ask for the newest burst only.
            None => {
                self.top = Some(newest - 1);
                self.ahead_to(newest, now, true);
            }
            Some(t) if newest > t => self.ahead_to(newest, now, true),
            _ => {}
        }
    }

    /// Marks the ids between the newest known and `id` missing (and `id` itself when
    /// `inclusive`: it is known to exist but has not arrived).
    fn ahead_to(&mut self, id: i64, now: Instant, inclusive: bool) {
        let from = self.top.map_or(id, |t| t + 1);
        let to = if inclusive { id } else { id - 1 };
        let keep_from = from.max(to - AIR_HISTORY + 1);
        self.given_up += (keep_from - from).max(0) as u64;
        for m in keep_from..=to {
            self.missing.entry(m).or_insert(Missing {
                tries: 0,
                next: now + GRACE,
            });
        }
        self.top = Some(self.top.map_or(id, |t| t.max(id)));
    }

    /// The bursts to ask for now (oldest first, at most [`MAX_PER_ROUND`]); counts them
    /// as asked. Those asked [`MAX_TRIES`] times without answer are given up.
    pub fn due(&mut self, now: Instant) -> Vec<i64> {
        let mut out = Vec::new();
        let mut gone = Vec::new();
        for (&id, m) in self.missing.iter_mut() {
            if m.next > now {
                continue;
            }
            if m.tries >= MAX_TRIES {
                gone.push(id);
                continue;
            }
            if out.len() < MAX_PER_ROUND {
                m.tries += 1;
                m.next = now + RETRY;
                out.push(id);
            }
        }
        for id in gone {
            self.missing.remove(&id);
            self.given_up += 1;
        }
        self.requests += out.len() as u64;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gap_is_asked_for_after_the_grace_and_recovered_once() {
        let t0 = Instant::now();
        let mut r = Resend::default();
        assert_eq!(r.on_burst(0, 10, t0), Arrival::Fresh);
        assert_eq!(r.on_burst(3, 40, t0), Arrival::Fresh);
        assert_eq!(r.missing(), 2);
        assert!(r.due(t0).is_empty(), "grace: it may still come");
        assert_eq!(r.due(t0 + GRACE), vec![1, 2]);
        assert!(r.due(t0 + GRACE).is_empty(), "not again before RETRY");
        assert_eq!(r.on_burst(2, 30, t0 + GRACE), Arrival::Late);
        assert_eq!(r.on_burst(2, 30, t0 + GRACE), Arrival::Duplicate);
        assert_eq!(r.due(t0 + GRACE + RETRY), vec![1]);
        assert_eq!(r.due(t0 + GRACE + RETRY * 2), vec![1]);
        assert!(r.due(t0 + GRACE + RETRY * 3).is_empty(), "three tries");
        assert_eq!(
            (r.recovered, r.given_up, r.duplicates, r.requests),
            (1, 1, 1, 4)
        );
        assert_eq!(r.missing(), 0);
    }

    #[test]
    fn the_heartbeat_tells_of_lost_last_bursts_and_a_late_start_asks_for_the_newest() {
        let t0 = Instant::now();
        let mut r = Resend::default();
        r.on_heartbeat_mode(0, t0);
        r.on_heartbeat_mode(6, t0);
        assert_eq!(
            r.due(t0 + GRACE),
            vec![5],
            "started mid-flight: the newest only"
        );
        assert_eq!(r.on_burst(5, 50, t0), Arrival::Late);
        r.on_heartbeat_mode(8, t0);
        assert_eq!(r.due(t0 + GRACE), vec![6, 7]);
        assert_eq!(r.on_burst(7, 70, t0), Arrival::Late);
        assert_eq!(r.on_burst(8, 80, t0), Arrival::Fresh);
    }

    #[test]
    fn a_restarted_sender_and_a_huge_gap() {
        let t0 = Instant::now();
        let mut r = Resend::default();
        r.on_burst(0, 10, t0);
        r.on_burst(1000, 20, t0);
        assert_eq!(
            r.missing(),
            AIR_HISTORY as usize,
            "older ones are not kept aloft"
        );
        assert_eq!(r.given_up, 999 - AIR_HISTORY as u64);
        let before = r.given_up;
        assert_eq!(
            r.on_burst(0, 5, t0),
            Arrival::Fresh,
            "new boot: new time_boot_ms"
        );
        assert_eq!(r.missing(), 0);
        assert_eq!(r.given_up, before + AIR_HISTORY as u64);
        assert_eq!(r.on_burst(1, 6, t0), Arrival::Fresh);
        let n = r.due(t0 + GRACE * 10).len();
        assert_eq!(n, 0);
        // Asking is paced.
        r.on_burst(20, 7, t0);
        assert_eq!(r.due(t0 + GRACE).len(), MAX_PER_ROUND);
    }
}
