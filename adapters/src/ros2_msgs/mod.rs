//! The one set of ROS 2 message types COTRATE reads and writes, as serde structs laid out
//! exactly as their CDR wire form (ROS 2 Humble definitions), each with its [`MsgDef`]: the
//! canonical `pkg/msg/Type` name and the `ros2msg` schema text rosbag2 stores.
//!
//! | file | package |
//! |---|---|
//! | [`std_msgs`] | builtin_interfaces Time, std_msgs Header, UInt8, Float32MultiArray (+ layout) |
//! | [`geometry_msgs`] | Vector3, Point, Quaternion, Pose(Stamped, Array, WithCovariance), Twist(Stamped, WithCovariance), Transform(Stamped) |
//! | [`sensor_msgs`] | Imu, JointState, Image, CompressedImage, CameraInfo, PointCloud2 + PointField |
//! | [`nav_msgs`] | Odometry, Path, OccupancyGrid + MapMetaData |
//! | [`grid_map_msgs`] | GridMap + GridMapInfo (ROS 2 grid_map) |
//! | [`cotrate_msgs`] | COTRATE's outputs: Score |
//! | [`diagnostic_msgs`] | DiagnosticArray + DiagnosticStatus + KeyValue (`/diagnostics` of `cotrate live`) |
//! | [`tf2_msgs`] | TFMessage |
//! | [`cotrate_sim_msgs`] | the simulator's ground truth: TerrainGrid, HeightGrid, TerrainEffortTable |
//! | [`schema`] | [`MsgDef`] and the schema text |
//!
//! The profile reader decodes the [`MsgType`]s (the types channels can be read from); every
//! type is written through [`Ros2Message`]. Strings, sequences and arrays over 32 go through
//! the bounded helpers of [`crate::cdr`].
//!
//! ```
//! use cotrate_adapters::ros2_msgs::{Imu, Ros2Message};
//! let mut imu = Imu::default();
//! imu.linear_acceleration.z = 9.81;
//! let bytes = imu.encode().unwrap();
//! assert_eq!(&bytes[..4], &[0, 1, 0, 0]); // CDR little-endian encapsulation
//! assert_eq!(Imu::decode(&bytes).unwrap(), imu);
//! ```

pub mod cotrate_msgs;
pub mod cotrate_sim_msgs;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod grid_map_msgs;
pub mod nav_msgs;
pub mod schema;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;

use serde::de::DeserializeOwned;
use serde::Serialize;

pub use cotrate_msgs::Score;
pub use cotrate_sim_msgs::{HeightGrid, TerrainEffortTable, TerrainGrid};
pub use diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
pub use geometry_msgs::{
    Point, Pose, PoseArray, PoseStamped, PoseWithCovariance, Quaternion, Transform,
    TransformStamped, Twist, TwistStamped, TwistWithCovariance, Vector3,
};
pub use grid_map_msgs::{GridMap, GridMapInfo};
pub use nav_msgs::{MapMetaData, OccupancyGrid, Odometry, Path};
pub use schema::MsgDef;
pub use sensor_msgs::{
    CameraInfo, CompressedImage, Image, Imu, JointState, PointCloud2, PointField, RegionOfInterest,
};
pub use std_msgs::{Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout, Time, UInt8};
pub use tf2_msgs::TfMessage;

use crate::AdapterError;

/// The message types profile channels are read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MsgType {
    Imu,
    JointState,
    Odometry,
    Twist,
    TwistStamped,
}

impl MsgType {
    /// Every supported type, in the order field paths are matched against them.
    pub const ALL: [MsgType; 5] = [
        MsgType::Imu,
        MsgType::JointState,
        MsgType::Odometry,
        MsgType::Twist,
        MsgType::TwistStamped,
    ];

    /// The type's definition.
    pub fn def(self) -> &'static MsgDef {
        match self {
            MsgType::Imu => &sensor_msgs::IMU,
            MsgType::JointState => &sensor_msgs::JOINT_STATE,
            MsgType::Odometry => &nav_msgs::ODOMETRY,
            MsgType::Twist => &geometry_msgs::TWIST,
            MsgType::TwistStamped => &geometry_msgs::TWIST_STAMPED,
        }
    }

    /// The ROS 2 type name, as MCAP schema names spell it.
    pub fn schema_name(self) -> &'static str {
        self.def().name
    }

    /// Parse a schema name; the ROS 1 style without `/msg/` is accepted too.
    pub fn from_schema_name(name: &str) -> Option<MsgType> {
        MsgType::ALL.into_iter().find(|t| {
            let full = t.schema_name();
            name == full || name == full.replacen("/msg/", "/", 1)
        })
    }

    /// The `ros2msg` schema text (the type followed by its dependencies).
    pub fn schema_text(self) -> String {
        self.def().schema_text()
    }
}

impl From<MsgType> for &'static MsgDef {
    fn from(ty: MsgType) -> &'static MsgDef {
        ty.def()
    }
}

/// A message struct with its ROS 2 definition and CDR encoding.
pub trait Ros2Message: Serialize + DeserializeOwned {
    const DEF: &'static MsgDef;

    /// CDR payload with encapsulation header (little endian).
    fn encode(&self) -> Result<Vec<u8>, AdapterError> {
        crate::cdr::encode(self, Self::DEF.name)
    }

    /// [`Self::encode`] into a reused buffer (cleared first).
    fn encode_into(&self, buf: &mut Vec<u8>) -> Result<(), AdapterError> {
        crate::cdr::encode_into(self, Self::DEF.name, buf)
    }

    /// From a CDR payload with encapsulation header (either endianness); never panics.
    fn decode(payload: &[u8]) -> Result<Self, AdapterError> {
        crate::cdr::decode(payload, Self::DEF.name)
    }
}

macro_rules! ros2_message {
    ($($ty:ty => $def:expr),* $(,)?) => {
        $(impl Ros2Message for $ty {
            const DEF: &'static MsgDef = &$def;
        })*

        /// The definition of every message type with a [`Ros2Message`] struct.
        pub static MESSAGE_DEFS: &[&MsgDef] = &[$(&$def),*];
    };
}

/// The definition of a message type by schema name (`pkg/msg/Type`, or the ROS 1 style
/// `pkg/Type`).
pub fn find_def(name: &str) -> Option<&'static MsgDef> {
    MESSAGE_DEFS
        .iter()
        .copied()
        .find(|d| d.name == name || d.short_name() == name)
}

ros2_message! {
    Imu => sensor_msgs::IMU,
    JointState => sensor_msgs::JOINT_STATE,
    Image => sensor_msgs::IMAGE,
    CompressedImage => sensor_msgs::COMPRESSED_IMAGE,
    CameraInfo => sensor_msgs::CAMERA_INFO,
    PointCloud2 => sensor_msgs::POINT_CLOUD2,
    Odometry => nav_msgs::ODOMETRY,
    Path => nav_msgs::PATH,
    OccupancyGrid => nav_msgs::OCCUPANCY_GRID,
    GridMap => grid_map_msgs::GRID_MAP,
    Twist => geometry_msgs::TWIST,
    TwistStamped => geometry_msgs::TWIST_STAMPED,
    PoseStamped => geometry_msgs::POSE_STAMPED,
    PoseArray => geometry_msgs::POSE_ARRAY,
    TransformStamped => geometry_msgs::TRANSFORM_STAMPED,
    TfMessage => tf2_msgs::TF_MESSAGE,
    UInt8 => std_msgs::UINT8,
    Score => cotrate_msgs::SCORE,
    DiagnosticArray => diagnostic_msgs::DIAGNOSTIC_ARRAY,
    TerrainGrid => cotrate_sim_msgs::TERRAIN_GRID,
    HeightGrid => cotrate_sim_msgs::HEIGHT_GRID,
    TerrainEffortTable => cotrate_sim_msgs::EFFORT_TABLE,
}

/// Any supported message, decoded.
// One decoded message lives at a time, on the stack; boxing the large Odometry would allocate
// per message.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Ros2Msg {
    Imu(Imu),
    JointState(JointState),
    Odometry(Odometry),
    Twist(Twist),
    TwistStamped(TwistStamped),
}

impl Ros2Msg {
    /// The header stamp in ns, for message types that carry a header.
    pub fn header_stamp_ns(&self) -> Option<u64> {
        let t = match self {
            Ros2Msg::Imu(m) => m.header.stamp,
            Ros2Msg::JointState(m) => m.header.stamp,
            Ros2Msg::Odometry(m) => m.header.stamp,
            Ros2Msg::TwistStamped(m) => m.header.stamp,
            Ros2Msg::Twist(_) => return None,
        };
        u64::try_from(t.sec)
            .ok()
            .map(|s| s * 1_000_000_000 + t.nanosec as u64)
    }

    /// Decode a payload of type `ty`.
    pub fn decode(ty: MsgType, payload: &[u8]) -> Result<Ros2Msg, AdapterError> {
        Ok(match ty {
            MsgType::Imu => Ros2Msg::Imu(Imu::decode(payload)?),
            MsgType::JointState => Ros2Msg::JointState(JointState::decode(payload)?),
            MsgType::Odometry => Ros2Msg::Odometry(Odometry::decode(payload)?),
            MsgType::Twist => Ros2Msg::Twist(Twist::decode(payload)?),
            MsgType::TwistStamped => Ros2Msg::TwistStamped(TwistStamped::decode(payload)?),
        })
    }

    pub fn msg_type(&self) -> MsgType {
        match self {
            Ros2Msg::Imu(_) => MsgType::Imu,
            Ros2Msg::JointState(_) => MsgType::JointState,
            Ros2Msg::Odometry(_) => MsgType::Odometry,
            Ros2Msg::Twist(_) => MsgType::Twist,
            Ros2Msg::TwistStamped(_) => MsgType::TwistStamped,
        }
    }
}
