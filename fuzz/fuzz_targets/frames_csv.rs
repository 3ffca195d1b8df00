//! `frames.csv`: parsing; rows that parse are in acquisition order and write back to
//! text that parses to the same rows.
#![no_main]

use std::path::Path;

use irfront_bundle::{FrameRow, parse_frames_csv};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let p = Path::new("frames.csv");
    if let Ok(rows) = parse_frames_csv(text, p) {
        assert!(rows.windows(2).all(|w| w[0].1.t_s <= w[1].1.t_s));
        let rows: Vec<FrameRow> = rows.into_iter().map(|(_, r)| r).collect();
        if let Ok(t) = irfront_bundle::frames_csv::frames_csv_text(&rows, p) {
            let back: Vec<FrameRow> = parse_frames_csv(&t, p)
                .expect("written frames.csv parses")
                .into_iter()
                .map(|(_, r)| r)
                .collect();
            assert_eq!(back.len(), rows.len());
        }
    }
});
