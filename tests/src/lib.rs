//! Workspace-level integration tests live in `tests/tests/`; this crate hosts the shared
//! helpers they use: where the real data is, and how to make temporary files.

use std::path::PathBuf;

/// `../shared/data` (read-only real robot data).
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data")
}

/// The real Jackal ROS 2 MCAP log.
pub fn jackal_log() -> PathBuf {
    data_dir().join("ros2_jackal/jackal_imu_odom.mcap")
}

/// The top-level keys of the `score-eval` JSON, sorted (the contract other tools read).
pub const SCORE_EVAL_KEYS: [&str; 7] = [
    "average_range",
    "pairwise_overlap",
    "pearson_effort",
    "source",
    "stability",
    "steps",
    "terrains",
];

/// The sorted top-level keys of a JSON object.
pub fn sorted_keys(v: &serde_json::Value) -> Vec<String> {
    let mut keys: Vec<String> = v
        .as_object()
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    keys.sort();
    keys
}
