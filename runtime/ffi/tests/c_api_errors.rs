//! The entry points beyond scalar samples refuse bad arguments with their typed codes and
//! change nothing: NULL cores and pointers, an unknown options size, inputs for a stage the
//! core does not have, images of a bad encoding, size or layout, negative stamps, buffers
//! too small (the size needed is reported), non-finite poses and goals.

mod common;

use std::ffi::{c_char, CStr, CString};
use std::ptr::{null, null_mut};

use cotrate_ffi::*;

fn options(profile: &CStr, model: Option<&CStr>) -> CotrateOptions {
    CotrateOptions {
        struct_size: std::mem::size_of::<CotrateOptions>(),
        profile: profile.as_ptr(),
        checkpoint: null(),
        backbone_model: model.map_or(null(), CStr::as_ptr),
        deterministic: 1,
        ..CotrateOptions::default()
    }
}

fn open(opts: &CotrateOptions) -> Result<*mut CotrateCore, String> {
    let mut err = [0 as c_char; 256];
    // SAFETY: valid options and error buffer.
    let core = unsafe { cotrate_open_with(opts, err.as_mut_ptr(), err.len()) };
    if core.is_null() {
        // SAFETY: NUL-terminated by the call.
        return Err(unsafe { CStr::from_ptr(err.as_ptr()) }
            .to_string_lossy()
            .into_owned());
    }
    Ok(core)
}

fn message(core: *mut CotrateCore) -> String {
    // SAFETY: a live core.
    unsafe { CStr::from_ptr(cotrate_last_error(core)) }
        .to_string_lossy()
        .into_owned()
}

#[test]
fn options_size_is_checked() {
    let p = CString::new(common::jackal_profile_path().to_str().unwrap()).unwrap();
    let mut opts = options(&p, None);
    for bad in [0, 8, std::mem::size_of::<CotrateOptions>() + 8] {
        opts.struct_size = bad;
        let e = open(&opts).unwrap_err();
        assert!(e.contains("struct_size"), "{e}");
    }
    // SAFETY: NULL options are refused.
    assert!(unsafe { cotrate_open_with(null(), null_mut(), 0) }.is_null());
    opts.struct_size = std::mem::size_of::<CotrateOptions>();
    let core = open(&opts).unwrap();
    unsafe { cotrate_close(core) };
}

#[test]
fn a_core_without_vision_or_lidar_refuses_their_inputs() {
    let p = CString::new(common::jackal_profile_path().to_str().unwrap()).unwrap();
    let core = open(&options(&p, None)).unwrap();
    let (pos, q) = ([0.0; 3], [0.0, 0.0, 0.0, 1.0]);
    let (mut ns, mut w, mut h, mut n) = (0i64, 0u32, 0u32, 0usize);
    let mut grid = CotrateGrid::default();
    let mut values = [0f32; 4];
    let xyz = [0f32; 6];
    let rgb = [0u8; 12];
    // SAFETY: a live core and valid buffers.
    unsafe {
        assert_eq!(
            cotrate_push_image(core, 1, 2, 2, 6, COTRATE_ENCODING_RGB8, rgb.as_ptr(), 12),
            COTRATE_E_NO_STAGE
        );
        assert!(
            message(core).contains("backbone_model"),
            "{}",
            message(core)
        );
        assert_eq!(
            cotrate_push_cloud(core, 1, xyz.as_ptr(), 2),
            COTRATE_E_NO_STAGE
        );
        // The Jackal profile has a `[pose]` (no camera, no LiDAR).
        assert_eq!(
            cotrate_push_pose(core, 1, pos.as_ptr(), q.as_ptr()),
            COTRATE_OK
        );
        assert_eq!(cotrate_set_goal(core, 1.0, 2.0), COTRATE_E_NO_STAGE);
        assert_eq!(
            cotrate_poll_traversability(core, &mut ns, values.as_mut_ptr(), 4, &mut w, &mut h),
            COTRATE_E_NO_STAGE
        );
        assert_eq!(
            cotrate_poll_costmap(core, &mut grid, null_mut(), 0),
            COTRATE_E_NO_STAGE
        );
        assert_eq!(
            cotrate_poll_path(core, &mut ns, null_mut(), 0, &mut n),
            COTRATE_E_NO_STAGE
        );
        // The nanosecond scalar entry points work on any profile.
        assert_eq!(cotrate_push_ns(core, 0, 10_000_000_000, 1.0), COTRATE_OK);
        assert_eq!(
            cotrate_push_ns(core, 0, 9_000_000_000, 1.0),
            COTRATE_E_TIME_BACKWARDS
        );
        assert_eq!(cotrate_advance_ns(core, 10_500_000_000), COTRATE_OK);
        let mut digest = [0 as c_char; COTRATE_DIGEST_LEN];
        assert_eq!(
            cotrate_digest(core, digest.as_mut_ptr(), 4),
            COTRATE_E_BUFFER_TOO_SMALL
        );
        assert_eq!(
            cotrate_digest(core, digest.as_mut_ptr(), digest.len()),
            COTRATE_OK
        );
        assert_eq!(
            CStr::from_ptr(digest.as_ptr()).to_bytes().len(),
            COTRATE_DIGEST_LEN - 1
        );
        cotrate_close(core);

        let null = null_mut();
        assert_eq!(cotrate_push_ns(null, 0, 1, 1.0), COTRATE_E_NULL);
        assert_eq!(cotrate_advance_ns(null, 1), COTRATE_E_NULL);
        assert_eq!(
            cotrate_push_image(null, 1, 2, 2, 6, 0, rgb.as_ptr(), 12),
            COTRATE_E_NULL
        );
        assert_eq!(cotrate_push_cloud(null, 1, xyz.as_ptr(), 2), COTRATE_E_NULL);
        assert_eq!(
            cotrate_push_pose(null, 1, pos.as_ptr(), q.as_ptr()),
            COTRATE_E_NULL
        );
        assert_eq!(cotrate_set_goal(null, 1.0, 2.0), COTRATE_E_NULL);
        assert_eq!(
            cotrate_poll_costmap(null, &mut grid, null_mut(), 0),
            COTRATE_E_NULL
        );
        assert_eq!(
            cotrate_poll_path(null, &mut ns, null_mut(), 0, &mut n),
            COTRATE_E_NULL
        );
        assert_eq!(
            cotrate_digest(null, digest.as_mut_ptr(), digest.len()),
            COTRATE_E_NULL
        );
    }
}

#[test]
fn a_full_core_refuses_bad_images_poses_clouds_goals_and_small_buffers() {
    let dir = tempfile::tempdir().unwrap();
    let (profile, path) = common::spot::spot_profile(dir.path(), 40.0);
    let camera = profile.camera.clone().unwrap();
    let p = CString::new(path.to_str().unwrap()).unwrap();
    let model = CString::new(common::spot::tiny_model().to_str().unwrap()).unwrap();
    let core = open(&options(&p, Some(&model))).unwrap();
    let (cw, ch) = (camera.width, camera.height);
    let big = vec![0u8; 3 * (cw as usize + 1) * ch as usize];
    let pos = [1.0, 2.0, 0.0];
    let q = [0.0, 0.0, 0.0, 1.0];
    // SAFETY: a live core; buffers at least as long as the lengths passed.
    unsafe {
        let image = |ns, w, h, stride, enc, len| {
            cotrate_push_image(core, ns, w, h, stride, enc, big.as_ptr(), len)
        };
        assert_eq!(image(1, 4, 4, 12, COTRATE_ENCODING_RGB8, 48), COTRATE_OK);
        assert_eq!(image(1, 4, 4, 4, COTRATE_ENCODING_MONO8, 16), COTRATE_OK);
        assert_eq!(
            image(1, 4, 4, 12, COTRATE_ENCODING_BGR8, 47),
            COTRATE_E_IMAGE_LAYOUT
        );
        assert_eq!(
            image(1, 4, 4, 11, COTRATE_ENCODING_RGB8, 48),
            COTRATE_E_IMAGE_LAYOUT
        );
        assert_eq!(image(1, 4, 4, 12, 9, 48), COTRATE_E_ENCODING);
        assert_eq!(
            image(1, 0, 4, 12, COTRATE_ENCODING_RGB8, 48),
            COTRATE_E_IMAGE_SIZE
        );
        let stride = 3 * (cw as usize + 1);
        assert_eq!(
            image(1, cw + 1, ch, stride, COTRATE_ENCODING_RGB8, big.len()),
            COTRATE_E_IMAGE_SIZE
        );
        assert!(
            message(core).contains(&format!("{cw} x {ch}")),
            "{}",
            message(core)
        );
        assert_eq!(
            image(-1, 4, 4, 12, COTRATE_ENCODING_RGB8, 48),
            COTRATE_E_STAMP
        );
        assert_eq!(
            cotrate_push_image(core, 1, 4, 4, 12, 0, null(), 48),
            COTRATE_E_NULL
        );

        assert_eq!(
            cotrate_push_pose(core, 2_000, pos.as_ptr(), q.as_ptr()),
            COTRATE_OK
        );
        assert_eq!(
            cotrate_push_pose(core, 1_000, pos.as_ptr(), q.as_ptr()),
            COTRATE_E_TIME_BACKWARDS
        );
        let zero = [0.0; 4];
        assert_eq!(
            cotrate_push_pose(core, 3_000, pos.as_ptr(), zero.as_ptr()),
            COTRATE_E_NOT_FINITE
        );
        let nan = [f64::NAN, 0.0, 0.0];
        assert_eq!(
            cotrate_push_pose(core, 3_000, nan.as_ptr(), q.as_ptr()),
            COTRATE_E_NOT_FINITE
        );
        assert_eq!(
            cotrate_push_pose(core, 3_000, null(), q.as_ptr()),
            COTRATE_E_NULL
        );
        assert_eq!(
            cotrate_push_pose(core, -3, pos.as_ptr(), q.as_ptr()),
            COTRATE_E_STAMP
        );

        let xyz = [1.0f32, 0.0, 0.0, f32::NAN, 0.0, 0.0];
        assert_eq!(cotrate_push_cloud(core, 2_000, xyz.as_ptr(), 2), COTRATE_OK);
        assert_eq!(cotrate_push_cloud(core, 2_000, null(), 0), COTRATE_OK);
        // A third cloud before a LiDAR cycle: queued to the map lane, which drops and counts
        // it (`clouds_queue_full`), as `cotrate run` does.
        assert_eq!(cotrate_push_cloud(core, 2_000, xyz.as_ptr(), 2), COTRATE_OK);
        assert_eq!(cotrate_push_cloud(core, 2_000, null(), 2), COTRATE_E_NULL);

        assert_eq!(cotrate_set_goal(core, f64::NAN, 1.0), COTRATE_E_NOT_FINITE);
        assert_eq!(cotrate_set_goal(core, 6.0, 0.0), COTRATE_OK);

        // Nothing polled yet: nothing new.
        let (mut ns, mut w, mut h, mut n) = (0i64, 0u32, 0u32, 0usize);
        let mut grid = CotrateGrid::default();
        let mut v = [0f32; 1];
        assert_eq!(
            cotrate_poll_traversability(core, &mut ns, v.as_mut_ptr(), 1, &mut w, &mut h),
            0
        );
        assert_eq!(cotrate_poll_costmap(core, &mut grid, null_mut(), 0), 0);
        assert_eq!(cotrate_poll_path(core, &mut ns, null_mut(), 0, &mut n), 0);
        // The clock starts at 0. Poses every 0.1 s and a flat patch of ground 0.72 m below the LiDAR at 0.5 s:
        // the planning cycles at 1 s and 2 s cut a 2.5-D map of it and plan to the goal.
        for k in 1..=30 {
            let rc = cotrate_push_pose(core, 100_000_000 * k, pos.as_ptr(), q.as_ptr());
            assert_eq!(rc, COTRATE_OK);
        }
        assert_eq!(cotrate_advance_ns(core, 0), COTRATE_OK);
        assert_eq!(cotrate_advance_ns(core, 300_000_000), COTRATE_OK);
        let ground: Vec<f32> = (0..41 * 41)
            .flat_map(|i| {
                [
                    (i % 41) as f32 * 0.2 - 4.0,
                    (i / 41) as f32 * 0.2 - 4.0,
                    -0.72,
                ]
            })
            .collect();
        let rc = cotrate_push_cloud(core, 500_000_000, ground.as_ptr(), ground.len() / 3);
        assert_eq!(rc, COTRATE_OK);
        assert_eq!(cotrate_advance_ns(core, 2_050_000_000), COTRATE_OK);
        assert_eq!(
            cotrate_poll_costmap(core, &mut grid, null_mut(), 0),
            COTRATE_E_BUFFER_TOO_SMALL
        );
        let n_cells = profile.map.cells_xy();
        assert_eq!(
            (grid.width as usize, grid.height as usize),
            (n_cells, n_cells)
        );
        let mut cells = vec![0i8; n_cells * n_cells];
        assert_eq!(
            cotrate_poll_costmap(core, &mut grid, cells.as_mut_ptr(), cells.len()),
            1
        );
        assert_eq!(grid.resolution, profile.map.resolution_m);
        assert_eq!(grid.stamp_ns, 2_000_000_000, "the planning cycle at 2 s");
        assert!(cells.contains(&-1), "cells outside the patch are unknown");
        assert!(
            cells.iter().any(|c| (0..100).contains(c)),
            "the patch is ground"
        );
        assert_eq!(
            cotrate_poll_costmap(core, &mut grid, cells.as_mut_ptr(), cells.len()),
            0
        );
        let rc = cotrate_poll_path(core, &mut ns, null_mut(), 0, &mut n);
        if rc == COTRATE_E_BUFFER_TOO_SMALL {
            assert!(n > 0);
            let mut xy = vec![0.0; 2 * n];
            assert_eq!(
                cotrate_poll_path(core, &mut ns, xy.as_mut_ptr(), n, &mut n),
                1
            );
        } else {
            assert_eq!((rc, n), (1, 0), "a plan without a path: {}", message(core));
        }
        assert_eq!(ns, 2_000_000_000, "planned at 2 s");
        assert_eq!(cotrate_poll_path(core, &mut ns, null_mut(), 0, &mut n), 0);
        cotrate_close(core);
    }
}

#[test]
fn lanes_are_checked_and_only_external_lanes_are_stepped() {
    let p = CString::new(common::jackal_profile_path().to_str().unwrap()).unwrap();
    let mut opts = options(&p, None);
    opts.lanes = 7;
    let e = open(&opts).unwrap_err();
    assert!(e.contains("lane 7"), "{e}");
    // A bad nice value through the placement fields is the profile's typed error.
    opts.lanes = COTRATE_LANES_THREADS;
    opts.lane_placement = 1;
    opts.perception_nice = 40;
    let e = open(&opts).unwrap_err();
    assert!(e.contains("timing.perception_nice"), "{e}");
    opts.perception_nice = 5;
    // SAFETY: NULL is refused.
    assert_eq!(
        unsafe { cotrate_step_lane(null(), COTRATE_LANE_MAP, 0) },
        COTRATE_E_NULL as i64
    );
    for (mode, want) in [
        (COTRATE_LANES_THREADS, COTRATE_E_LANE as i64),
        // Jackal has neither camera nor LiDAR: no external lane to step either.
        (COTRATE_LANES_EXTERNAL, COTRATE_E_LANE as i64),
    ] {
        opts.lanes = mode;
        let core = open(&opts).unwrap();
        // SAFETY: a live core.
        unsafe {
            assert_eq!(cotrate_step_lane(core, COTRATE_LANE_PERCEPTION, 0), want);
            assert_eq!(cotrate_step_lane(core, 9, 0), COTRATE_E_LANE as i64);
            cotrate_close(core);
        }
    }
}
