//! Zero allocations on the host's thread inside push / advance / poll after warm-up (the
//! base training hand-over), through the C entry points, with weight adoptions inside the
//! measured stretch.

#[macro_use]
mod common;

use cotrate_ffi::*;

install_counting_allocator!();

#[test]
fn c_entry_points_allocate_nothing_after_warmup() {
    let profile = cotrate_adapters::profile::load_profile("jackal").unwrap();
    let warmup_s = profile.schedule.base_train_s + profile.schedule.online_period_s + 2.0;
    let messages = common::jackal_messages();
    let t0 = messages[0].0;
    let core = common::open(&common::jackal_profile_path());
    let mut scores = Vec::with_capacity(messages.len());
    let mut allocations = 0;
    let mut measured = 0;
    for (t, samples) in &messages {
        let mut step = || {
            common::feed(core, *t, samples);
            common::poll(core, &mut scores);
        };
        if t - t0 > warmup_s {
            allocations += common::alloc::allocations_in(step);
            measured += 1;
        } else {
            step();
        }
    }
    unsafe { cotrate_close(core) };
    assert!(measured > 1000, "{measured} messages measured");
    assert!(scores.len() > 100, "{} scores", scores.len());
    assert_eq!(
        allocations, 0,
        "allocations inside the C calls after warm-up"
    );
}
