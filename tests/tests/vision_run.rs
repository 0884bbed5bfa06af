//! `cotrate run --model` on a simulated log (paper, "Visual Traversability Estimation
//! Model", "Continual Terrain Learning"): the vision rate group reads the camera, labels
//! keyframes with the VAE's footprints and trains the head on its own thread; the replay is
//! bit-identical with the head trainer slowed on purpose, and the digest covers the
//! traversability maps (it differs from the same replay without vision); a run stopped
//! mid-log with a checkpoint and resumed from it ends as the uninterrupted run (the
//! checkpoint carries the head, `F_A`, `B^R` and the keyframe store).

use std::path::{Path, PathBuf};
use std::time::Duration;

use cotrate_adapters::profile::load_profile;
use cotrate_core::profile::Profile;
use cotrate_runtime::executive::ExecutiveConfig;
use cotrate_runtime::replay::{run_log, RunOptions};
use cotrate_runtime::trainer::TrainerOptions;
use cotrate_runtime::RuntimeError;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

fn tiny_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/tiny_dinov3.onnx")
}

/// A 110 s husky continual world with a 128 x 96 camera at 4 Hz.
fn husky_log(dir: &Path) -> PathBuf {
    let path = dir.join("husky.mcap");
    let mut cfg = SimConfig::proprio_only(Robot::Husky, Scenario::Continual, 110.0, 2, 4.0);
    cfg.camera_size = (128, 96);
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    path
}

/// Shortened for a debug build (as `sim_run.rs`): base training on the first 45 s, the
/// reference (asphalt, the first 55 s of the world) up to 42 s, keyframes every 0.25 s.
fn short_profile() -> Profile {
    let mut profile = load_profile("husky-sim").unwrap();
    profile.window.rows = 100;
    profile.window.stride = 25;
    profile.trailing_min_s = 1.0;
    profile.vae.base_epochs = 3;
    profile.schedule.base_train_s = 45.0;
    profile.schedule.reference_end_s = 42.0;
    profile.schedule.online_period_s = 20.0;
    profile.vision.keyframe_spacing_s = 0.25;
    profile.vision.keyframe_capacity = 64;
    profile
}

fn with_model(opts: RunOptions) -> RunOptions {
    RunOptions {
        exec: ExecutiveConfig {
            vision_model: Some(tiny_model()),
            ..opts.exec
        },
        ..opts
    }
}

#[test]
fn vision_run_is_deterministic_under_a_slow_head_trainer() {
    let dir = tempfile::tempdir().unwrap();
    let path = husky_log(dir.path());
    let profile = short_profile();
    let opts = |delay_ms: u64| {
        with_model(RunOptions {
            exec: ExecutiveConfig {
                trainer: TrainerOptions {
                    artificial_delay: Duration::from_millis(delay_ms),
                    ..TrainerOptions::default()
                },
                ..ExecutiveConfig::default()
            },
            ..RunOptions::default()
        })
    };
    let fast = run_log(&profile, &path, &opts(0), &mut |_| {}).unwrap();
    let slow = run_log(&profile, &path, &opts(120), &mut |_| {}).unwrap();
    let c = &fast.counters;
    assert_eq!(fast.counters, slow.counters);
    assert_eq!(fast.digest, slow.digest);
    assert!(c.frames_read >= 440, "{c:?}");
    assert!(c.frames_dropped < 5, "{c:?}");
    assert!(c.footprint_labels > 100, "{c:?}");
    assert!(c.head_adoptions >= 2 && c.head_train_steps >= 8, "{c:?}");
    let blind = run_log(&profile, &path, &RunOptions::default(), &mut |_| {}).unwrap();
    assert_eq!(blind.counters.frames_read, 0);
    assert_eq!(
        blind.scores, fast.scores,
        "vision does not touch the proprio path"
    );
    assert_ne!(blind.digest, fast.digest, "the digest covers the maps");
}

#[test]
fn vision_resume_matches_uninterrupted() {
    let dir = tempfile::tempdir().unwrap();
    let path = husky_log(dir.path());
    let profile = short_profile();
    let full = run_log(
        &profile,
        &path,
        &with_model(RunOptions::default()),
        &mut |_| {},
    )
    .unwrap();
    let t_first = full.scores.first().expect("scores")[0];
    let ck = dir.path().join("mid.ckpt");
    // Stop after the head has been trained and adopted, with keyframes waiting for labels.
    let first = run_log(
        &profile,
        &path,
        &with_model(RunOptions {
            save: Some(ck.clone()),
            until_s: Some(t_first + 27.3),
            ..RunOptions::default()
        }),
        &mut |_| {},
    )
    .unwrap();
    let (fc, c) = (&first.counters, &full.counters);
    assert!(
        fc.head_adoptions >= 1 && fc.head_adoptions < c.head_adoptions,
        "{fc:?}"
    );
    assert!(fc.frames_read < c.frames_read, "{fc:?}");
    let resume = RunOptions {
        checkpoint_in: Some(ck.clone()),
        ..RunOptions::default()
    };
    let second = run_log(&profile, &path, &with_model(resume.clone()), &mut |_| {}).unwrap();
    let mut joined = first.scores.clone();
    joined.extend_from_slice(&second.scores);
    assert_eq!(joined, full.scores);
    assert_eq!(second.counters, full.counters);
    assert_eq!(
        second.digest, full.digest,
        "maps after the resume are the same"
    );
    // Resuming a vision checkpoint without the backbone is refused, not silently blind.
    let blind = run_log(&profile, &path, &resume, &mut |_| {});
    assert!(
        matches!(blind, Err(RuntimeError::CheckpointVision { .. })),
        "{:?}",
        blind.err()
    );
}
