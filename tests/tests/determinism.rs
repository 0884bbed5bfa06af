//! Replay determinism: the same log replayed twice — once with the trainer thread slowed on
//! purpose — gives the same output digest and the same scores, bit for bit.

use std::time::Duration;

use cotrate_adapters::profile::load_profile;
use cotrate_runtime::executive::ExecutiveConfig;
use cotrate_runtime::replay::{run_log, RunOptions};
use cotrate_runtime::trainer::TrainerOptions;
use cotrate_tests::jackal_log;

#[test]
fn slow_trainer_same_digest() {
    let profile = load_profile("jackal").unwrap();
    let fast = run_log(&profile, &jackal_log(), &RunOptions::default(), &mut |_| {}).unwrap();
    let slow_opts = RunOptions {
        exec: ExecutiveConfig {
            trainer: TrainerOptions {
                artificial_delay: Duration::from_millis(150),
                ..TrainerOptions::default()
            },
            ..ExecutiveConfig::default()
        },
        ..RunOptions::default()
    };
    let slow = run_log(&profile, &jackal_log(), &slow_opts, &mut |_| {}).unwrap();
    assert!(fast.counters.windows_scored > 100, "{:?}", fast.counters);
    assert!(fast.counters.weight_adoptions >= 2, "{:?}", fast.counters);
    assert_eq!(fast.counters, slow.counters);
    assert_eq!(fast.scores, slow.scores);
    assert_eq!(fast.digest, slow.digest);
}

#[test]
fn different_seed_different_digest() {
    let profile = load_profile("jackal").unwrap();
    let a = run_log(&profile, &jackal_log(), &RunOptions::default(), &mut |_| {}).unwrap();
    let opts = RunOptions {
        exec: ExecutiveConfig {
            seed: 7,
            ..ExecutiveConfig::default()
        },
        ..RunOptions::default()
    };
    let b = run_log(&profile, &jackal_log(), &opts, &mut |_| {}).unwrap();
    assert_ne!(
        a.digest, b.digest,
        "the digest must depend on the learned weights"
    );
}

/// Live mode never waits for the trainer: with every job made 8 s late, a replay (which runs
/// far faster than real time) finishes without adopting the late weights. Deterministic mode
/// waits for and adopts every job (`slow_trainer_same_digest`).
#[test]
fn live_mode_never_waits_for_a_late_trainer() {
    use cotrate_runtime::executive::Mode;
    let profile = load_profile("jackal").unwrap();
    let live = RunOptions {
        exec: ExecutiveConfig {
            mode: Mode::Live,
            trainer: TrainerOptions {
                artificial_delay: Duration::from_secs(8),
                ..TrainerOptions::default()
            },
            ..ExecutiveConfig::default()
        },
        ..RunOptions::default()
    };
    let r = run_log(&profile, &jackal_log(), &live, &mut |_| {}).unwrap();
    assert_eq!(r.counters.messages_read, 6121);
    assert_eq!(r.counters.weight_adoptions, 0, "{:?}", r.counters);
    assert_eq!(
        r.counters.windows_scored, 0,
        "no weights adopted yet, so no scores"
    );
}
