//! `cotrate run --model` on a simulated log (paper, "Visual Traversability Estimation
//! Model", "Continual Terrain Learning"): the vision rate group reads the camera, labels
//! keyframes with the VAE's footprints and trains the head on its own thread; the replay is
//! bit-identical with the head trainer slowed on purpose, and the digest covers the
//! traversability maps (it differs from the same replay without vision).

use std::path::PathBuf;
use std::time::Duration;

use cotrate::executive::ExecutiveConfig;
use cotrate::replay::{run_log, RunOptions};
use cotrate::trainer::TrainerOptions;
use cotrate_adapters::profile::load_profile;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

fn tiny_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/tiny_dinov3.onnx")
}

#[test]
fn vision_run_is_deterministic_under_a_slow_head_trainer() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("husky.mcap");
    let mut cfg = SimConfig::proprio_only(Robot::Husky, Scenario::Continual, 110.0, 2, 4.0);
    cfg.camera_size = (128, 96);
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    // Shortened for a debug build (as `sim_run.rs`): base training on the first 45 s, the
    // reference (asphalt, the first 55 s of the world) up to 42 s, keyframes every 0.25 s.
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
    let opts = |delay_ms: u64| RunOptions {
        exec: ExecutiveConfig {
            vision_model: Some(tiny_model()),
            trainer: TrainerOptions {
                artificial_delay: Duration::from_millis(delay_ms),
                ..TrainerOptions::default()
            },
            ..ExecutiveConfig::default()
        },
        ..RunOptions::default()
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
