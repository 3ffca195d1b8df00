//! The 16-bit PGM reader: header parsing, decoding into a rig-sized frame, and the
//! allocating reader, which must check the header against the rig before allocating.
#![no_main]

use std::path::Path;

use irfront_bundle::{decode_pgm16_into, parse_pgm_header, read_frame_sized};
use irfront_core::Image;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = Path::new("frames/f.pgm");
    if let Ok(h) = parse_pgm_header(data, p) {
        assert!(h.data_offset <= data.len());
    }
    let mut dst = Image::new(16, 12, 0u16);
    let _ = decode_pgm16_into(data, p, &mut dst);
    // Through a file, as the replay reads it: the size comes from the rig.
    let f = std::env::temp_dir().join(format!("irfront-fuzz-pgm-{}", std::process::id()));
    if std::fs::write(&f, data).is_ok() {
        if let Ok(img) = read_frame_sized(&f, (16, 12)) {
            assert_eq!(img.size(), (16, 12));
        }
        let mut r = irfront_bundle::FrameReader::new();
        let _ = r.read_into(&f, &mut dst);
    }
});
