//! On demand: opens the bundle directory named by `IRFRONT_BUNDLE`, pre-checks every
//! frame and plate, and reads them all through the frame-loop reader.
//! `IRFRONT_BUNDLE=/path/to/bundle cargo test -p irfront-bundle --test open_external -- --ignored --nocapture`
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use irfront_bundle::{Bundle, FrameReader};
use irfront_core::Image;

#[test]
#[ignore = "needs IRFRONT_BUNDLE"]
fn open_and_read_an_external_bundle() {
    let root = PathBuf::from(std::env::var("IRFRONT_BUNDLE").unwrap());
    let b = match Bundle::open(&root) {
        Ok(b) => b,
        Err(e) => panic!("{e}"),
    };
    let bad = b.check_frames();
    for e in &bad {
        println!("bad: {e}");
    }
    let (w, h) = (b.rig.camera.width, b.rig.camera.height);
    let mut img = Image::new(w, h, 0u16);
    let mut r = FrameReader::new();
    let t = std::time::Instant::now();
    let mut ok = 0;
    for i in 0..b.frames.len() {
        match r.read_frame(&b, i, &mut img) {
            Ok(()) => ok += 1,
            Err(e) => println!("frame {i}: {e}"),
        }
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / b.frames.len() as f64;
    let temps: Vec<String> = b
        .plate_groups()
        .iter()
        .map(|g| format!("{} °C ×{}", g.temp_c, g.rows.len()))
        .collect();
    println!(
        "{}: {w}x{h}, {} frames ({ok} read, {ms:.2} ms each), {} bursts, plates [{}], {} bad files",
        root.display(),
        b.frames.len(),
        b.bursts().len(),
        temps.join(", "),
        bad.len()
    );
    assert!(bad.is_empty());
    assert_eq!(ok, b.frames.len());
}
