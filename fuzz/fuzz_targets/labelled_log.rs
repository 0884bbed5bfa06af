//! Fuzz target: arbitrary bytes as a labelled (simulated) log for the `husky-sim` profile.
//! Must never panic, allocate without bound or loop; what it yields must be consistent:
//! runs are named terrains of the effort table with finite efforts, one stream per channel,
//! finite values.
#![no_main]

use std::sync::OnceLock;

use cotrate_adapters::labelled_log::labelled_log_from_bytes;
use cotrate_adapters::profile::load_profile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    static PROFILE: OnceLock<cotrate_adapters::profile::Profile> = OnceLock::new();
    let profile = PROFILE.get_or_init(|| load_profile("husky-sim").expect("bundled profile"));
    if let Ok(log) = labelled_log_from_bytes(data, profile) {
        assert!(log.effort.values().all(|e| e.is_finite()));
        for t in &log.visit_order {
            assert!(log.effort.contains_key(t));
        }
        for run in &log.runs {
            assert!(log.effort.contains_key(&run.terrain));
            assert_eq!(run.streams.len(), profile.s());
            assert!(run
                .streams
                .iter()
                .all(|s| s.iter().all(|&(t, v)| t.is_finite() && v.is_finite())));
        }
    }
});
