//! `nav_msgs`: Odometry, Path, OccupancyGrid (with its MapMetaData).

use serde::{Deserialize, Serialize};

use super::geometry_msgs::{
    Pose, PoseStamped, PoseWithCovariance, TwistWithCovariance, POSE, POSE_COV, POSE_STAMPED,
    TWIST_COV,
};
use super::schema::MsgDef;
use super::std_msgs::{Header, Time, HEADER, TIME};
use crate::cdr::{bounded_seq, bounded_string, bulk_seq};

/// nav_msgs/msg/Odometry.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    #[serde(with = "bounded_string")]
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

/// nav_msgs/msg/Path: a planned path, one stamped pose per waypoint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Path {
    pub header: Header,
    #[serde(with = "bounded_seq")]
    pub poses: Vec<PoseStamped>,
}

/// nav_msgs/msg/MapMetaData.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MapMetaData {
    pub map_load_time: Time,
    /// Cell edge (m).
    pub resolution: f32,
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Pose of cell (0, 0)'s outer corner in the header frame.
    pub origin: Pose,
}

/// nav_msgs/msg/OccupancyGrid: row-major cells, 0..=100 occupancy (cost), -1 unknown.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct OccupancyGrid {
    pub header: Header,
    pub info: MapMetaData,
    #[serde(with = "bulk_seq")]
    pub data: Vec<i8>,
}

pub static ODOMETRY: MsgDef = MsgDef {
    name: "nav_msgs/msg/Odometry",
    body: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    deps: &[&HEADER, &POSE_COV, &TWIST_COV],
};
pub static PATH: MsgDef = MsgDef {
    name: "nav_msgs/msg/Path",
    body: "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    deps: &[&HEADER, &POSE_STAMPED],
};
pub static MAP_META_DATA: MsgDef = MsgDef {
    name: "nav_msgs/msg/MapMetaData",
    body: "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n",
    deps: &[&TIME, &POSE],
};
pub static OCCUPANCY_GRID: MsgDef = MsgDef {
    name: "nav_msgs/msg/OccupancyGrid",
    body: "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data\n",
    deps: &[&HEADER, &MAP_META_DATA],
};
