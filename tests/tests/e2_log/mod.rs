//! The short simulated Spot E2 drive the navigation eval tests share (20 s, seed 0, camera
//! 80 x 60 at 2 Hz).

use std::path::{Path, PathBuf};

use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

/// Simulates the drive into `dir/spot_e2.mcap`.
pub fn spot_e2_log(dir: &Path) -> PathBuf {
    let out = dir.join("spot_e2.mcap");
    let cfg = SimConfig {
        robot: Robot::Spot,
        scenario: Scenario::E2,
        seconds: 20.0,
        seed: 0,
        camera_hz: 2.0,
        camera_size: (80, 60),
        ..SimConfig::default()
    };
    simulate(&cfg, &out, &mut |_| {}).unwrap();
    out
}
