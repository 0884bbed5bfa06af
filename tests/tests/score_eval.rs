//! The score-eval protocol on the real BorealTC runs: JSON contract (exact keys), the
//! effort reference, the baselines, and a shortened VAE protocol end to end.

use cotrate::score_eval::{evaluate, prepare_run, EvalConfig, PreparedRun, SourceKind};
use cotrate_adapters::csv_runs::read_csv_runs;
use cotrate_adapters::profile::load_profile;
use cotrate_core::profile::Profile;
use cotrate_tests::data_dir;

const ORDER: [&str; 5] = ["ASPHALT", "FLOORING", "SANDY_LOAM", "SNOW", "ICE"];

fn prepared(profile: &Profile) -> Vec<PreparedRun> {
    let runs = read_csv_runs(&data_dir().join("borealtc"), profile).unwrap();
    runs.iter()
        .enumerate()
        .map(|(i, r)| prepare_run(profile, r, i as u32).unwrap())
        .collect()
}

fn cfg(source: SourceKind) -> EvalConfig {
    EvalConfig {
        order: ORDER.map(String::from).to_vec(),
        base: 3,
        reference: "ASPHALT".into(),
        source,
        seed: 0,
        effort: None,
    }
}

#[test]
fn torque_baseline_json_contract_and_effort() {
    let profile = load_profile("husky-borealtc").unwrap();
    let runs = prepared(&profile);
    let report = evaluate(&profile, &runs, &cfg(SourceKind::Torque), &mut |_, _| {}).unwrap();
    let v = serde_json::to_value(&report).unwrap();
    assert_eq!(
        cotrate_tests::sorted_keys(&v),
        cotrate_tests::SCORE_EVAL_KEYS
    );
    assert_eq!(v["source"], "torque");
    // effort = mean (|curL| + |curR|) / 2 over the terrain's pro samples (checked by hand).
    let effort = |t: &str| v["terrains"][t]["effort"].as_f64().unwrap();
    assert!((effort("ASPHALT") - 3.831).abs() < 0.01);
    assert!((effort("SNOW") - 7.252).abs() < 0.01);
    assert!((effort("ICE") - 2.820).abs() < 0.01);
    for t in ORDER {
        let term = &v["terrains"][t];
        assert!(term["n"].as_u64().unwrap() > 100, "{t}");
        let m = term["mean"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&m));
    }
    assert_eq!(
        v["steps"].as_array().unwrap().len(),
        3,
        "base step + 2 online steps"
    );
    assert!(
        report.pearson_effort > 0.5,
        "raw current tracks effort: {}",
        report.pearson_effort
    );
    assert!(
        (report.stability - 1.0).abs() < 1e-9,
        "baselines do not learn"
    );
}

#[test]
fn vae_protocol_end_to_end_shortened() {
    let mut profile = load_profile("husky-borealtc").unwrap();
    // Shortened so the test stays quick: fewer base epochs, sparser windows.
    profile.vae.base_epochs = 2;
    profile.window.stride = 200;
    let runs = prepared(&profile);
    let mut calls = 0;
    let report = evaluate(
        &profile,
        &runs,
        &cfg(SourceKind::Vae),
        &mut |done, total| {
            calls += 1;
            assert!(done <= total);
        },
    )
    .unwrap();
    assert_eq!(calls, 3, "one progress report per learning step");
    assert_eq!(report.steps.len(), 3);
    for x in [
        report.pairwise_overlap,
        report.average_range,
        report.stability,
        report.pearson_effort,
    ] {
        assert!(x.is_finite());
    }
    assert!((0.0..=1.0).contains(&report.pairwise_overlap));
    // The reference terrain scores highest against its own mean latent.
    let asphalt = report.terrains["ASPHALT"].mean;
    for t in ["FLOORING", "SANDY_LOAM", "SNOW"] {
        assert!(asphalt > report.terrains[t].mean, "{t}: {report:?}");
    }
    // Same seed, same result: the protocol is deterministic.
    let again = evaluate(&profile, &runs, &cfg(SourceKind::Vae), &mut |_, _| {}).unwrap();
    assert_eq!(report.pearson_effort, again.pearson_effort);
    assert_eq!(report.steps, again.steps);
}

#[test]
fn unknown_terrain_is_a_clear_error() {
    let profile = load_profile("husky-borealtc").unwrap();
    let runs = prepared(&profile);
    let mut c = cfg(SourceKind::Torque);
    c.order.push("LAVA".into());
    let err = evaluate(&profile, &runs, &c, &mut |_, _| {}).err().unwrap();
    assert!(err.to_string().contains("LAVA"), "{err}");
}
