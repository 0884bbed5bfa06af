//! A simulated log decoded independently of our reader: the PyPI
//! `mcap` + `mcap-ros2-support` packages parse the ros2msg schemas stored in the file and
//! decode every CDR payload (`adapters/sim/tests/python/check_sim_mcap.py`). Needs python3 with
//! `requirements-test.txt` installed; `COTRATE_SKIP_PYTHON=1` skips (`adapters/tests/common/python.rs`
//! of the adapters, shared).

#[path = "../../tests/common/python.rs"]
mod python;

use std::path::Path;

use cotrate_sim::camera::Exposure;
use cotrate_sim::{simulate, LidarConfig, Robot, Scenario, SimConfig};

fn check(robot: Robot, scenario: Scenario) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("sim.mcap");
    let cfg = SimConfig {
        robot,
        scenario,
        seconds: 6.0,
        seed: 11,
        camera_hz: 1.0,
        camera_size: (32, 24),
        exposure: Exposure::Metered,
        lidar: LidarConfig {
            rings: 4,
            columns: 32,
            ..LidarConfig::default()
        },
    };
    let summary = simulate(&cfg, &log, &mut |_| {}).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_sim_mcap.py");
    let (out, v) = python::run_json(&script, &log);
    assert!(
        out.status.success(),
        "python check failed: {}\n{}",
        v["errors"],
        String::from_utf8_lossy(&out.stderr)
    );
    // Every message we wrote was decoded by the independent decoder, topic by topic.
    assert_eq!(v["decoded_messages"].as_u64(), Some(summary.messages));
    for (topic, n) in &summary.topics {
        assert_eq!(
            v["topics"][topic]["messages"].as_u64(),
            Some(*n),
            "{topic}: messages decoded by mcap_ros2"
        );
        // The script checks each topic's type against its canonical `pkg/msg/Type`.
        let schema = v["topics"][topic]["schema"].as_str().unwrap_or_default();
        assert_eq!(schema.split('/').nth(1), Some("msg"), "{topic}: {schema}");
    }
    assert_eq!(v["effort"].as_object().map(|e| e.len()), Some(11));
    assert!(v["label_pixels"].as_object().is_some_and(|l| !l.is_empty()));
}

#[test]
fn python_mcap_ros2_decodes_every_message_of_a_sim_log() {
    if !python::python_ready() {
        return;
    }
    check(Robot::Spot, Scenario::Continual);
    check(Robot::Husky, Scenario::E3);
}
