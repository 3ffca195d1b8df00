//! `calibration/plates.csv`: parsing never panics; parsed rows name relative files.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(rows) = irfront_bundle::parse_plates_csv(text, Path::new("calibration/plates.csv")) {
        for (_, r) in rows {
            assert!(!Path::new(&r.file).is_absolute(), "{}", r.file);
            assert!(r.temp_c.is_finite());
        }
    }
});
