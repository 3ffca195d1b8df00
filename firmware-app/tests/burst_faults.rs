//! A burst product that falls back (NaN/zeros) because of an error is counted in the
//! diagnostics and described by one log line, not swallowed.
#![allow(clippy::unwrap_used)]

mod common;

use std::sync::Arc;
use std::sync::atomic::Ordering;

use irfront::diagnostics::Stats;
use irfront::processor::Processor;
use irfront::records::BurstRecord;
use irfront::rig_io::identity_calibration;
use irfront_core::Image;
use irfront_core::grid::Grid;
use irfront_core::pipeline::{FrameMeta, Pipeline};

#[test]
fn a_burst_record_of_another_size_is_counted_and_logged() {
    let (w, h) = (64, 48);
    let rig = common::small_rig(w, h).into_valid().unwrap();
    let pipe = Pipeline::new(&rig, &identity_calibration(w, h)).unwrap();
    let grid = pipe.grid();
    let stats = Arc::new(Stats::default());
    let mut p = Processor::new(pipe, stats.clone());
    let raw = Image::new(w, h, 1000u16);
    let meta = FrameMeta {
        index: 0,
        t_s: 0.0,
        burst: 7,
        freestream_c: -20.0,
    };
    let mut frame = irfront::records::FrameRecord::new(grid.height);
    p.frame(&raw, meta, &mut frame).unwrap();
    // A record sized for another grid: both images fall back.
    let other = Grid {
        width: grid.width + 1,
        ..grid
    };
    let mut rec = BurstRecord::new(&other);
    assert!(p.close_burst(&mut rec));
    assert_eq!(stats.burst_faults.load(Ordering::Relaxed), 2);
    assert_eq!(stats.snapshot().burst_faults, 2);
    let line = p.take_fault_log().unwrap();
    assert!(
        line.contains("burst 7") && line.contains("2 product"),
        "{line}"
    );
    assert!(p.take_fault_log().is_none(), "one line per burst");
    // A record of the right size: nothing counted.
    p.frame(&raw, FrameMeta { burst: 8, ..meta }, &mut frame)
        .unwrap();
    let mut rec = BurstRecord::new(&grid);
    assert!(p.close_burst(&mut rec));
    assert_eq!(stats.burst_faults.load(Ordering::Relaxed), 2);
    assert!(p.take_fault_log().is_none());
}
