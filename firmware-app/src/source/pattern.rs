//! A synthetic test-pattern source: a warm gradient with a moving step, at a fixed
//! frame rate. Needs no files and no simulator; used for bench tests of the plumbing
//! (MAVLink, MCAP, the no-allocation test) and selectable as `kind = "pattern"`.

use std::time::{Duration, Instant};

use irfront_core::Image;
use irfront_core::pipeline::FrameMeta;

use super::{FrameSource, SourceError};

/// Test-pattern settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternOptions {
    /// Sensor width.
    pub width: usize,
    /// Sensor height.
    pub height: usize,
    /// Frames to deliver (`None` = endless).
    pub frames: Option<u64>,
    /// Frames per burst (burst = index / frames_per_burst).
    pub frames_per_burst: u64,
    /// Frame rate, Hz; `None` = as fast as taken, stamped at 30 Hz.
    pub fps: Option<f64>,
    /// Freestream temperature reported, °C.
    pub freestream_c: f64,
}

/// The test-pattern source.
#[derive(Debug)]
pub struct PatternSource {
    opts: PatternOptions,
    index: u64,
    start: Instant,
}

impl PatternSource {
    /// A new pattern source.
    pub fn new(opts: PatternOptions) -> Result<Self, SourceError> {
        if opts.width == 0 || opts.height == 0 || opts.frames_per_burst == 0 {
            return Err(SourceError::Fatal {
                what: "pattern source".into(),
                reason: "width, height and frames_per_burst must be positive".into(),
            });
        }
        Ok(Self {
            opts,
            index: 0,
            start: Instant::now(),
        })
    }
}

impl FrameSource for PatternSource {
    fn size(&self) -> (usize, usize) {
        (self.opts.width, self.opts.height)
    }

    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError> {
        if self.opts.frames.is_some_and(|n| self.index >= n) {
            return Ok(None);
        }
        let i = self.index;
        let dt = 1.0 / self.opts.fps.unwrap_or(30.0);
        if let Some(fps) = self.opts.fps {
            let due = Duration::from_secs_f64(i as f64 / fps);
            let el = self.start.elapsed();
            if due > el {
                std::thread::sleep(due - el);
            }
        }
        let w = dst.width();
        let step = (i as usize * 3) % w.max(1);
        for y in 0..dst.height() {
            let row = dst.row_mut(y);
            for (x, px) in row.iter_mut().enumerate() {
                let base = 20_000 + (x * 4) as u32 + (y * 2) as u32;
                let hot = if x > step { 600 } else { 0 };
                *px = (base + hot).min(65_535) as u16;
            }
        }
        self.index += 1;
        Ok(Some(FrameMeta {
            index: i,
            t_s: i as f64 * dt,
            burst: (i / self.opts.frames_per_burst) as i64,
            freestream_c: self.opts.freestream_c,
        }))
    }

    fn is_live(&self) -> bool {
        self.opts.fps.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_counts_bursts_and_ends() {
        let mut s = PatternSource::new(PatternOptions {
            width: 16,
            height: 8,
            frames: Some(5),
            frames_per_burst: 2,
            fps: None,
            freestream_c: -20.0,
        })
        .unwrap();
        let mut im = Image::new(16, 8, 0u16);
        let bursts: Vec<i64> = std::iter::from_fn(|| s.next_frame(&mut im).unwrap())
            .map(|m| m.burst)
            .collect();
        assert_eq!(bursts, vec![0, 0, 1, 1, 2]);
        assert!(im.as_slice().iter().all(|&p| p >= 20_000));
    }
}
