//! Burst delimiting: which frames form one test point. The acquisition thread runs a
//! [`Delimiter`] on every frame; it rewrites `FrameMeta::burst` and says when a burst
//! closes, so that the summary goes out as soon as its last frame is in.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};

use irfront_core::pipeline::FrameMeta;

/// How bursts are delimited.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BurstMode {
    /// By the burst numbers the source reports (replay, simulator).
    Source,
    /// Every `n` consecutive frames form a burst.
    FramesPerBurst(u64),
    /// A pause longer than this many seconds between frames starts a new burst.
    Gap(f64),
    /// Only frames requested by `MAV_CMD_IMAGE_START_CAPTURE` are processed; each
    /// command is one burst.
    Command,
}

/// Capture requests from the ground (shared between the telemetry reader and the
/// acquisition thread; lock-free).
#[derive(Debug, Default)]
pub struct CaptureControl {
    active: AtomicBool,
    remaining: AtomicU64,
    burst: AtomicI64,
    requests: AtomicU64,
}

impl CaptureControl {
    /// A new, idle control.
    pub fn new() -> Arc<Self> {
        Arc::new(Self::default())
    }

    /// Starts a capture of `frames` frames (0 = until stopped, bounded by the pipeline's
    /// burst capacity); returns the burst number it will carry.
    pub fn start(&self, frames: u64) -> i64 {
        let n = if frames == 0 {
            irfront_core::pipeline::MAX_FRAMES_PER_BURST as u64
        } else {
            frames
        };
        let b = self.requests.fetch_add(1, Ordering::SeqCst) as i64;
        self.burst.store(b, Ordering::SeqCst);
        self.remaining.store(n, Ordering::SeqCst);
        self.active.store(true, Ordering::SeqCst);
        b
    }

    /// Stops the running capture (its burst closes with the next frame).
    pub fn stop(&self) {
        self.active.store(false, Ordering::SeqCst);
        self.remaining.store(0, Ordering::SeqCst);
    }

    /// True while a capture runs.
    pub fn is_active(&self) -> bool {
        self.active.load(Ordering::SeqCst)
    }

    /// Capture commands received so far.
    pub fn requests(&self) -> u64 {
        self.requests.load(Ordering::SeqCst)
    }
}

/// What to do with one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Decision {
    /// Process it (false: hand the slot straight back).
    pub keep: bool,
    /// Close the running burst before this frame.
    pub close_before: bool,
    /// Close the burst after this frame.
    pub close_after: bool,
}

/// The per-frame burst logic.
#[derive(Debug)]
pub struct Delimiter {
    mode: BurstMode,
    burst: i64,
    in_burst: u64,
    last_t: Option<f64>,
    last_source_burst: Option<i64>,
    capture: Arc<CaptureControl>,
    was_capturing: bool,
}

impl Delimiter {
    /// A delimiter for `mode`; `capture` is only read in [`BurstMode::Command`].
    pub fn new(mode: BurstMode, capture: Arc<CaptureControl>) -> Self {
        Self {
            mode,
            burst: 0,
            in_burst: 0,
            last_t: None,
            last_source_burst: None,
            capture,
            was_capturing: false,
        }
    }

    /// Decides about one frame and rewrites its burst number.
    pub fn on_frame(&mut self, meta: &mut FrameMeta) -> Decision {
        let mut d = Decision {
            keep: true,
            ..Decision::default()
        };
        match self.mode {
            BurstMode::Source => {
                d.close_before = self.last_source_burst.is_some_and(|b| b != meta.burst);
                self.last_source_burst = Some(meta.burst);
            }
            BurstMode::FramesPerBurst(n) => {
                meta.burst = self.burst;
                self.in_burst += 1;
                if self.in_burst >= n.max(1) {
                    d.close_after = true;
                    self.burst += 1;
                    self.in_burst = 0;
                }
            }
            BurstMode::Gap(gap) => {
                if self.last_t.is_some_and(|t| meta.t_s - t > gap) {
                    d.close_before = true;
                    self.burst += 1;
                }
                self.last_t = Some(meta.t_s);
                meta.burst = self.burst;
            }
            BurstMode::Command => {
                let c = &self.capture;
                let active = c.is_active();
                if !active {
                    d.keep = false;
                    d.close_before = self.was_capturing;
                    self.was_capturing = false;
                    return d;
                }
                meta.burst = c.burst.load(Ordering::SeqCst);
                if self.was_capturing && self.last_source_burst != Some(meta.burst) {
                    d.close_before = true; // a new command replaced the running one
                }
                self.last_source_burst = Some(meta.burst);
                self.was_capturing = true;
                let left = c.remaining.load(Ordering::SeqCst).saturating_sub(1);
                c.remaining.store(left, Ordering::SeqCst);
                if left == 0 {
                    c.active.store(false, Ordering::SeqCst);
                    self.was_capturing = false;
                    d.close_after = true;
                }
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(i: u64, t: f64, burst: i64) -> FrameMeta {
        FrameMeta {
            index: i,
            t_s: t,
            burst,
            freestream_c: 0.0,
        }
    }

    #[test]
    fn frames_per_burst() {
        let mut d = Delimiter::new(BurstMode::FramesPerBurst(3), CaptureControl::new());
        let mut closes = 0;
        let mut bursts = vec![];
        for i in 0..7 {
            let mut m = meta(i, i as f64, 99);
            let x = d.on_frame(&mut m);
            closes += x.close_after as usize;
            bursts.push(m.burst);
        }
        assert_eq!(bursts, vec![0, 0, 0, 1, 1, 1, 2]);
        assert_eq!(closes, 2);
    }

    #[test]
    fn gap_and_source() {
        let mut d = Delimiter::new(BurstMode::Gap(1.0), CaptureControl::new());
        let ts = [0.0, 0.1, 0.2, 5.0, 5.1];
        let r: Vec<_> = ts
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut m = meta(i as u64, t, 0);
                (d.on_frame(&mut m).close_before, m.burst)
            })
            .collect();
        assert_eq!(r[3], (true, 1));
        assert_eq!(r[4], (false, 1));
        let mut s = Delimiter::new(BurstMode::Source, CaptureControl::new());
        assert!(!s.on_frame(&mut meta(0, 0.0, 4)).close_before);
        assert!(s.on_frame(&mut meta(1, 0.0, 5)).close_before);
    }

    #[test]
    fn command_captures_exactly_n() {
        let c = CaptureControl::new();
        let mut d = Delimiter::new(BurstMode::Command, c.clone());
        assert!(!d.on_frame(&mut meta(0, 0.0, 0)).keep);
        c.start(2);
        let a = d.on_frame(&mut meta(1, 0.0, 0));
        let b = d.on_frame(&mut meta(2, 0.0, 0));
        let e = d.on_frame(&mut meta(3, 0.0, 0));
        assert!(a.keep && !a.close_after);
        assert!(b.keep && b.close_after);
        assert!(!e.keep && !e.close_before);
        c.start(0);
        assert!(d.on_frame(&mut meta(4, 0.0, 0)).keep);
        c.stop();
        let s = d.on_frame(&mut meta(5, 0.0, 0));
        assert!(!s.keep && s.close_before);
    }
}
