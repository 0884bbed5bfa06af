//! `nav_msgs`: Odometry.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::{PoseWithCovariance, TwistWithCovariance, POSE_COV, TWIST_COV};
use super::schema::MsgDef;
use super::std_msgs::{Header, HEADER};
use crate::cdr::bounded_string;

/// nav_msgs/msg/Odometry.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    #[serde(with = "bounded_string")]
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

pub static ODOMETRY: MsgDef = MsgDef {
    name: "nav_msgs/msg/Odometry",
    body: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    deps: &[&HEADER, &POSE_COV, &TWIST_COV],
};
