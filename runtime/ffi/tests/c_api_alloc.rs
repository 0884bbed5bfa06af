//! Zero allocations on the host's thread inside push / advance / poll after warm-up (the
//! base training hand-over), through the C entry points (timing reads included), with weight
//! adoptions inside the measured stretch; and `cotrate_timing`'s figures and error codes.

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
            let mut timing = CotrateTiming::default();
            // SAFETY: a live core and a writable out value.
            let rc = unsafe { cotrate_timing(core, COTRATE_GROUP_PROPRIO, &mut timing) };
            assert!(rc == 0 || rc == 1, "{rc}"); // 0 before the first cycle
        };
        if t - t0 > warmup_s {
            allocations += common::alloc::allocations_in(step);
            measured += 1;
        } else {
            step();
        }
    }
    check_timing(core, messages.len() as u64);
    unsafe { cotrate_close(core) };
    assert!(measured > 1000, "{measured} messages measured");
    assert!(scores.len() > 100, "{} scores", scores.len());
    assert_eq!(
        allocations, 0,
        "allocations inside the C calls after warm-up"
    );
}

/// The figures after a whole log, and the error codes of bad arguments.
fn check_timing(core: *mut CotrateCore, messages: u64) {
    let mut t = CotrateTiming::default();
    // SAFETY: a live core; `t` is writable.
    unsafe {
        assert_eq!(cotrate_timing(core, COTRATE_GROUP_PROPRIO, &mut t), 1);
        assert!(t.cycles > messages / 10, "{t:?}");
        assert!(
            t.p50_us > 0.0 && t.p50_us <= t.p99_us && t.p99_us <= t.max_us,
            "{t:?}"
        );
        assert_eq!(
            t.budget_us, 20_000.0,
            "default budget: the 50 Hz base period"
        );
        assert_eq!(cotrate_timing(core, COTRATE_GROUP_CYCLE, &mut t), 1);
        // The Jackal profile has no camera and no LiDAR: those groups never run.
        assert_eq!(cotrate_timing(core, COTRATE_GROUP_VISION, &mut t), 0);
        assert_eq!(t.cycles, 0);
        assert_eq!(
            cotrate_timing(core, COTRATE_TIMING_GROUPS, &mut t),
            COTRATE_E_GROUP
        );
        assert_eq!(
            cotrate_timing(core, 0, std::ptr::null_mut()),
            COTRATE_E_NULL
        );
        assert_eq!(
            cotrate_timing(std::ptr::null_mut(), 0, &mut t),
            COTRATE_E_NULL
        );
    }
    assert_eq!(
        cotrate_runtime::timing::GROUP_NAMES,
        ["proprio", "learning", "vision", "lidar", "planning", "cycle"],
        "COTRATE_GROUP_* follow the executive's groups"
    );
}
