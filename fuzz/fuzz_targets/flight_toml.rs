//! The flight configuration of `irfront run`: parsing and validation never panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = irfront::config::FlightConfig::parse(text, Path::new("flight.toml"));
});
