//! Shared paths and helpers of the adapter tests (real data under `../shared/data`).
#![allow(dead_code)]

use std::path::PathBuf;

pub const JACKAL_MCAP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/data/ros2_jackal/jackal_imu_odom.mcap"
);
pub const BOREALTC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data/borealtc");

pub fn jackal_bytes() -> Vec<u8> {
    std::fs::read(JACKAL_MCAP).expect("the Jackal log is part of ../shared/data")
}

pub fn borealtc() -> PathBuf {
    PathBuf::from(BOREALTC)
}

/// A small labelled simulated log: `seconds` of `robot` on the continual course with only the
/// profile topics and the `/gt/terrain_id` + `/gt/effort_table` ground truth (camera, LiDAR,
/// tf and the large world grids left out), re-written with 4 KiB zstd chunks.
pub fn small_labelled_log(robot: cotrate_adapters::sim::Robot, seconds: f64) -> Vec<u8> {
    use cotrate_adapters::sim::{simulate, Scenario, SimConfig};
    const LEFT_OUT: [&str; 9] = [
        "/camera/image_raw",
        "/camera/camera_info",
        "/gt/terrain_label",
        "/lidar/points",
        "/tf",
        "/tf_static",
        "/gt/terrain_grid",
        "/gt/heightfield",
        "/gt/goals",
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sim.mcap");
    let cfg = SimConfig::proprio_only(robot, Scenario::Continual, seconds, 1, 0.5);
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(4096))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if !LEFT_OUT.contains(&m.channel.topic.as_str()) {
            w.write(&m).unwrap();
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}
