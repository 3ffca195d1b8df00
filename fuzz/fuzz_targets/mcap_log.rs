//! The MCAP reading of `irfront-log`: `read_flight` (summaries and every burst product)
//! and `recover` on any bytes, as a log cut short, bit-flipped or not an MCAP at all.
//! Neither may panic, and neither may allocate beyond what the file itself can hold
//! (a chunk header claiming gigabytes must be an error, not an allocation).
#![no_main]

use irfront_tools::log::read::{Want, read_flight};
use irfront_tools::log::recover::recover;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir();
    let pid = std::process::id();
    let input = dir.join(format!("irfront-fuzz-mcap-{pid}.mcap"));
    let output = dir.join(format!("irfront-fuzz-mcap-{pid}.out.mcap"));
    if std::fs::write(&input, data).is_err() {
        return;
    }
    let paths = [input.clone()];
    let mut bursts = 0usize;
    let _ = read_flight(&paths, Want { products: true }, |_, _| {}, |_, _| {
        bursts += 1;
        Ok(())
    });
    let _ = recover(&input, &output);
    let _ = std::fs::remove_file(&output);
});
