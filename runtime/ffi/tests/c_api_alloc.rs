//! Zero allocations on the host's thread inside push / advance / poll after warm-up (the
//! base training hand-over), through the C entry points (timing reads included), with weight
//! adoptions inside the measured stretch; and `cotrate_timing`'s figures and error codes. On a
//! Spot drive with vision, LiDAR and planning: images, clouds, poses, the goal and every poll
//! allocate nothing; scalar messages allocate only when their cycles ran the backbone on a
//! frame (tract's per-inference allocations, the documented exception), counted and printed.

#[macro_use]
mod common;

use std::ffi::CString;

use cotrate_ffi::*;

use common::spot::{self, Input};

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

/// Allocations of the calls of one kind after warm-up, and how many calls.
#[derive(Debug, Default, Clone, Copy)]
struct Tally {
    calls: u64,
    allocations: usize,
}

impl Tally {
    /// One call's allocations (`None`: in the warm-up, not measured).
    fn add(&mut self, allocations: Option<usize>) {
        if let Some(a) = allocations {
            self.calls += 1;
            self.allocations += a;
        }
    }
}

/// Every poll once, as a host does after a scalar message; whether a traversability map was
/// new.
fn poll_everything(core: *mut CotrateCore, buf: &mut PollBuffers) -> bool {
    let (mut t, mut s, mut ns) = (0.0f64, 0.0f32, 0i64);
    let (mut w, mut h, mut n) = (0u32, 0u32, 0usize);
    let mut grid = CotrateGrid::default();
    // SAFETY: a live core and buffers of the capacities passed.
    unsafe {
        while cotrate_poll_score(core, &mut t, &mut s) == 1 {}
        let trav = cotrate_poll_traversability(
            core,
            &mut ns,
            buf.trav.as_mut_ptr(),
            buf.trav.len(),
            &mut w,
            &mut h,
        );
        assert!(trav == 0 || trav == 1, "{trav}");
        let rc = cotrate_poll_costmap(core, &mut grid, buf.cells.as_mut_ptr(), buf.cells.len());
        assert!(rc == 0 || rc == 1, "{rc}");
        let rc = cotrate_poll_path(core, &mut ns, buf.xy.as_mut_ptr(), buf.xy.len() / 2, &mut n);
        assert!(rc == 0 || rc == 1, "{rc}");
        trav == 1
    }
}

/// The host's output buffers (allocated before the measured stretch).
struct PollBuffers {
    trav: Vec<f32>,
    cells: Vec<i8>,
    xy: Vec<f64>,
}

#[test]
fn images_clouds_poses_goal_and_polls_allocate_nothing_after_warmup() {
    let dir = tempfile::tempdir().unwrap();
    let base_train_s = 40.0;
    let log = spot::spot_log(dir.path(), 90.0, (64, 48));
    let (profile, profile_path) = spot::spot_profile(dir.path(), base_train_s);
    let warmup_s = base_train_s + profile.schedule.online_period_s + 5.0;
    let mut inputs = Vec::new();
    let goal = spot::goal_behind_the_end(&profile, &log, 8.0);
    spot::for_each_input(&profile, &log, goal, &mut |i| inputs.push(i));

    let p = CString::new(profile_path.to_str().unwrap()).unwrap();
    let model = CString::new(spot::tiny_model().to_str().unwrap()).unwrap();
    let opts = CotrateOptions {
        struct_size: std::mem::size_of::<CotrateOptions>(),
        profile: p.as_ptr(),
        checkpoint: std::ptr::null(),
        backbone_model: model.as_ptr(),
        deterministic: 1,
        ..CotrateOptions::default()
    };
    let mut err = [0 as std::ffi::c_char; 256];
    // SAFETY: valid options and error buffer.
    let core = unsafe { cotrate_open_with(&opts, err.as_mut_ptr(), err.len()) };
    assert!(!core.is_null(), "{:?}", unsafe {
        std::ffi::CStr::from_ptr(err.as_ptr())
    });
    let camera = profile.camera.as_ref().unwrap();
    let camera_pixels = camera.width as usize * camera.height as usize;
    let cells = {
        let n = profile.map.cells_xy();
        n * n
    };
    let mut buf = PollBuffers {
        // The label grid is at most the camera's pixels.
        trav: vec![0.0; camera_pixels],
        cells: vec![0; cells],
        xy: vec![0.0; 2 * cells],
    };
    let t0 = inputs.iter().find_map(|i| match i {
        Input::Scalars { t_ns, .. } => Some(*t_ns),
        _ => None,
    });
    let t0 = t0.unwrap();
    let (mut bulk, mut quiet, mut inference, mut polls) = (
        Tally::default(),
        Tally::default(),
        Tally::default(),
        Tally::default(),
    );
    let (mut goals, mut messages) = (Tally::default(), 0u64);
    let mut now = t0;
    for input in &inputs {
        let warm = (now - t0) as f64 * 1e-9 > warmup_s;
        let count = |f: &mut dyn FnMut()| {
            if warm {
                Some(common::alloc::allocations_in(f))
            } else {
                f();
                None
            }
        };
        // SAFETY: a live core; every pointer below is valid for the call.
        let mut rc = COTRATE_OK;
        match input {
            Input::Goal([x, y]) => bulk.add(count(&mut || {
                rc = unsafe { cotrate_set_goal(core, *x, *y) }
            })),
            Input::Pose {
                t_ns,
                position,
                xyzw,
            } => bulk.add(count(&mut || {
                rc = unsafe { cotrate_push_pose(core, *t_ns, position.as_ptr(), xyzw.as_ptr()) }
            })),
            Input::Image {
                t_ns,
                width,
                height,
                rgb,
            } => bulk.add(count(&mut || {
                rc = unsafe {
                    cotrate_push_image(
                        core,
                        *t_ns,
                        *width,
                        *height,
                        3 * *width as usize,
                        COTRATE_ENCODING_RGB8,
                        rgb.as_ptr(),
                        rgb.len(),
                    )
                }
            })),
            Input::Cloud { t_ns, xyz } => bulk.add(count(&mut || {
                rc = unsafe { cotrate_push_cloud(core, *t_ns, xyz.as_ptr().cast(), xyz.len()) };
                if rc == COTRATE_E_QUEUE_FULL {
                    rc = COTRATE_OK; // dropped and counted, as `cotrate run` does
                }
            })),
            Input::Scalars { t_ns, samples } => {
                now = *t_ns;
                let step = count(&mut || {
                    for &(ch, v) in samples {
                        let r =
                            unsafe { cotrate_push_ns(core, u32::from(ch), *t_ns, f64::from(v)) };
                        assert_eq!(r, COTRATE_OK);
                    }
                    rc = unsafe { cotrate_advance_ns(core, *t_ns) };
                });
                let mut new_map = false;
                polls.add(count(&mut || new_map = poll_everything(core, &mut buf)));
                if new_map {
                    inference.add(step);
                } else {
                    quiet.add(step);
                }
                // The goal again now and then (the same: the plans do not change).
                messages += 1;
                if messages % 250 == 0 {
                    goals.add(count(&mut || {
                        let r = unsafe { cotrate_set_goal(core, goal[0], goal[1]) };
                        assert_eq!(r, COTRATE_OK);
                    }));
                }
            }
            Input::End => rc = unsafe { cotrate_finish(core) },
        }
        assert_eq!(rc, COTRATE_OK, "{:.80}", format!("{input:?}"));
    }
    unsafe { cotrate_close(core) };
    eprintln!(
        "after {warmup_s} s: bulk {bulk:?}, goals {goals:?}, polls {polls:?}, scalar messages without a backbone \
         run {quiet:?}, with one {inference:?}"
    );
    assert!(
        bulk.calls > 500 && polls.calls > 1000 && inference.calls > 20,
        "{bulk:?} {polls:?} {inference:?}"
    );
    assert!(goals.calls > 10, "{goals:?}");
    assert_eq!(
        bulk.allocations + goals.allocations,
        0,
        "images, clouds, poses, goal"
    );
    assert_eq!(polls.allocations, 0, "polls");
    assert_eq!(
        quiet.allocations, 0,
        "scalar messages whose cycles ran no backbone"
    );
}
