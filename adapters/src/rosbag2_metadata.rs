//! The `rosbag2` metadata record rosbag2's MCAP storage plugin writes at the end of a bag
//! (what `ros2 bag info` reads): `serialized_metadata` = the bag's `metadata.yaml` content
//! (format version 9, as in the real Jackal log), and `ROS_DISTRO`.
//!
//! The YAML is written by hand in the fixed key order rosbag2 uses, so a log's bytes are a
//! pure function of its messages and file name.

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Name of the metadata record.
pub const RECORD_NAME: &str = "rosbag2";
/// ROS distribution the message definitions are taken from.
pub const ROS_DISTRO: &str = "humble";
/// `offered_qos_profiles` of every channel (and topic in the YAML): none recorded, as in
/// the real Jackal log.
pub const OFFERED_QOS_PROFILES: &str = "[]";

/// One topic of the bag.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    pub name: String,
    /// `pkg/msg/Type`.
    pub type_name: &'static str,
    pub message_count: u64,
}

/// What the metadata describes.
#[derive(Debug, Clone, PartialEq)]
pub struct BagInfo<'a> {
    /// The MCAP file's name (rosbag2 lists a bag's files relative to the bag).
    pub file_name: &'a str,
    /// First and last log time (ns); `None` for a bag without messages.
    pub span_ns: Option<(u64, u64)>,
    pub topics: &'a [TopicInfo],
}

/// A YAML scalar: plain when it is safe, single-quoted otherwise.
fn scalar(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/_.-".contains(c))
        && !s.starts_with('-');
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "''"))
    }
}

/// The `serialized_metadata` YAML.
pub fn serialized_metadata(info: &BagInfo) -> String {
    let (start, end) = info.span_ns.unwrap_or((0, 0));
    let duration = end - start;
    let count: u64 = info.topics.iter().map(|t| t.message_count).sum();
    let file = scalar(info.file_name);
    let mut y = String::new();
    // `write!` into a String cannot fail.
    let _ = write!(
        y,
        "compression_format: ''\ncompression_mode: ''\ncustom_data: null\n\
         duration:\n  nanoseconds: {duration}\n\
         files:\n- duration:\n    nanoseconds: {duration}\n  message_count: {count}\n  path: {file}\n  \
         starting_time:\n    nanoseconds_since_epoch: {start}\n\
         message_count: {count}\nrelative_file_paths:\n- {file}\nros_distro: {ROS_DISTRO}\n\
         starting_time:\n  nanoseconds_since_epoch: {start}\nstorage_identifier: mcap\n"
    );
    if info.topics.is_empty() {
        y.push_str("topics_with_message_count: []\n");
    } else {
        y.push_str("topics_with_message_count:\n");
    }
    for t in info.topics {
        let _ = write!(
            y,
            "- message_count: {}\n  topic_metadata:\n    name: {}\n    \
             offered_qos_profiles: {OFFERED_QOS_PROFILES}\n    serialization_format: cdr\n    \
             type: {}\n    type_description_hash: ''\n",
            t.message_count,
            scalar(&t.name),
            t.type_name
        );
    }
    y.push_str("version: 9\n");
    y
}

/// The record's key/value map.
pub fn record(info: &BagInfo) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("serialized_metadata".to_string(), serialized_metadata(info)),
        ("ROS_DISTRO".to_string(), ROS_DISTRO.to_string()),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_lists_every_topic_with_its_count_and_type() {
        let topics = [
            TopicInfo {
                name: "/imu/data".into(),
                type_name: "sensor_msgs/msg/Imu",
                message_count: 3,
            },
            TopicInfo {
                name: "/odom".into(),
                type_name: "nav_msgs/msg/Odometry",
                message_count: 2,
            },
        ];
        let y = serialized_metadata(&BagInfo {
            file_name: "my log.mcap",
            span_ns: Some((10, 250)),
            topics: &topics,
        });
        assert!(y.contains("duration:\n  nanoseconds: 240\n"), "{y}");
        assert!(y.contains("\nmessage_count: 5\n"), "{y}");
        assert!(y.contains("  path: 'my log.mcap'\n"), "{y}");
        assert!(y.contains("- message_count: 3\n  topic_metadata:\n    name: /imu/data\n"));
        assert!(y.contains("    type: nav_msgs/msg/Odometry\n"));
        assert!(y.ends_with("version: 9\n"));
        assert_eq!(scalar("it's"), "'it''s'");
    }
}
