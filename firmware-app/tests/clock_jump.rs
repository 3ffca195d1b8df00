//! A system clock stepped back and forward in flight does not reorder or lose bursts:
//! burst times come from the source and intervals from the monotonic clock; the MCAP
//! sink's file names and attachment times come from a run clock that reads the wall
//! time once and then advances monotonically. The wall clock is injected here (the
//! machine's clock is not touched).
#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use irfront::mcap_log::clock::WallClock;
use irfront::mcap_log::{McapOptions, McapSink, McapTarget, RunInfo};
use irfront::records::BurstRecord;
use irfront::sink::RecordSink;
use irfront_core::grid::Grid;

/// A wall clock the test steps by hand (ns since the epoch).
struct Stepped(Arc<AtomicU64>);

impl WallClock for Stepped {
    fn now_ns(&self) -> u64 {
        self.0.load(Ordering::SeqCst)
    }
}

#[test]
fn rotated_files_keep_burst_order_across_clock_steps() {
    let dir = common::scratch("clock-jump");
    let rig = common::small_rig(64, 48);
    let grid = Grid::from(&rig.grid);
    let wall = Arc::new(AtomicU64::new(1_800_000_000_000_000_000));
    let mut sink = McapSink::create_with_clock(
        McapOptions {
            target: McapTarget::Rotating {
                dir: dir.join("mcap"),
                // A new file after every burst.
                max_bytes: 1,
                max_age: Duration::from_secs(3600),
            },
            chunk_bytes: 1 << 20,
            flush_interval: Duration::from_secs(1),
            low_water_bytes: 0,
        },
        grid,
        RunInfo::default(),
        &Stepped(wall.clone()),
    )
    .unwrap();
    let mut rec = BurstRecord::new(&grid);
    for b in 0..6 {
        // The system time jumps an hour back, then two forward, then back again.
        let step: i64 = [0, -3600, 7200, -7200, 3600, -1][b];
        let now = wall.load(Ordering::SeqCst) as i64 + step * 1_000_000_000;
        wall.store(now as u64, Ordering::SeqCst);
        rec.summary.burst = b as i64;
        rec.summary.t_start_s = 10.0 * b as f64;
        rec.summary.t_end_s = 10.0 * b as f64 + 1.0;
        sink.burst(&rec).unwrap();
    }
    sink.finish().unwrap();
    let files: Vec<PathBuf> = sink.files().to_vec();
    assert!(files.len() >= 6, "{files:?}");
    // Sorted by name (as a ground tool lists them) = the order they were written.
    let mut by_name = files.clone();
    by_name.sort();
    assert_eq!(by_name, files);
    // Every burst summary once, in order, over the files in name order.
    if common::peers_or_skip(&["python3"]) {
        let mut bursts = Vec::new();
        for f in &by_name {
            let m = common::read_mcap(f, false);
            for s in m["summary_burst"].as_array().unwrap() {
                bursts.push(s[0].as_i64().unwrap());
            }
        }
        assert_eq!(bursts, (0..6).collect::<Vec<_>>());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
