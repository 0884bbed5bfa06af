//! The realtime executive on a simulated log with the latent-distance score metric
//! (`husky-sim`): the replay is bit-identical with a slowed trainer, and every score is in
//! [0, 1] and moves with the terrain.

use std::time::Duration;

use cotrate_adapters::labelled_log::read_labelled_log;
use cotrate_adapters::profile::load_profile;
use cotrate_core::profile::ScoreMetric;
use cotrate_runtime::executive::ExecutiveConfig;
use cotrate_runtime::replay::{run_log, RunOptions};
use cotrate_runtime::trainer::TrainerOptions;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

#[test]
fn sim_log_through_the_executive_with_the_distance_metric() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("husky.mcap");
    let cfg = SimConfig::proprio_only(Robot::Husky, Scenario::Continual, 180.0, 2, 0.1);
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    // Shortened for a debug build: 1 s windows, base training on the first 60 s with the
    // first 50 s (asphalt) as reference, online jobs every 20 s, 3 base epochs.
    let mut profile = load_profile("husky-sim").unwrap();
    assert_eq!(profile.score.metric, ScoreMetric::Distance);
    profile.window.rows = 100;
    profile.window.stride = 25;
    profile.trailing_min_s = 1.0;
    profile.vae.base_epochs = 3;
    profile.schedule.base_train_s = 60.0;
    profile.schedule.reference_end_s = 50.0;
    profile.schedule.online_period_s = 20.0;

    let fast = run_log(&profile, &path, &RunOptions::default(), &mut |_| {}).unwrap();
    let slow_opts = RunOptions {
        exec: ExecutiveConfig {
            trainer: TrainerOptions {
                artificial_delay: Duration::from_millis(100),
                ..TrainerOptions::default()
            },
            ..ExecutiveConfig::default()
        },
        ..RunOptions::default()
    };
    let slow = run_log(&profile, &path, &slow_opts, &mut |_| {}).unwrap();
    assert_eq!(fast.counters, slow.counters);
    assert_eq!(fast.scores, slow.scores);
    assert_eq!(fast.digest, slow.digest);
    let c = &fast.counters;
    assert_eq!(c.messages_dropped, 0, "{c:?}");
    assert!(c.windows_scored > 300, "{c:?}");
    assert!(c.weight_adoptions >= 4, "{c:?}");
    assert!(fast.scores.iter().all(|s| (0.0..=1.0).contains(&s[1])));

    // The scores move with the terrain (score quality itself is measured by `score-eval`).
    let (lo, hi) = fast
        .scores
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), s| {
            (lo.min(s[1]), hi.max(s[1]))
        });
    assert!(hi - lo > 0.1, "scores only span [{lo}, {hi}]");
    // The log is labelled: every terrain it drove on after the reference is named.
    let log = read_labelled_log(&path, &profile).unwrap();
    assert_eq!(log.visit_order[0], "asphalt");
    assert!(log.visit_order.len() >= 3, "{:?}", log.visit_order);
}
