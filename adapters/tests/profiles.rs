//! Profiles: bundled names and files load; unknown fields, bad values and unknown names are
//! one-line typed errors.

use cotrate_adapters::profile::{
    bundled_profile_names, bundled_profile_text, load_profile, parse_profile_str,
};
use cotrate_adapters::AdapterError;
use cotrate_core::CoreError;

#[test]
fn bundled_names_and_files_load() {
    assert_eq!(
        bundled_profile_names(),
        [
            "husky-borealtc",
            "jackal",
            "spot",
            "husky",
            "spot-sim",
            "husky-sim"
        ]
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    std::fs::write(&path, bundled_profile_text("jackal").unwrap()).unwrap();
    let from_file = load_profile(path.to_str().unwrap()).unwrap();
    assert_eq!(from_file, load_profile("jackal").unwrap());
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/spot.toml");
    assert_eq!(load_profile(shipped).unwrap().s(), 129);
}

#[test]
fn unknown_field_is_rejected_with_its_line() {
    let text = bundled_profile_text("jackal")
        .unwrap()
        .replace("stride = 10", "stride = 10\nstrid = 3");
    let err = parse_profile_str(&text, "typo.toml").unwrap_err();
    match &err {
        AdapterError::ProfileParse {
            origin,
            line,
            reason,
        } => {
            assert_eq!(origin, "typo.toml");
            assert!(reason.contains("strid"), "{reason}");
            let expected = text.lines().position(|l| l.starts_with("strid ")).unwrap() + 1;
            assert_eq!(*line, expected);
        }
        e => panic!("{e}"),
    }
    assert!(!err.to_string().contains('\n'));
    let text = bundled_profile_text("husky-borealtc")
        .unwrap()
        .replace("kind = \"skid_yaw\"", "kind = \"skid_yaw\", extra = 1");
    assert!(matches!(
        parse_profile_str(&text, "x"),
        Err(AdapterError::ProfileParse { .. })
    ));
}

/// The field named by the validation error of `base` with `from` replaced by `to`.
fn invalid_field(base: &str, from: &str, to: &str) -> &'static str {
    let text = base.replace(from, to);
    assert_ne!(text, base, "`{from}` is not in the profile");
    match parse_profile_str(&text, "bad") {
        Err(AdapterError::ProfileInvalid {
            source: CoreError::InvalidProfile { field, .. },
            ..
        }) => field,
        other => panic!("{from} -> {to}: {other:?}"),
    }
}

#[test]
fn invalid_values_are_rejected() {
    let base = bundled_profile_text("jackal").unwrap();
    for (from, to, field) in [
        ("rows = 100", "rows = 5", "window.rows"),
        (
            "base_rate_hz = 50.0",
            "base_rate_hz = -1.0",
            "window.base_rate_hz",
        ),
        ("stride = 10", "stride = 0", "window.stride"),
        (
            "reference_end_s = 15.0",
            "reference_end_s = 0.0",
            "schedule.reference_end_s",
        ),
        (
            "replay_bytes = 64_000_000",
            "replay_bytes = 64_000_000\nreplay_old_fraction = 1.5",
            "vae.replay_old_fraction",
        ),
    ] {
        assert_eq!(invalid_field(base, from, to), field);
    }
    let text = base.replace("vibration_channel = \"az\"", "vibration_channel = \"nope\"");
    assert!(matches!(
        parse_profile_str(&text, "bad"),
        Err(AdapterError::ProfileInvalid {
            source: CoreError::UnknownChannel { .. },
            ..
        })
    ));
    assert!(matches!(
        parse_profile_str("rows = [", "bad"),
        Err(AdapterError::ProfileParse { line: 1, .. })
    ));
}

#[test]
fn score_metric_defaults_to_cosine_and_is_validated() {
    use cotrate_core::profile::ScoreMetric;
    assert_eq!(
        load_profile("jackal").unwrap().score.metric,
        ScoreMetric::Cosine
    );
    // Scales chosen on tuning seeds (BENCHMARKS "Does the head reproduce its labels?").
    for (name, scale) in [("spot-sim", 5.0), ("husky-sim", 1.5)] {
        let p = load_profile(name).unwrap();
        assert_eq!(p.score.metric, ScoreMetric::Distance, "{name}");
        assert_eq!(p.score.scale, scale, "{name}");
    }
    let sim = bundled_profile_text("spot-sim").unwrap();
    // The score scale and the sensor geometry are validated too.
    for (from, to, field) in [
        ("scale = 5.0", "scale = 0.0", "score.scale"),
        (
            "rotation = [0.0, 0.0, 0.0, 1.0]",
            "rotation = [0.0, 0.0, 0.0, 2.0]",
            "lidar.rotation",
        ),
        ("fx = 160.0", "fx = -1.0", "camera.fx"),
    ] {
        assert_eq!(invalid_field(sim, from, to), field);
    }
    assert!(load_profile("jackal").unwrap().camera.is_none());
    let text = sim.replace("metric = \"distance\"", "metric = \"euclid\"");
    assert!(matches!(
        parse_profile_str(&text, "bad"),
        Err(AdapterError::ProfileParse { .. })
    ));
}

#[test]
fn unknown_profile_lists_the_bundled_ones() {
    let err = load_profile("anymal").unwrap_err();
    assert_eq!(
        err.to_string(),
        "unknown profile `anymal` (bundled: husky-borealtc, jackal, spot, husky, spot-sim, husky-sim; or give a path to a .toml file)"
    );
    assert!(matches!(
        load_profile("/nonexistent/p.toml"),
        Err(AdapterError::Io { .. })
    ));
}

#[test]
fn an_mcap_field_that_fits_no_message_is_rejected_at_open() {
    let text = bundled_profile_text("jackal")
        .unwrap()
        .replace("angular_velocity.x", "angular_velocity.q");
    let profile = parse_profile_str(&text, "p").unwrap();
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/ros2_jackal/jackal_imu_odom.mcap"
    ))
    .unwrap();
    let err = cotrate_adapters::mcap_reader::McapLog::from_bytes(&bytes, &profile).unwrap_err();
    assert!(
        matches!(&err, AdapterError::BadFieldPath { channel, .. } if channel == "gx"),
        "{err}"
    );
}

#[test]
fn every_shipped_profile_file_parses_and_validates() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "toml") {
            let p = load_profile(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                Some(p.name.as_str()),
                path.file_stem().and_then(|s| s.to_str()),
                "name = file stem"
            );
            n += 1;
        }
    }
    assert!(n >= bundled_profile_names().len());
}

#[test]
fn a_profile_without_vae_gets_the_papers_values() {
    use cotrate_core::profile::VaeSpec;
    let paper = cotrate_core::vae::paper_spec();
    assert_eq!(paper, VaeSpec::default());
    assert_eq!((paper.alpha, paper.beta, paper.gamma), (16.0, 16.0, 3.0));
    assert_eq!(
        (paper.batch, paper.base_epochs, paper.online_epochs),
        (128, 13, 1)
    );
    for name in ["husky", "husky-borealtc", "husky-sim"] {
        let text = bundled_profile_text(name).unwrap();
        assert!(!text.contains("[vae]"), "{name} states only what differs");
        assert_eq!(load_profile(name).unwrap().vae, paper, "{name}");
    }
    // A `[vae]` that states one value keeps the paper's for every other one.
    let spot = load_profile("spot").unwrap().vae;
    assert_eq!((spot.base_lr, spot.online_lr), (6e-5, 6e-7));
    assert_eq!(
        VaeSpec {
            base_lr: paper.base_lr,
            online_lr: paper.online_lr,
            ..spot
        },
        paper
    );
    let jackal = bundled_profile_text("jackal").unwrap();
    let start = jackal.find("[vae]").unwrap();
    let end = start + jackal[start..].find("[sources]").unwrap();
    let stripped = format!("{}{}", &jackal[..start], &jackal[end..]);
    assert_eq!(parse_profile_str(&stripped, "no-vae").unwrap().vae, paper);
}

#[test]
fn an_unknown_vae_key_is_rejected() {
    let text = bundled_profile_text("jackal")
        .unwrap()
        .replace("batch = 64", "batch = 64\nlatnet = 8");
    match parse_profile_str(&text, "typo.toml") {
        Err(AdapterError::ProfileParse { reason, line, .. }) => {
            assert!(reason.contains("latnet"), "{reason}");
            let expected = text.lines().position(|l| l.starts_with("latnet")).unwrap() + 1;
            assert_eq!(line, expected);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn map_and_plan_tables_default_and_are_checked() {
    use cotrate_core::map::MapConfig;
    use cotrate_core::plan::PlanConfig;
    let p = load_profile("spot-sim").unwrap();
    // Both sim profiles take camera traversability within 10 m only (BENCHMARKS
    // "Traversability range"); the rest of [map] is default.
    let ranged = MapConfig {
        max_traversability_range_m: Some(10.0),
        ..MapConfig::default()
    };
    assert_eq!(p.map, ranged);
    assert_eq!(load_profile("husky-sim").unwrap().map, ranged);
    assert_eq!(load_profile("jackal").unwrap().map, MapConfig::default());
    // spot-sim weighs traversability 8x, as husky-sim (BENCHMARKS "Effort on the paper's
    // scale"); the rest is default.
    assert_eq!(
        p.plan,
        PlanConfig {
            w_trav: 8.0,
            ..PlanConfig::default()
        }
    );
    // spot-sim's [vision] is what the tuning seeds chose (BENCHMARKS "Vision"): 2 and 3,
    // and 2-5 for the reservoir-sampled B^R and for cut-mix into half the unlabelled patches;
    // 100-102 for the closer replay targets, 100-101 (paths) for L_replay on the labels,
    // 103-112 (head) and 103-108 (paths) for a B^R of 2000; 113-118 (paths, both robots) for six
    // passes over each job.
    use cotrate_core::vision::{ReplaySelection, ReplaySpace, ReplayTargets, VisionConfig};
    assert_eq!(
        p.vision,
        VisionConfig {
            colour_stats_weight: 1.0,
            head_kernels: [1, 1],
            replay_space: ReplaySpace::Labels,
            replay_selection: ReplaySelection::Reservoir,
            replay_targets: ReplayTargets::Closer,
            head_epochs: 6,
            cut_mix_fraction: 0.5,
            replay_features: 2000,
            ..VisionConfig::default()
        }
    );
    let husky = load_profile("husky-sim").unwrap().vision;
    assert_eq!(
        (
            husky.replay_targets,
            husky.replay_selection,
            husky.cut_mix_fraction,
            husky.replay_features,
            husky.head_epochs
        ),
        (
            ReplayTargets::Closer,
            ReplaySelection::Reservoir,
            0.5,
            200,
            6
        )
    );
    let base = bundled_profile_text("jackal").unwrap();
    let with =
        format!("{base}\n[map]\nresolution_m = 0.1\nh_max_m = 0.8\n\n[plan]\nw_trav = 4.0\n");
    let p = parse_profile_str(&with, "with-map").unwrap();
    assert_eq!((p.map.resolution_m, p.map.h_max_m), (0.1, 0.8));
    assert_eq!(p.map.extent_xy_m, MapConfig::default().extent_xy_m);
    assert_eq!(p.plan.w_trav, 4.0);
    assert_eq!(
        invalid_field(&with, "w_trav = 4.0", "w_trav = -1.0"),
        "plan.w_trav"
    );
    assert_eq!(
        invalid_field(&with, "resolution_m = 0.1", "resolution_m = 0.0"),
        "map.resolution_m"
    );
    assert_eq!(
        invalid_field(
            &with,
            "h_max_m = 0.8",
            "h_max_m = 0.8\nmax_traversability_range_m = 0.0"
        ),
        "map.max_traversability_range_m"
    );
    let typo = with.replace("h_max_m = 0.8", "hmax_m = 0.8");
    assert!(matches!(
        parse_profile_str(&typo, "typo"),
        Err(AdapterError::ProfileParse { .. })
    ));
}
