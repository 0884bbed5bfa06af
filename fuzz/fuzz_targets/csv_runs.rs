//! Fuzz target: arbitrary bytes as a BorealTC CSV file. Parsing must never panic, and every
//! kept stream must be finite with strictly increasing time.
#![no_main]

use std::path::Path;

use cotrate_adapters::csv_runs::parse_csv_streams;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let cols = [("wx", "wx"), ("az", "az"), ("curL", "curL")];
    for wanted in [&cols[..2], &cols[2..]] {
        if let Ok(out) = parse_csv_streams(data, Path::new("fuzz.csv"), wanted) {
            for s in &out.streams {
                assert_eq!(s.len(), out.streams[0].len());
                assert!(s.windows(2).all(|w| w[1].0 > w[0].0));
                assert!(s.iter().all(|&(t, v)| t.is_finite() && v.is_finite()));
            }
        }
    }
});
