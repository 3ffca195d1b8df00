//! Bursts the link could not carry, kept for when it is back: a link outage must not
//! cost the ground crew the transition numbers of the bursts closed meanwhile. Fixed
//! capacity (no allocation); when full, the oldest burst gives way and is counted.

use heapless::Deque;

/// Bursts kept at most: at a burst every 2 s, over eight minutes of outage.
pub const BACKLOG_BURSTS: usize = 256;

/// One burst's group, as it would have gone out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PendingGroup {
    /// The values of [`super::burst_group::values`].
    pub values: [f32; 6],
    /// `time_boot_ms` of the first attempt.
    pub time_boot_ms: u32,
}

/// The bursts waiting for the link, oldest first.
#[derive(Debug, Default)]
pub struct Backlog {
    q: Deque<PendingGroup, BACKLOG_BURSTS>,
}

impl Backlog {
    /// Keeps `g`; returns the oldest burst if it had to give way (the backlog was full).
    pub fn push(&mut self, g: PendingGroup) -> Option<PendingGroup> {
        let dropped = if self.q.is_full() {
            self.q.pop_front()
        } else {
            None
        };
        // Cannot fail: there is room now.
        let _ = self.q.push_back(g);
        dropped
    }

    /// The oldest burst waiting.
    pub fn pop(&mut self) -> Option<PendingGroup> {
        self.q.pop_front()
    }

    /// Puts back a burst that could not be sent after all, ahead of the others.
    pub fn unpop(&mut self, g: PendingGroup) {
        if self.q.is_full() {
            // A newer burst took its place meanwhile: the oldest gives way.
            return;
        }
        let _ = self.q.push_front(g);
    }

    /// Bursts waiting.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// True if nothing waits.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(id: u32) -> PendingGroup {
        PendingGroup {
            values: [id as f32, 0.0, 0.0, 0.0, 0.0, 0.5],
            time_boot_ms: id,
        }
    }

    #[test]
    fn keeps_order_and_gives_way_oldest_first() {
        let mut b = Backlog::default();
        for i in 0..BACKLOG_BURSTS as u32 {
            assert_eq!(b.push(g(i)), None);
        }
        assert_eq!(b.push(g(9999)), Some(g(0)), "full: the oldest gives way");
        assert_eq!(b.len(), BACKLOG_BURSTS);
        assert_eq!(b.pop(), Some(g(1)));
        b.unpop(g(1));
        assert_eq!(b.pop(), Some(g(1)), "put back ahead of the others");
        let mut last = 1;
        while let Some(p) = b.pop() {
            assert!(p.time_boot_ms > last);
            last = p.time_boot_ms;
        }
        assert!(b.is_empty());
    }
}
