//! The log's wall clock: the system time read once when the run starts, advanced by
//! the monotonic clock after that. A system time stepped back or forward in flight (an
//! NTP or GPS correction, an operator) then cannot reorder the rotating files' names
//! (`irfront-<unix s>-<seq>.mcap`) or their attachment times; burst timing never uses
//! the wall clock at all (frame times come from the source, intervals from
//! [`Instant`]).

use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// Where the start-of-run wall time comes from (the system, or a test's).
pub trait WallClock: Send {
    /// Now, ns since the Unix epoch.
    fn now_ns(&self) -> u64;
}

/// The system's real-time clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl WallClock for SystemClock {
    fn now_ns(&self) -> u64 {
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0)
    }
}

/// Wall time that only moves forward with the monotonic clock.
#[derive(Debug, Clone, Copy)]
pub struct RunClock {
    wall0_ns: u64,
    mono0: Instant,
}

impl RunClock {
    /// Starts at `wall`'s time now.
    pub fn start(wall: &dyn WallClock) -> Self {
        Self {
            wall0_ns: wall.now_ns(),
            mono0: Instant::now(),
        }
    }

    /// Now, ns since the Unix epoch: the start time plus the monotonic time elapsed.
    pub fn now_ns(&self) -> u64 {
        let dt = self.mono0.elapsed().as_nanos().min(u64::MAX as u128) as u64;
        self.wall0_ns.saturating_add(dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// A wall clock the test steps by hand.
    struct Stepped(Arc<AtomicU64>);

    impl WallClock for Stepped {
        fn now_ns(&self) -> u64 {
            self.0.load(Ordering::SeqCst)
        }
    }

    #[test]
    fn a_stepped_system_clock_does_not_move_the_run_clock() {
        let t = Arc::new(AtomicU64::new(1_800_000_000_000_000_000));
        let c = RunClock::start(&Stepped(t.clone()));
        let a = c.now_ns();
        t.store(1_700_000_000_000_000_000, Ordering::SeqCst); // stepped back
        let b = c.now_ns();
        t.store(1_900_000_000_000_000_000, Ordering::SeqCst); // and forward
        let d = c.now_ns();
        assert!(a <= b && b <= d, "{a} {b} {d}");
        assert!(
            d - a < 60_000_000_000,
            "moved with the monotonic clock only"
        );
    }
}
