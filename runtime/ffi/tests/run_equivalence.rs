//! The C API fed message by message gives exactly the scores of `cotrate run` (deterministic
//! mode, same profile) on the real Jackal log; bad arguments are error codes.

mod common;

use std::ffi::CString;

use cotrate_adapters::profile::load_profile;
use cotrate_ffi::*;
use cotrate_runtime::replay::{run_log, RunOptions};

#[test]
fn c_api_scores_equal_cotrate_run_on_the_jackal_log() {
    let profile = load_profile("jackal").unwrap();
    let run = run_log(
        &profile,
        &common::jackal_log(),
        &RunOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    assert!(run.scores.len() > 100, "{} scores", run.scores.len());

    let core = common::open(&common::jackal_profile_path());
    assert_eq!(unsafe { cotrate_channel_count(core) }, profile.s() as i32);
    let mut scores = Vec::new();
    for (t, samples) in common::jackal_messages() {
        common::feed(core, t, &samples);
        common::poll(core, &mut scores);
    }
    assert_eq!(unsafe { cotrate_finish(core) }, COTRATE_OK);
    common::poll(core, &mut scores);
    unsafe { cotrate_close(core) };

    common::same_scores(&scores, &run.scores);
}

#[test]
fn bad_arguments_are_error_codes_and_change_nothing() {
    let core = common::open(&common::jackal_profile_path());
    let n = unsafe { cotrate_channel_count(core) } as u32;
    unsafe {
        assert_eq!(cotrate_push(core, 0, 10.0, 1.0), COTRATE_OK);
        assert_eq!(cotrate_push(core, n, 10.0, 1.0), COTRATE_E_CHANNEL);
        assert_eq!(cotrate_push(core, 0, 10.1, f64::NAN), COTRATE_E_NOT_FINITE);
        assert_eq!(
            cotrate_push(core, 0, f64::INFINITY, 1.0),
            COTRATE_E_NOT_FINITE
        );
        assert_eq!(cotrate_push(core, 0, 9.0, 1.0), COTRATE_E_TIME_BACKWARDS);
        let msg = std::ffi::CStr::from_ptr(cotrate_last_error(core))
            .to_str()
            .unwrap();
        assert!(msg.contains("before the previous"), "{msg}");
        // The channel's clock did not move: 10.0 is still accepted.
        assert_eq!(cotrate_push(core, 0, 10.0, 2.0), COTRATE_OK);
        assert_eq!(cotrate_advance(core, f64::NAN), COTRATE_E_NOT_FINITE);
        assert_eq!(cotrate_advance(core, 5.0), COTRATE_OK); // earlier than done: no-op
        let (mut t, mut s) = (0.0, 0.0f32);
        assert_eq!(
            cotrate_poll_score(core, std::ptr::null_mut(), &mut s),
            COTRATE_E_NULL
        );
        assert_eq!(cotrate_poll_score(core, &mut t, &mut s), 0);
        assert_eq!(cotrate_save(core, std::ptr::null()), COTRATE_E_NULL);
        cotrate_close(core);

        // NULL cores.
        let null = std::ptr::null_mut();
        assert_eq!(cotrate_push(null, 0, 1.0, 1.0), COTRATE_E_NULL);
        assert_eq!(cotrate_advance(null, 1.0), COTRATE_E_NULL);
        assert_eq!(cotrate_finish(null), COTRATE_E_NULL);
        assert_eq!(cotrate_channel_count(null), COTRATE_E_NULL);
        assert_eq!(cotrate_poll_score(null, &mut t, &mut s), COTRATE_E_NULL);
        assert!(!cotrate_last_error(null).is_null());
        cotrate_close(null);

        // Open errors: a one-line message, NULL back.
        let mut err = [0 as std::ffi::c_char; 64];
        let bad = CString::new("/nonexistent/profile.toml").unwrap();
        let c = cotrate_open(
            bad.as_ptr(),
            std::ptr::null(),
            1,
            err.as_mut_ptr(),
            err.len(),
        );
        assert!(c.is_null());
        let text = std::ffi::CStr::from_ptr(err.as_ptr()).to_str().unwrap();
        assert!(!text.is_empty() && text.len() < 64, "{text}");
        assert!(cotrate_open(
            std::ptr::null(),
            std::ptr::null(),
            1,
            std::ptr::null_mut(),
            0
        )
        .is_null());
    }
}

#[test]
fn a_checkpoint_saved_through_the_c_api_reopens() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("c.ckpt");
    let ck_c = CString::new(ck.to_str().unwrap()).unwrap();
    let core = common::open(&common::jackal_profile_path());
    for (t, samples) in common::jackal_messages().into_iter().take(2000) {
        common::feed(core, t, &samples);
    }
    assert_eq!(unsafe { cotrate_save(core, ck_c.as_ptr()) }, COTRATE_OK);
    unsafe { cotrate_close(core) };
    let p = CString::new(common::jackal_profile_path().to_str().unwrap()).unwrap();
    let mut err = [0 as std::ffi::c_char; 256];
    let again = unsafe { cotrate_open(p.as_ptr(), ck_c.as_ptr(), 1, err.as_mut_ptr(), err.len()) };
    assert!(!again.is_null(), "{:?}", unsafe {
        std::ffi::CStr::from_ptr(err.as_ptr())
    });
    unsafe { cotrate_close(again) };
}
