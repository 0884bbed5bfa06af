//! A simulated log is a rosbag2 MCAP in the same form as the real Jackal bag
//! (`../shared/data/ros2_jackal/jackal_imu_odom.mcap`): profile `ros2`, schemas named
//! `pkg/msg/Type` with encoding `ros2msg` and the same dependency text, channels `cdr` with
//! the same metadata keys, and the `rosbag2` metadata record with the same keys and the same
//! `metadata.yaml` fields, listing every topic with its type and message count.

mod common;

use std::collections::{BTreeMap, BTreeSet};

use cotrate_sim::{simulate, Robot, Scenario, SimConfig};
use mcap::records::Record;
use mcap::Summary;

struct Form {
    profile: String,
    /// schema name -> (encoding, text)
    schemas: BTreeMap<String, (String, String)>,
    /// topic -> (schema name, message encoding, metadata keys)
    channels: BTreeMap<String, (String, String, BTreeSet<String>)>,
    /// channel topic -> message count
    counts: BTreeMap<String, u64>,
    /// metadata record name -> its key/value map
    metadata: BTreeMap<String, BTreeMap<String, String>>,
}

fn form(bytes: &[u8]) -> Form {
    let profile = match mcap::read::LinearReader::new(bytes).unwrap().next() {
        Some(Ok(Record::Header(h))) => h.profile,
        other => panic!("no header record first: {other:?}"),
    };
    let s = Summary::read(bytes).unwrap().expect("a summary section");
    let schemas = s
        .schemas
        .values()
        .map(|sc| {
            let text = String::from_utf8(sc.data.to_vec()).unwrap();
            (sc.name.clone(), (sc.encoding.clone(), text))
        })
        .collect();
    let stats = s.stats.as_ref().expect("statistics");
    let mut channels = BTreeMap::new();
    let mut counts = BTreeMap::new();
    for (id, ch) in &s.channels {
        let schema = ch.schema.as_ref().expect("every channel has a schema");
        let keys = ch.metadata.keys().cloned().collect();
        channels.insert(
            ch.topic.clone(),
            (schema.name.clone(), ch.message_encoding.clone(), keys),
        );
        counts.insert(
            ch.topic.clone(),
            stats.channel_message_counts.get(id).copied().unwrap_or(0),
        );
    }
    let metadata = s
        .metadata_indexes
        .iter()
        .map(|ix| {
            let m = mcap::read::metadata(bytes, ix).unwrap();
            (m.name, m.metadata)
        })
        .collect();
    Form {
        profile,
        schemas,
        channels,
        counts,
        metadata,
    }
}

/// Top-level keys of a block-style YAML document.
fn yaml_keys(yaml: &str) -> BTreeSet<String> {
    yaml.lines()
        .filter(|l| !l.starts_with([' ', '-']) && l.contains(':'))
        .map(|l| l.split(':').next().unwrap().to_string())
        .collect()
}

#[test]
fn sim_logs_have_the_form_of_the_real_rosbag2_jackal_log() {
    let jackal = form(&std::fs::read(common::JACKAL_MCAP).unwrap());
    let jackal_types: Vec<&String> = jackal.schemas.keys().collect();
    assert_eq!(
        jackal_types,
        ["nav_msgs/msg/Odometry", "sensor_msgs/msg/Imu"]
    );
    // Both Jackal channels carry the same encoding and metadata keys.
    let (_, jackal_encoding, jackal_keys) = jackal.channels.values().next().unwrap();
    let jackal_meta = &jackal.metadata["rosbag2"];
    let jackal_yaml = yaml_keys(&jackal_meta["serialized_metadata"]);

    let dir = tempfile::tempdir().unwrap();
    for robot in [Robot::Spot, Robot::Husky] {
        let path = dir.path().join(format!("{}.mcap", robot.name()));
        let cfg = SimConfig::proprio_only(robot, Scenario::Continual, 2.0, 3, 1.0);
        let summary = simulate(&cfg, &path, &mut |_| {}).unwrap();
        let sim = form(&std::fs::read(&path).unwrap());
        assert_eq!(sim.profile, jackal.profile);

        // Schemas: canonical names, `ros2msg`, and exactly the real log's text for its types.
        for (name, (enc, text)) in &sim.schemas {
            let parts: Vec<&str> = name.split('/').collect();
            assert!(
                parts.len() == 3
                    && parts[1] == "msg"
                    && !parts[0].is_empty()
                    && !parts[2].is_empty(),
                "{name} is not pkg/msg/Type"
            );
            assert_eq!(enc, "ros2msg", "{name}");
            for line in text.lines().filter_map(|l| l.strip_prefix("MSG: ")) {
                assert_eq!(line.split('/').count(), 2, "{name}: dependency {line}");
            }
            if let Some((jenc, jtext)) = jackal.schemas.get(name) {
                assert_eq!(
                    (enc, text),
                    (jenc, jtext),
                    "{name} differs from the Jackal log's"
                );
            }
        }
        for ty in ["sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry"] {
            assert!(sim.schemas.contains_key(ty), "{robot:?}: no {ty}");
        }

        // Channels: `cdr` and the real log's metadata keys (`offered_qos_profiles`).
        for (topic, (_, enc, keys)) in &sim.channels {
            assert_eq!(enc, jackal_encoding, "{topic}");
            assert_eq!(keys, jackal_keys, "{topic}");
        }

        // The rosbag2 metadata record: the real log's keys (plus ROS_DISTRO, which rosbag2
        // itself writes), the same metadata.yaml fields, every topic with type and count.
        assert_eq!(
            sim.metadata.keys().collect::<Vec<_>>(),
            jackal.metadata.keys().collect::<Vec<_>>()
        );
        let meta = &sim.metadata["rosbag2"];
        for key in jackal_meta.keys() {
            assert!(
                meta.contains_key(key),
                "{robot:?}: rosbag2 record lacks {key}"
            );
        }
        assert_eq!(meta["ROS_DISTRO"], "humble");
        let yaml = &meta["serialized_metadata"];
        assert_eq!(yaml_keys(yaml), jackal_yaml, "{yaml}");
        assert!(yaml.contains(&format!("\nmessage_count: {}\n", summary.messages)));
        assert!(yaml.contains(&format!("- {}.mcap\n", robot.name())));
        for (topic, (ty, _, _)) in &sim.channels {
            let entry = format!(
                "- message_count: {}\n  topic_metadata:\n    name: {topic}\n    \
                 offered_qos_profiles: []\n    serialization_format: cdr\n    type: {ty}\n",
                sim.counts[topic]
            );
            assert!(yaml.contains(&entry), "{topic} missing in\n{yaml}");
        }
    }
}
