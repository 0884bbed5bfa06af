//! Fuzz target: arbitrary bytes as an MCAP log for the `jackal` profile. Must never panic,
//! allocate without bound or loop; what it reads must be consistent with its counters.
#![no_main]

use std::sync::OnceLock;

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    static PROFILE: OnceLock<cotrate_adapters::profile::Profile> = OnceLock::new();
    let profile = PROFILE.get_or_init(|| load_profile("jackal").expect("bundled profile"));
    if let Ok(log) = McapLog::from_bytes(data, profile) {
        let st = log.stats();
        assert_eq!(log.len() as u64, st.messages_read);
        let mut last = 0;
        for (t, values) in log.messages() {
            assert!(t >= last);
            last = t;
            assert!(values
                .iter()
                .all(|&(c, v)| usize::from(c) < profile.s() && v.is_finite()));
        }
    }
});
