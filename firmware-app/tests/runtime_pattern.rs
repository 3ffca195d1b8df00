//! The threaded runtime with the test-pattern source: counts, bursts, drops, sinks.
#![allow(clippy::unwrap_used)]

mod common;

use std::sync::{Arc, Mutex};

use irfront::RuntimeError;
use irfront::burst::BurstMode;
use irfront::records::{BurstRecord, FrameRecord};
use irfront::rig_io::identity_calibration;
use irfront::runtime::{RunOptions, run};
use irfront::sink::{LogLevel, RecordSink};
use irfront::source::pattern::{PatternOptions, PatternSource};
use irfront::source::{FrameSource, SourceError};
use irfront_core::Image;
use irfront_core::pipeline::FrameMeta;
use irfront_core::pipeline::Pipeline;

#[derive(Default)]
struct Seen {
    frames: Vec<(u64, i64)>,
    bursts: Vec<(i64, usize)>,
    logs: Vec<String>,
    finished: bool,
}

struct Recorder(Arc<Mutex<Seen>>);

impl RecordSink for Recorder {
    fn frame(&mut self, rec: &FrameRecord) -> Result<(), RuntimeError> {
        self.0
            .lock()
            .unwrap()
            .frames
            .push((rec.meta.index, rec.meta.burst));
        Ok(())
    }
    fn burst(&mut self, rec: &BurstRecord) -> Result<(), RuntimeError> {
        self.0
            .lock()
            .unwrap()
            .bursts
            .push((rec.summary.burst, rec.summary.n_frames));
        Ok(())
    }
    fn log(&mut self, _level: LogLevel, text: &str) -> Result<(), RuntimeError> {
        self.0.lock().unwrap().logs.push(text.into());
        Ok(())
    }
    fn finish(&mut self) -> Result<(), RuntimeError> {
        self.0.lock().unwrap().finished = true;
        Ok(())
    }
}

fn pipeline(w: usize, h: usize) -> Pipeline {
    Pipeline::new(
        &common::small_rig(w, h).into_valid().unwrap(),
        &identity_calibration(w, h),
    )
    .unwrap()
}

fn pattern(frames: u64, fpb: u64, fps: Option<f64>) -> Box<PatternSource> {
    Box::new(
        PatternSource::new(PatternOptions {
            width: 64,
            height: 48,
            frames: Some(frames),
            frames_per_burst: fpb,
            fps,
            freestream_c: -20.0,
        })
        .unwrap(),
    )
}

#[test]
fn every_frame_and_every_burst_arrive_in_order() {
    let seen = Arc::new(Mutex::new(Seen::default()));
    let r = run(
        pattern(25, 10, None),
        pipeline(64, 48),
        vec![Box::new(Recorder(seen.clone()))],
        RunOptions::default(),
    )
    .unwrap();
    let s = seen.lock().unwrap();
    assert_eq!(s.frames.len(), 25);
    assert!(s.frames.windows(2).all(|w| w[1].0 == w[0].0 + 1));
    assert_eq!(s.bursts, vec![(0, 10), (1, 10), (2, 5)]);
    assert!(s.finished);
    assert_eq!(r.diagnostics.processed, 25);
    assert_eq!(r.diagnostics.dropped, 0);
    assert_eq!(r.diagnostics.bursts, 3);
}

#[test]
fn frames_per_burst_from_the_config_overrides_the_source() {
    let seen = Arc::new(Mutex::new(Seen::default()));
    let opts = RunOptions {
        bursts: BurstMode::FramesPerBurst(4),
        ..RunOptions::default()
    };
    run(
        pattern(10, 1000, None),
        pipeline(64, 48),
        vec![Box::new(Recorder(seen.clone()))],
        opts,
    )
    .unwrap();
    let s = seen.lock().unwrap();
    assert_eq!(s.bursts, vec![(0, 4), (1, 4), (2, 2)]);
}

/// A sink slower than the camera: the ring fills and the newest frames are dropped,
/// counted, and the frames that do arrive are still in order.
#[test]
fn a_full_ring_drops_the_newest_frames_and_counts_them() {
    struct Slow(Arc<Mutex<Seen>>);
    impl RecordSink for Slow {
        fn frame(&mut self, rec: &FrameRecord) -> Result<(), RuntimeError> {
            std::thread::sleep(std::time::Duration::from_millis(15));
            self.0
                .lock()
                .unwrap()
                .frames
                .push((rec.meta.index, rec.meta.burst));
            Ok(())
        }
        fn burst(&mut self, _rec: &BurstRecord) -> Result<(), RuntimeError> {
            Ok(())
        }
    }
    let seen = Arc::new(Mutex::new(Seen::default()));
    let opts = RunOptions {
        ring_slots: 2,
        record_slots: 2,
        ..RunOptions::default()
    };
    let r = run(
        pattern(60, 10, Some(500.0)),
        pipeline(64, 48),
        vec![Box::new(Slow(seen.clone()))],
        opts,
    )
    .unwrap();
    let d = r.diagnostics;
    let s = seen.lock().unwrap();
    assert!(d.dropped > 0, "{d:?}");
    assert_eq!(d.acquired, 60);
    assert_eq!(d.processed + d.dropped, 60, "{d:?}");
    assert_eq!(s.frames.len() as u64, d.processed);
    assert!(s.frames.windows(2).all(|w| w[1].0 > w[0].0));
}

/// A camera that goes away after `lose_after` frames: `lost_calls` frame requests fail
/// with `Lost`, the first `failed_reconnects` reconnects fail, then frames flow again.
struct Flaky {
    inner: Box<PatternSource>,
    lose_after: u64,
    lost_calls: u32,
    failed_reconnects: u32,
    reconnects: u32,
    delivered: u64,
}

impl FrameSource for Flaky {
    fn size(&self) -> (usize, usize) {
        self.inner.size()
    }
    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError> {
        if self.delivered == self.lose_after && self.lost_calls > 0 {
            self.lost_calls -= 1;
            return Err(SourceError::Lost {
                reason: "cable pulled".into(),
            });
        }
        self.delivered += 1;
        self.inner.next_frame(dst)
    }
    fn is_live(&self) -> bool {
        true
    }
    fn reconnect(&mut self) -> Result<(), SourceError> {
        self.reconnects += 1;
        if self.reconnects <= self.failed_reconnects {
            return Err(SourceError::Lost {
                reason: "no camera yet".into(),
            });
        }
        Ok(())
    }
}

/// A lost camera is retried with backoff until it is back; the outage counts once, the
/// reconnect is counted, both are logged, and every frame after it still arrives.
#[test]
fn a_lost_camera_is_retried_until_frames_flow_again() {
    let seen = Arc::new(Mutex::new(Seen::default()));
    let src = Flaky {
        inner: pattern(30, 10, None),
        lose_after: 12,
        lost_calls: 3,
        failed_reconnects: 2,
        reconnects: 0,
        delivered: 0,
    };
    let opts = RunOptions {
        ring_slots: 40,
        ..RunOptions::default()
    };
    let r = run(
        Box::new(src),
        pipeline(64, 48),
        vec![Box::new(Recorder(seen.clone()))],
        opts,
    )
    .unwrap();
    let d = r.diagnostics;
    assert_eq!(d.source_lost, 1, "{d:?}");
    assert_eq!(d.source_reconnects, 1, "{d:?}");
    assert_eq!(d.acquired, 30, "{d:?}");
    assert_eq!(d.processed + d.dropped, 30, "{d:?}");
    let s = seen.lock().unwrap();
    assert!(s.frames.iter().any(|f| f.0 >= 12), "{:?}", s.frames);
    let lost = s
        .logs
        .iter()
        .filter(|l| l.starts_with("camera lost"))
        .count();
    assert_eq!(lost, 3, "{:?}", s.logs);
    assert_eq!(
        s.logs
            .iter()
            .filter(|l| l.contains("reconnect failed"))
            .count(),
        2,
        "{:?}",
        s.logs
    );
    assert!(
        s.logs.iter().any(|l| l.contains("camera back after")),
        "{:?}",
        s.logs
    );
}
