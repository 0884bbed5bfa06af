//! The `[live]` section of a robot profile: DDS quality of service of the topics `cotrate
//! live` subscribes to (the profile's channel, pose, camera, LiDAR and goal topics).
//!
//! Default for every topic: best-effort, keep-last `depth` (10). A best-effort reader matches
//! both reliable and best-effort writers, so the default works against any sensor driver;
//! `reliable` asks for retransmission (and then only matches reliable writers). Per-topic
//! entries override the section's values:
//!
//! ```toml
//! [live]
//! depth = 20
//! [live.topics."/imu/data"]
//! reliability = "reliable"
//! depth = 100
//! ```

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// DDS reliability of a subscription.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    #[default]
    BestEffort,
    Reliable,
}

/// QoS of one topic, after the section's defaults are applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    pub reliability: Reliability,
    /// Keep-last history depth, samples.
    pub depth: usize,
}

/// A per-topic override; unset values come from the section.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopicQosSpec {
    #[serde(default)]
    pub reliability: Option<Reliability>,
    #[serde(default)]
    pub depth: Option<usize>,
}

/// `[live]`: QoS defaults and per-topic overrides (keys: ROS 2 topic names).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveSpec {
    #[serde(default)]
    pub reliability: Reliability,
    #[serde(default = "LiveSpec::default_depth")]
    pub depth: usize,
    #[serde(default)]
    pub topics: BTreeMap<String, TopicQosSpec>,
}

impl Default for LiveSpec {
    fn default() -> Self {
        LiveSpec {
            reliability: Reliability::BestEffort,
            depth: LiveSpec::default_depth(),
            topics: BTreeMap::new(),
        }
    }
}

impl LiveSpec {
    fn default_depth() -> usize {
        10
    }

    /// The QoS of `topic`.
    pub fn qos(&self, topic: &str) -> TopicQos {
        let o = self.topics.get(topic);
        TopicQos {
            reliability: o.and_then(|o| o.reliability).unwrap_or(self.reliability),
            depth: o.and_then(|o| o.depth).unwrap_or(self.depth),
        }
    }

    /// Every depth at least 1.
    pub fn validate(&self) -> Result<(), &'static str> {
        let zero = self.depth == 0 || self.topics.values().any(|t| t.depth == Some(0));
        if zero {
            return Err("depth must be >= 1");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_overrides_fall_back_to_the_section() {
        let spec: LiveSpec =
            toml::from_str("depth = 20\n[topics.\"/imu/data\"]\nreliability = \"reliable\"\n")
                .unwrap();
        assert_eq!(
            spec.qos("/imu/data"),
            TopicQos {
                reliability: Reliability::Reliable,
                depth: 20
            }
        );
        assert_eq!(spec.qos("/odom").reliability, Reliability::BestEffort);
        assert!(toml::from_str::<LiveSpec>("depth = 0")
            .unwrap()
            .validate()
            .is_err());
    }
}
