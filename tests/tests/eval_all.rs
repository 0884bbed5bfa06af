//! `cotrate eval` end to end with every method on short worlds: one `eval.json`
//! where every method has `envs.E1..E3.{effort, epl, miou_25d, paths}`, the learned ones
//! also `miou_2d`, `iou_2d`, `forgetting`; `table.md` with a row per method; the pictures;
//! the backbone features of each drive computed once for all learned methods; two head
//! seeds per learned method, averaged.

use std::path::PathBuf;

use cotrate::eval::all::{run_all, AllOptions, ALL_METHODS};
use cotrate_adapters::profile::load_profile;
use cotrate_sim::Robot;

#[test]
fn a_short_eval_with_every_method_writes_every_key() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval");
    let opts = AllOptions {
        robot: Robot::Spot,
        seed: 0,
        out_dir: out.clone(),
        methods: ALL_METHODS.iter().map(|m| m.to_string()).collect(),
        model: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/tiny_dinov3.onnx"),
        drive_seconds: 12.0,
        world_seconds: 60.0,
        keep_logs: false,
        vision: Vec::new(),
        real_images: None,
        head_seeds: 2,
        variants: Vec::new(),
        envs: cotrate::eval::ENVS.to_vec(),
    };
    let profile = load_profile("spot-sim").unwrap();
    let report = run_all(&opts, &profile, &mut |_, _| {}).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval.json")).unwrap()).unwrap();
    let methods = json["methods"].as_object().unwrap();
    assert_eq!(methods.len(), ALL_METHODS.len());
    for name in ALL_METHODS {
        let m = &methods[name];
        for env in ["E1", "E2", "E3"] {
            let e = &m["envs"][env];
            // Min-max effort: the easiest terrain costs 0, so a path may cost little.
            assert!(e["effort"].as_f64().unwrap() >= 0.0, "{name} {env}");
            assert!(e["epl"].as_f64().unwrap() >= 0.0, "{name} {env}");
            assert!(e["epl"].as_f64().unwrap() <= 1.0, "{name} {env}");
            // capture: euclidean 0 and oracle 1 by definition, when the oracle saves.
            let capture = e["capture"].as_f64();
            assert!(e.get("capture").is_some(), "{name} {env}");
            match (name, capture) {
                ("euclidean", Some(c)) => assert_eq!(c, 0.0),
                ("oracle", Some(c)) => assert!((c - 1.0).abs() < 1e-12),
                _ => {}
            }
            assert_eq!(e["paths"].as_array().unwrap().len(), 3, "{name} {env}");
            assert_eq!(e["miou_25d"].is_null(), name == "euclidean", "{name} {env}");
        }
        let learned = !["euclidean", "oracle", "label-oracle"].contains(&name);
        for key in ["miou_2d", "iou_2d", "forgetting"] {
            assert_eq!(m.get(key).is_some(), learned, "{name}: {key}");
        }
        if learned {
            let miou = m["miou_2d"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&miou), "{name}: {miou}");
            // Two head seeds: their mean, each listed.
            let runs: Vec<f64> = m["miou_2d_runs"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(runs.len(), 2, "{name}");
            assert!((miou - (runs[0] + runs[1]) / 2.0).abs() < 1e-12, "{name}");
            // Does the head reproduce its labels: every figure there, in its range.
            let band = m["miou_2d_label_band"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&band), "{name}: {band}");
            let mae = m["mae_pred_label"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&mae), "{name}: {mae}");
            for key in ["spearman_pred_label", "spearman_pred_truth"] {
                let r = m[key].as_f64().unwrap();
                assert!((-1.0..=1.0).contains(&r), "{name} {key}: {r}");
            }
            let fidelity = m["label_fidelity"].as_object().unwrap();
            assert!(!fidelity.is_empty(), "{name}");
            for (terrain, f) in fidelity {
                for key in [
                    "label_mean",
                    "label_std",
                    "prediction_mean",
                    "prediction_std",
                ] {
                    let v = f[key].as_f64().unwrap();
                    assert!((0.0..=1.0).contains(&v), "{name} {terrain} {key}: {v}");
                }
            }
            let forgetting = m["forgetting"].as_array().unwrap();
            assert!(!forgetting.is_empty(), "{name}");
            // Each point rates the test terrains: a mean prediction in [0, 1] per terrain
            // that has a final IoU.
            for point in forgetting {
                let means = point["prediction_mean"].as_object().unwrap();
                for terrain in m["iou_2d"].as_object().unwrap().keys() {
                    let v = means[terrain].as_f64().unwrap();
                    assert!((0.0..=1.0).contains(&v), "{name} {terrain}: {v}");
                }
            }
        }
    }
    // Nine learned methods over three drives, each drive's features computed once.
    let f = report.features.expect("learned methods ran");
    assert!(f.computed > 0);
    assert_eq!(f.reused, 8 * f.computed, "{f:?}");
    // One overlay column per learned method, named beside the picture.
    let columns = std::fs::read_to_string(out.join("overlays.txt")).unwrap();
    assert_eq!(columns.lines().count(), 1 + 9, "{columns}");
    // What each method keeps against forgetting.
    for (name, keeps) in [
        ("cotrate", true),
        ("image-replay", true),
        ("i-most", true),
        ("vae-replay", true),
        ("no-replay", false),
        ("wvn", false),
    ] {
        let bytes = methods[name]["replay_bytes"].as_u64().unwrap();
        assert_eq!(bytes > 0, keeps, "{name}: replay_bytes {bytes}");
    }
    assert!(json["effort_scale"]
        .as_str()
        .unwrap()
        .starts_with("min-max"));
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("## Labels and capture"), "{table}");
    // The paper's rows beside ours: LangSAM shown with its reason, never a made-up number.
    assert!(table.contains("| LangSAM |"), "{table}");
    assert!(table.contains("not run: needs LangSAM weights"), "{table}");
    for name in ALL_METHODS {
        assert!(table.contains(&format!("| {name} |")), "{name}:\n{table}");
    }
    for png in [
        "E1.png",
        "E2.png",
        "E3.png",
        "forgetting.png",
        "ratings.png",
        "overlays.png",
    ] {
        assert!(out.join(png).metadata().unwrap().len() > 1000, "{png}");
    }
}

#[test]
fn the_label_oracle_needs_a_learned_method_for_its_labels() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = cotrate::eval::EvalConfig {
        robot: Robot::Spot,
        seed: 0,
        out_dir: dir.path().join("eval"),
        methods: vec!["euclidean".into(), "label-oracle".into()],
        model: None,
        seconds: 12.0,
        keep_logs: false,
        envs: cotrate::eval::ENVS.to_vec(),
    };
    let profile = load_profile("spot-sim").unwrap();
    let e = cotrate::eval::run_eval(&cfg, &profile, None, &mut |_, _, _| {}).unwrap_err();
    assert!(e.to_string().contains("name a learned method"), "{e}");
}
