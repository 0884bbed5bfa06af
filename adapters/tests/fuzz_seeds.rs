//! Writes the fuzz seed corpora (`fuzz/corpus/*`) from the real data and the writer.
//! Run on purpose only: `COTRATE_FUZZ_SEEDS=fuzz/corpus cargo test -p cotrate-adapters
//! --test fuzz_seeds -- --ignored` (the `labelled_log` seed, a simulated log, comes from
//! `cargo test -p cotrate-sim --test labelled_log -- --ignored` with the same variable).

mod common;

use std::path::PathBuf;

use common::samples;

use cotrate_adapters::mcap_writer::{Ros2McapWriter, WriterOptions};
use cotrate_adapters::ros2_msgs::{
    Imu, JointState, MsgType, Odometry, Ros2Message, Twist, TwistStamped,
};

#[test]
#[ignore = "writes fuzz seeds; run on purpose"]
fn write_fuzz_seeds() {
    let root = PathBuf::from(std::env::var("COTRATE_FUZZ_SEEDS").expect("set COTRATE_FUZZ_SEEDS"));
    let dir = |t: &str| {
        let d = root.join(t);
        std::fs::create_dir_all(&d).unwrap();
        d
    };
    // mcap_reader: a small written log (2 chunks, summary), and the real log's first 4 KiB.
    let mut w = Ros2McapWriter::in_memory(&WriterOptions {
        chunk_size: 2048,
        zstd: true,
    })
    .unwrap();
    let imu = w.add_topic("/imu/data", MsgType::Imu).unwrap();
    let odom = w
        .add_topic("/jackal_velocity_controller/odom", MsgType::Odometry)
        .unwrap();
    for i in 0..20u64 {
        let mut m = Imu::default();
        m.linear_acceleration.z = 9.81;
        w.write_imu(imu, i * 20_000_000, &m).unwrap();
        w.write_odometry(odom, i * 20_000_000 + 1, &Odometry::default())
            .unwrap();
    }
    std::fs::write(
        dir("mcap_reader").join("written_small.mcap"),
        w.finish().unwrap().into_inner(),
    )
    .unwrap();
    let mut w = Ros2McapWriter::in_memory(&WriterOptions {
        chunk_size: 1024,
        zstd: false,
    })
    .unwrap();
    let imu = w.add_topic("/imu/data", MsgType::Imu).unwrap();
    w.write_imu(imu, 5, &Imu::default()).unwrap();
    std::fs::write(
        dir("mcap_reader").join("written_uncompressed.mcap"),
        w.finish().unwrap().into_inner(),
    )
    .unwrap();
    let real = common::jackal_bytes();
    std::fs::write(
        dir("mcap_reader").join("jackal_head_4k.mcap"),
        &real[..4096],
    )
    .unwrap();

    // cdr_decode: the first real Imu and Odometry payloads, and written ones of the other types.
    let cdr = dir("cdr_decode");
    let mut seen = [false; 2];
    for m in mcap::MessageStream::new(&real).unwrap().flatten() {
        let i = usize::from(m.channel.topic != "/imu/data");
        if !seen[i] {
            std::fs::write(cdr.join(format!("jackal_{i}.cdr")), &m.data).unwrap();
            seen[i] = true;
        }
    }
    let js = JointState {
        name: vec!["front_left_hip_x".into(), "knee".into()],
        position: vec![0.1, 0.2],
        velocity: vec![1.0, 2.0],
        effort: vec![3.0, 4.0],
        ..Default::default()
    };
    for (name, payload) in [
        ("joint_state", js.encode()),
        ("twist", Twist::default().encode()),
        ("twist_stamped", TwistStamped::default().encode()),
        ("point_cloud2", samples::point_cloud().encode()),
        ("grid_map", samples::grid_map().encode()),
        ("occupancy_grid", samples::occupancy_grid().encode()),
        ("path", samples::path().encode()),
    ] {
        std::fs::write(cdr.join(format!("{name}.cdr")), payload.unwrap()).unwrap();
    }

    // csv_runs: the first lines of one real imu and pro file.
    for (rel, name) in [
        ("ASPHALT/imu_00.csv", "imu_head.csv"),
        ("ICE/pro_02.csv", "pro_head.csv"),
    ] {
        let text = std::fs::read_to_string(common::borealtc().join(rel)).unwrap();
        let head: String = text.lines().take(40).flat_map(|l| [l, "\n"]).collect();
        std::fs::write(dir("csv_runs").join(name), head).unwrap();
    }

    // profile_toml: every bundled profile.
    for name in cotrate_adapters::profile::bundled_profile_names() {
        let text = cotrate_adapters::profile::bundled_profile_text(name).unwrap();
        std::fs::write(dir("profile_toml").join(format!("{name}.toml")), text).unwrap();
    }
}
