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
