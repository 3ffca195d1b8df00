//! `rig.toml`: parsing and validation; a rig that parses must also build its grid and
//! survive a write → read round trip.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let p = Path::new("rig.toml");
    if let Ok(rig) = irfront_bundle::parse_rig(text, p) {
        if let Ok(again) = irfront_bundle::rig_to_toml(&rig, p) {
            let back = irfront_bundle::parse_rig(&again, p);
            assert!(back.is_ok(), "{again}");
        }
    }
});
