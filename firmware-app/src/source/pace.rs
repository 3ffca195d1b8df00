//! Pacing a recorded or simulated stream at its recorded frame times.

use std::time::{Duration, Instant};

/// How fast a recorded stream is delivered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pace {
    /// At the recorded frame times (as the camera delivered them).
    Recorded,
    /// As fast as the pipeline takes them.
    #[default]
    Fast,
}

/// Sleeps so that frame times `t_s` are delivered at wall-clock pace.
#[derive(Debug, Clone)]
pub struct Pacer {
    pace: Pace,
    origin: Option<(Instant, f64)>,
}

impl Pacer {
    /// A pacer for `pace`.
    pub fn new(pace: Pace) -> Self {
        Self { pace, origin: None }
    }

    /// Waits until the frame stamped `t_s` is due.
    pub fn wait_for(&mut self, t_s: f64) {
        if self.pace == Pace::Fast || !t_s.is_finite() {
            return;
        }
        let (start, t0) = *self.origin.get_or_insert((Instant::now(), t_s));
        let due = (t_s - t0).max(0.0);
        let elapsed = start.elapsed().as_secs_f64();
        if due > elapsed {
            std::thread::sleep(Duration::from_secs_f64((due - elapsed).min(60.0)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorded_pace_waits_fast_does_not() {
        let mut p = Pacer::new(Pace::Recorded);
        let t = Instant::now();
        p.wait_for(10.0);
        p.wait_for(10.05);
        assert!(t.elapsed() >= Duration::from_millis(45));
        let mut f = Pacer::new(Pace::Fast);
        let t = Instant::now();
        f.wait_for(0.0);
        f.wait_for(100.0);
        // Fast never sleeps (it would wait 100 s here); 1 s of slack for a loaded machine.
        assert!(t.elapsed() < Duration::from_secs(1));
    }
}
