//! Which topics `cotrate live` subscribes to, with which message type and QoS: the profile's
//! channel topics (type settled by their field paths, [`crate::channel_decode`]) and its
//! bulk topics ([`crate::bulk_reader::bulk_topics`]: camera, LiDAR, odometry pose, goal).
//! A topic that is both (the Jackal's odometry carries channels and the pose) is one
//! subscription feeding both. A DDS reader names one type: the camera topic is an
//! `Image`, or a `CompressedImage` when its name ends in `/compressed` (image_transport's
//! convention); its `CameraInfo` topic is not subscribed (the profile's intrinsics are used).

use cotrate_core::live::TopicQos;
use cotrate_core::profile::Profile;

use crate::bulk_reader::{bulk_topics, BulkKind};
use crate::channel_decode::{channel_topics, TopicDecoder};
use crate::ros2_msgs::Ros2Message;
use crate::ros2_msgs::{CompressedImage, Image, MsgDef, Odometry, PointCloud2, PoseStamped};
use crate::AdapterError;

/// One subscription.
#[derive(Debug, Clone)]
pub struct LiveTopic {
    /// ROS 2 topic name (`/imu/data`; on DDS `rt/imu/data`).
    pub topic: String,
    pub def: &'static MsgDef,
    pub qos: TopicQos,
    /// The profile channels its messages carry.
    pub channels: Option<TopicDecoder>,
    /// The bulk stage its messages feed (pose, camera, cloud, goal).
    pub bulk: Option<BulkKind>,
}

/// The DDS type name ROS 2 gives `def` (`sensor_msgs/msg/Imu` -> `sensor_msgs::msg::dds_::Imu_`).
pub fn dds_type_name(def: &MsgDef) -> String {
    let (pkg, ty) = split_type(def);
    ros2_client::MessageTypeName::new(pkg, ty).dds_msg_type()
}

/// `(package, type)` of a `pkg/msg/Type` name.
pub(crate) fn split_type(def: &MsgDef) -> (&str, &str) {
    let (pkg, rest) = def.name.split_once('/').unwrap_or(("", def.name));
    (pkg, rest.rsplit('/').next().unwrap_or(rest))
}

/// The profile's subscriptions: channel topics first (profile order), then bulk topics.
pub fn live_topics(profile: &Profile) -> Result<Vec<LiveTopic>, AdapterError> {
    let mut out: Vec<LiveTopic> = Vec::new();
    for t in channel_topics(profile)? {
        out.push(LiveTopic {
            qos: profile.live.qos(&t.topic),
            def: t.expected.def(),
            topic: t.topic,
            channels: Some(t.decoder),
            bulk: None,
        });
    }
    for (topic, kind) in bulk_topics(profile) {
        let (kind, def): (BulkKind, &'static MsgDef) = match kind {
            BulkKind::CameraInfo => continue,
            BulkKind::Image | BulkKind::CompressedImage if topic.ends_with("/compressed") => {
                (BulkKind::CompressedImage, CompressedImage::DEF)
            }
            BulkKind::Image | BulkKind::CompressedImage => (BulkKind::Image, Image::DEF),
            BulkKind::PointCloud => (kind, PointCloud2::DEF),
            BulkKind::Odometry => (kind, Odometry::DEF),
            BulkKind::GoalPose => (kind, PoseStamped::DEF),
        };
        match out.iter_mut().find(|t| t.topic == topic) {
            Some(t) if t.def.name == def.name => t.bulk = Some(kind),
            Some(t) => {
                return Err(AdapterError::LiveTypeConflict {
                    topic,
                    first: t.def.name,
                    second: def.name,
                })
            }
            None => out.push(LiveTopic {
                qos: profile.live.qos(&topic),
                topic,
                def,
                channels: None,
                bulk: Some(kind),
            }),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::load_profile;

    #[test]
    fn jackal_subscribes_imu_odometry_and_goal() {
        let topics = live_topics(&load_profile("jackal").unwrap()).unwrap();
        let names: Vec<(&str, String, bool, Option<BulkKind>)> = topics
            .iter()
            .map(|t| {
                (
                    t.topic.as_str(),
                    dds_type_name(t.def),
                    t.channels.is_some(),
                    t.bulk,
                )
            })
            .collect();
        assert_eq!(
            names,
            [
                (
                    "/imu/data",
                    "sensor_msgs::msg::dds_::Imu_".into(),
                    true,
                    None
                ),
                (
                    "/jackal_velocity_controller/odom",
                    "nav_msgs::msg::dds_::Odometry_".into(),
                    true,
                    Some(BulkKind::Odometry)
                ),
                (
                    "/goal_pose",
                    "geometry_msgs::msg::dds_::PoseStamped_".into(),
                    false,
                    Some(BulkKind::GoalPose)
                ),
            ]
        );
        assert_eq!(topics[0].qos.depth, 10);
    }
}
