//! `geometry_msgs`: vectors, poses, twists, transforms.

use serde::{Deserialize, Serialize};

use super::schema::MsgDef;
use super::std_msgs::{Header, HEADER};
use crate::cdr::{bounded_seq, bounded_string, fixed_array};

/// geometry_msgs/msg/Vector3 (and Point, same layout).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl From<[f64; 3]> for Vector3 {
    fn from(v: [f64; 3]) -> Self {
        Vector3 {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// geometry_msgs/msg/Point.
pub type Point = Vector3;

/// geometry_msgs/msg/Quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl From<[f64; 4]> for Quaternion {
    /// From `[x, y, z, w]`.
    fn from(q: [f64; 4]) -> Self {
        Quaternion {
            x: q[0],
            y: q[1],
            z: q[2],
            w: q[3],
        }
    }
}

/// geometry_msgs/msg/Pose.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// geometry_msgs/msg/PoseWithCovariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// geometry_msgs/msg/Twist.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// geometry_msgs/msg/TwistWithCovariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        TwistWithCovariance {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// geometry_msgs/msg/TwistStamped.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    pub header: Header,
    pub twist: Twist,
}

/// geometry_msgs/msg/PoseStamped.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

/// geometry_msgs/msg/PoseArray.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseArray {
    pub header: Header,
    #[serde(with = "bounded_seq")]
    pub poses: Vec<Pose>,
}

/// geometry_msgs/msg/Transform.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// geometry_msgs/msg/TransformStamped.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    #[serde(with = "bounded_string")]
    pub child_frame_id: String,
    pub transform: Transform,
}

pub static VECTOR3: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Vector3",
    body: "float64 x\nfloat64 y\nfloat64 z\n",
    deps: &[],
};
pub static POINT: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Point",
    body: "float64 x\nfloat64 y\nfloat64 z\n",
    deps: &[],
};
pub static QUATERNION: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Quaternion",
    body: "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    deps: &[],
};
pub static POSE: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Pose",
    body: "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    deps: &[&POINT, &QUATERNION],
};
pub static POSE_COV: MsgDef = MsgDef {
    name: "geometry_msgs/msg/PoseWithCovariance",
    body: "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
    deps: &[&POSE],
};
pub static TWIST: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Twist",
    body: "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
    deps: &[&VECTOR3],
};
pub static TWIST_COV: MsgDef = MsgDef {
    name: "geometry_msgs/msg/TwistWithCovariance",
    body: "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
    deps: &[&TWIST],
};
pub static TWIST_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/msg/TwistStamped",
    body: "std_msgs/Header header\ngeometry_msgs/Twist twist\n",
    deps: &[&HEADER, &TWIST],
};
pub static POSE_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/msg/PoseStamped",
    body: "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
    deps: &[&HEADER, &POSE],
};
pub static POSE_ARRAY: MsgDef = MsgDef {
    name: "geometry_msgs/msg/PoseArray",
    body: "std_msgs/Header header\ngeometry_msgs/Pose[] poses\n",
    deps: &[&HEADER, &POSE],
};
pub static TRANSFORM: MsgDef = MsgDef {
    name: "geometry_msgs/msg/Transform",
    body: "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    deps: &[&VECTOR3, &QUATERNION],
};
pub static TRANSFORM_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/msg/TransformStamped",
    body: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
    deps: &[&HEADER, &TRANSFORM],
};
