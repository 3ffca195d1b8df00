//! The burst groups sent lately, kept so that the ground can ask for one it missed (a
//! radio that drops packets while the serial port stays up, a receiver restarted or
//! looking at a dead device): `MAV_CMD_REQUEST_MESSAGE` for `NAMED_VALUE_FLOAT` with
//! `param2` the burst id ([`super::commands`]). Fixed capacity (no allocation): the
//! newest [`HISTORY_BURSTS`] groups, the oldest giving way.

use heapless::Deque;

use super::backlog::PendingGroup;

/// Groups kept: at a burst every 2 s, the last eight and a half minutes.
pub const HISTORY_BURSTS: usize = 256;

/// The newest groups closed, oldest first.
#[derive(Debug, Default)]
pub struct History {
    q: Deque<PendingGroup, HISTORY_BURSTS>,
}

impl History {
    /// Keeps `g` (whether or not it went out), the oldest giving way when full.
    pub fn record(&mut self, g: PendingGroup) {
        if self.q.is_full() {
            self.q.pop_front();
        }
        // Cannot fail: there is room now.
        let _ = self.q.push_back(g);
    }

    /// The group of burst `id`, if still kept (the newest if an id repeats: a source
    /// whose burst numbers start again).
    pub fn find(&self, id: u32) -> Option<PendingGroup> {
        self.q
            .iter()
            .rev()
            .find(|g| burst_id(g) == Some(id))
            .copied()
    }

    /// The id of the newest burst closed, if any.
    pub fn last_id(&self) -> Option<u32> {
        self.q.back().and_then(burst_id)
    }
}

/// The burst id a group carries (`XTR_BURST`, its first value); see [`whole_id`].
pub fn burst_id(g: &PendingGroup) -> Option<u32> {
    whole_id(g.values[0])
}

/// `v` as a burst id, if it is a non-negative whole number that a `f32` holds exactly
/// (up to 2²⁴): ids travel as `f32` (`XTR_BURST`, a request's `param2`).
pub fn whole_id(v: f32) -> Option<u32> {
    ((0.0..=16_777_216.0).contains(&v) && v.fract() == 0.0).then_some(v as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(id: f32, t: u32) -> PendingGroup {
        PendingGroup {
            values: [id, 1.0, 0.0, 0.0, 0.01, 0.4],
            time_boot_ms: t,
        }
    }

    #[test]
    fn finds_the_newest_of_an_id_and_forgets_the_oldest() {
        let mut h = History::default();
        assert_eq!(h.last_id(), None);
        for i in 0..HISTORY_BURSTS as u32 + 10 {
            h.record(g(i as f32, i));
        }
        assert_eq!(h.last_id(), Some(HISTORY_BURSTS as u32 + 9));
        assert_eq!(h.find(5), None, "given way");
        assert_eq!(h.find(10), Some(g(10.0, 10)));
        h.record(g(10.0, 99_999));
        assert_eq!(h.find(10).map(|g| g.time_boot_ms), Some(99_999));
    }

    #[test]
    fn ids_that_are_not_whole_numbers_are_never_found() {
        let mut h = History::default();
        for v in [f32::NAN, -1.0, 2.5, 1e9] {
            h.record(g(v, 1));
            assert_eq!(h.last_id(), None, "{v}");
        }
    }
}
