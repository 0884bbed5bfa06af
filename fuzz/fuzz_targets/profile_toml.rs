//! Fuzz target: arbitrary text as a robot profile. Parsing and validation must never panic;
//! a profile that passes has at least one channel and one row.
#![no_main]

use cotrate_adapters::profile::parse_profile_str;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(p) = parse_profile_str(text, "fuzz") {
        assert!(p.s() >= 1 && p.w() >= 1);
    }
});
