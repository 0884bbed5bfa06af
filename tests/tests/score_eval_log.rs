//! `score-eval --log`: the score-eval protocol on a simulated continual log, labels, visit
//! order and effort taken from the log's ground truth (`/gt/terrain_id`, `/gt/effort_table`).
//!
//! The logs are short (320 s: the 160 s asphalt reference, then 16 s blocks on fields scaled
//! down to fit them, `continual_field_scale`; a terrain counts as visited after
//! `min_visit_s`, 10.24 s with the vibration baseline's window) with a tiny camera and LiDAR
//! so that the simulation stays quick in debug builds; the VAE protocol runs shortened (2
//! base epochs, short sparse windows). The
//! score quality on full 10-minute logs is measured with the release binary (see the issue
//! note), not here.

use std::path::Path;

use cotrate::score_eval::{evaluate, prepare_run, EvalConfig, PreparedRun, SourceKind};
use cotrate_adapters::labelled_log::{read_labelled_log, LabelledLog, EFFORT_TABLE_TOPIC};
use cotrate_adapters::profile::load_profile;
use cotrate_adapters::AdapterError;
use cotrate_core::profile::Profile;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig, SimSummary};

const SECONDS: f64 = 320.0;

fn short_log(robot: Robot, out: &Path) -> SimSummary {
    let cfg = SimConfig::proprio_only(robot, Scenario::Continual, SECONDS, 3, 0.2);
    simulate(&cfg, out, &mut |_| {}).unwrap()
}

/// The profile, shortened: 2 base epochs, 1 s windows every 0.5 s.
fn short_profile(name: &str) -> Profile {
    let mut p = load_profile(name).unwrap();
    p.vae.base_epochs = 2;
    p.window.rows = 100;
    p.window.stride = 50;
    p.trailing_min_s = 1.0;
    p
}

fn prepared(profile: &Profile, log: &LabelledLog) -> Vec<PreparedRun> {
    log.runs
        .iter()
        .enumerate()
        .map(|(i, r)| prepare_run(profile, r, i as u32).unwrap())
        .collect()
}

fn cfg(log: &LabelledLog, source: SourceKind) -> EvalConfig {
    EvalConfig {
        order: log.visit_order.clone(),
        base: 3,
        reference: "asphalt".into(),
        source,
        seed: 0,
        effort: Some(log.effort.clone()),
    }
}

fn check_robot(robot: Robot, profile_name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("{}.mcap", robot.name()));
    let summary = short_log(robot, &path);
    let profile = short_profile(profile_name);
    let log = read_labelled_log(&path, &profile).unwrap();

    // Labels and order come from the log: the sim's own record of where it drove.
    assert!(log.visit_order.len() >= 4, "{:?}", log.visit_order);
    assert_eq!(
        log.visit_order[..4],
        summary.visit_order[..4],
        "visit order follows /gt/terrain_id"
    );
    assert_eq!(log.visit_order[0], "asphalt");
    assert_eq!(log.robot, robot.name());
    assert_eq!(log.effort.len(), 11, "{:?}", log.effort);
    // Min-max effort: every terrain in [0, 1], the easiest 0 and the hardest 1.
    for (name, e) in &log.effort {
        assert!((0.0..=1.0).contains(e), "{name}: {e}");
    }
    let lo = log.effort.values().cloned().fold(f64::MAX, f64::min);
    let hi = log.effort.values().cloned().fold(f64::MIN, f64::max);
    assert_eq!((lo, hi), (0.0, 1.0), "{:?}", log.effort);
    assert!(log.runs.len() >= log.visit_order.len());
    for (k, r) in log.runs.iter().enumerate() {
        assert_eq!(r.run, format!("block{k:02}"));
        assert!(log.effort.contains_key(&r.terrain), "{}", r.terrain);
        assert_eq!(r.streams.len(), profile.s());
        assert_eq!(r.dropped, 0);
    }
    // Blocks are contiguous: consecutive runs differ in terrain.
    for w in log.runs.windows(2) {
        assert_ne!(w[0].terrain, w[1].terrain);
    }
    // The first block (the asphalt reference drive) is about half the log.
    let first = &log.runs[0];
    let t_end = first.streams[0].last().unwrap().0;
    assert!(
        (t_end - SECONDS / 2.0).abs() < 15.0,
        "reference block ends at {t_end} s"
    );

    let runs = prepared(&profile, &log);
    for source in [SourceKind::Vae, SourceKind::Torque] {
        let report = evaluate(&profile, &runs, &cfg(&log, source), &mut |_, _| {}).unwrap();
        let v = serde_json::to_value(&report).unwrap();
        assert_eq!(
            cotrate_tests::sorted_keys(&v),
            cotrate_tests::SCORE_EVAL_KEYS
        );
        assert_eq!(v["source"], source.name());
        let terrains = v["terrains"].as_object().unwrap();
        let mut labels: Vec<&String> = terrains.keys().collect();
        labels.sort();
        let mut want: Vec<&String> = log.visit_order.iter().collect();
        want.sort();
        assert_eq!(labels, want, "JSON terrains = the log's visited terrains");
        for (t, s) in terrains {
            assert_eq!(
                s["effort"].as_f64().unwrap(),
                log.effort[t],
                "effort of {t} from {EFFORT_TABLE_TOPIC}"
            );
            assert!(s["n"].as_u64().unwrap() > 0, "{t} has windows");
        }
        assert_eq!(
            v["steps"].as_array().unwrap().len(),
            log.visit_order.len() - 3 + 1
        );
        for x in [
            report.pairwise_overlap,
            report.average_range,
            report.stability,
            report.pearson_effort,
        ] {
            assert!(x.is_finite(), "{source:?}: {report:?}");
        }
    }
}

#[test]
fn husky_continual_log_through_the_protocol() {
    check_robot(Robot::Husky, "husky-sim");
}

#[test]
fn spot_continual_log_through_the_protocol() {
    check_robot(Robot::Spot, "spot-sim");
}

#[test]
fn a_log_of_the_other_robot_or_without_ground_truth_is_a_clear_error() {
    // A Spot log read with the Husky profile: its topics are missing, named in the error.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spot.mcap");
    let cfg = SimConfig::proprio_only(Robot::Spot, Scenario::Continual, 2.0, 0, 0.5);
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    let e = read_labelled_log(&path, &load_profile("husky-sim").unwrap()).unwrap_err();
    assert!(matches!(e, AdapterError::MissingTopic { .. }), "{e}");
    assert!(e.to_string().contains("spot.mcap"), "{e}");

    // The real Jackal log has no ground truth.
    let jackal = cotrate_tests::jackal_log();
    let e = read_labelled_log(&jackal, &load_profile("jackal").unwrap()).unwrap_err();
    assert!(matches!(e, AdapterError::MissingGroundTruth { .. }), "{e}");
    assert!(
        e.to_string().contains("jackal_imu_odom.mcap") && e.to_string().contains("/gt/"),
        "{e}"
    );
}
