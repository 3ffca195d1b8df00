//! The 16-bit TIFF reader: dimensions, decoding into a rig-sized frame (scratch reused
//! across inputs, as the replay does), and the allocating reader checked against the rig.
#![no_main]

use std::cell::RefCell;
use std::path::Path;

use irfront_bundle::{decode_tiff16_into, read_frame_sized};
use irfront_core::Image;
use libfuzzer_sys::fuzz_target;

thread_local! {
    static SCRATCH: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
}

fuzz_target!(|data: &[u8]| {
    let p = Path::new("frames/f.tif");
    let mut dst = Image::new(16, 12, 0u16);
    SCRATCH.with(|s| {
        let _ = decode_tiff16_into(data, p, &mut dst, &mut s.borrow_mut());
    });
    let f = std::env::temp_dir().join(format!("irfront-fuzz-tiff-{}", std::process::id()));
    if std::fs::write(&f, data).is_ok() {
        if let Ok(img) = read_frame_sized(&f, (16, 12)) {
            assert_eq!(img.size(), (16, 12));
        }
    }
});
