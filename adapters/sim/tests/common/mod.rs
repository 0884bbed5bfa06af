//! Shared helpers of the simulator tests.
#![allow(dead_code)]

use cotrate_adapters::mcap_writer::{Ros2McapWriter, WriterOptions};
use cotrate_adapters::ros2_msgs::find_def;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

pub const JACKAL_MCAP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/ros2_jackal/jackal_imu_odom.mcap"
);

/// A small labelled simulated log: `seconds` of `robot` on the continual course with only the
/// profile topics and the `/gt/terrain_id` + `/gt/effort_table` ground truth (camera, LiDAR,
/// tf and the large world grids left out), re-written through the adapters' writer with
/// 4 KiB zstd chunks.
pub fn small_labelled_log(robot: Robot, seconds: f64) -> Vec<u8> {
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
    let mut w = Ros2McapWriter::in_memory(&WriterOptions {
        chunk_size: 4096,
        zstd: true,
    })
    .unwrap();
    let mut ids = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.as_str();
        if LEFT_OUT.contains(&topic) {
            continue;
        }
        let id = match ids.get(topic) {
            Some(&id) => id,
            None => {
                let schema = m.channel.schema.as_ref().unwrap();
                let def = find_def(&schema.name).unwrap();
                let id = w.add_topic(topic, def).unwrap();
                ids.insert(topic.to_string(), id);
                id
            }
        };
        w.write_raw(id, m.log_time, &m.data).unwrap();
    }
    w.finish().unwrap().into_inner()
}
