//! `cotrate bench backbone` on the tiny model writes the JSON keys other tools read:
//! `median_ms`, `min_ms`, `runs`, `threads`; `--profile` attributes the time to operators.

mod common;

use cotrate_backbone::{
    run_bench_backbone, Backbone, BackboneError, BackboneOptions, BenchBackboneArgs,
};

#[test]
fn bench_writes_the_contract_json() {
    let dir = std::env::temp_dir().join(format!("cotrate_backbone_bench_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("bench.json");
    let args = BenchBackboneArgs {
        model: common::tiny_model(),
        height: 64,
        width: 96,
        threads: 1,
        runs: 3,
        warmup: 1,
        transformers: false,
        f16: false,
        json: Some(json.clone()),
        profile: true,
        tract_isa: None,
    };
    run_bench_backbone(&args).unwrap();
    let value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let median = value["median_ms"].as_f64().unwrap();
    let min = value["min_ms"].as_f64().unwrap();
    assert!(min > 0.0 && min <= median, "{value}");
    assert_eq!(value["runs"], 3);
    assert_eq!(value["threads"], 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn profile_accounts_for_the_matmuls() {
    let options = BackboneOptions {
        input_size: Some((64, 96)),
        ..Default::default()
    };
    let mut backbone = Backbone::load(&common::tiny_model(), &options).unwrap();
    let input = vec![0.5; backbone.input_len()];
    let ops = backbone.profile_ops(&input, 2).unwrap();
    assert!(
        ops.iter()
            .any(|o| o.op.contains("MatMul") && o.calls_per_run > 0),
        "{ops:?}"
    );
    assert!(ops.windows(2).all(|w| w[0].ms_per_run >= w[1].ms_per_run));
    let err = backbone.profile_ops(&input[1..], 1).unwrap_err();
    assert!(matches!(err, BackboneError::ShapeMismatch { .. }));
}

#[cfg(not(feature = "multithread"))]
#[test]
fn threads_without_the_feature_is_a_clear_error() {
    let options = BackboneOptions {
        input_size: Some((64, 96)),
        threads: 2,
        ..Default::default()
    };
    let err = Backbone::load(&common::tiny_model(), &options).unwrap_err();
    assert!(
        matches!(err, BackboneError::ThreadsUnsupported { threads: 2 }),
        "{err:?}"
    );
}
