//! The ROS 2 message types COTRATE reads and writes, as serde structs laid out exactly as
//! their CDR wire form (ROS 2 Humble definitions), plus their `ros2msg` schema texts.
//!
//! Strings, sequences and arrays over 32 go through the bounded helpers of [`crate::cdr`].
//!
//! ```
//! use cotrate_adapters::ros2_msgs::{Imu, Ros2Message};
//! let mut imu = Imu::default();
//! imu.linear_acceleration.z = 9.81;
//! let bytes = imu.encode().unwrap();
//! assert_eq!(&bytes[..4], &[0, 1, 0, 0]); // CDR little-endian encapsulation
//! assert_eq!(Imu::decode(&bytes).unwrap(), imu);
//! ```

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::cdr::{bounded_seq, bounded_string, bounded_string_seq, fixed_array};
use crate::AdapterError;

/// The supported message types.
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

    /// The ROS 2 type name, as MCAP schema names spell it.
    pub fn schema_name(self) -> &'static str {
        match self {
            MsgType::Imu => "sensor_msgs/msg/Imu",
            MsgType::JointState => "sensor_msgs/msg/JointState",
            MsgType::Odometry => "nav_msgs/msg/Odometry",
            MsgType::Twist => "geometry_msgs/msg/Twist",
            MsgType::TwistStamped => "geometry_msgs/msg/TwistStamped",
        }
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
        let (main, deps): (&str, &[&str]) = match self {
            MsgType::Imu => (
                IMU_MSG,
                &[HEADER_MSG, TIME_MSG, QUATERNION_MSG, VECTOR3_MSG],
            ),
            MsgType::JointState => (JOINT_STATE_MSG, &[HEADER_MSG, TIME_MSG]),
            MsgType::Odometry => (
                ODOMETRY_MSG,
                &[
                    HEADER_MSG,
                    TIME_MSG,
                    POSE_COV_MSG,
                    POSE_MSG,
                    POINT_MSG,
                    QUATERNION_MSG,
                    TWIST_COV_MSG,
                    TWIST_MSG,
                    VECTOR3_MSG,
                ],
            ),
            MsgType::Twist => (TWIST_MSG_BODY, &[VECTOR3_MSG]),
            MsgType::TwistStamped => (
                TWIST_STAMPED_MSG,
                &[HEADER_MSG, TIME_MSG, TWIST_MSG, VECTOR3_MSG],
            ),
        };
        let sep = "=".repeat(80);
        let mut text = main.to_string();
        for d in deps {
            text.push_str(&sep);
            text.push('\n');
            text.push_str(d);
        }
        text
    }
}

/// builtin_interfaces/msg/Time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the epoch (saturating at the `i32` seconds range).
    pub fn from_ns(ns: u64) -> Time {
        let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        Time {
            sec,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// std_msgs/msg/Header.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    #[serde(with = "bounded_string")]
    pub frame_id: String,
}

/// geometry_msgs/msg/Vector3 (and Point, same layout).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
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

/// sensor_msgs/msg/Imu.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}

/// sensor_msgs/msg/JointState.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    #[serde(with = "bounded_string_seq")]
    pub name: Vec<String>,
    #[serde(with = "bounded_seq")]
    pub position: Vec<f64>,
    #[serde(with = "bounded_seq")]
    pub velocity: Vec<f64>,
    #[serde(with = "bounded_seq")]
    pub effort: Vec<f64>,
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

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        TwistWithCovariance {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// nav_msgs/msg/Odometry.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    #[serde(with = "bounded_string")]
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

/// geometry_msgs/msg/TwistStamped.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    pub header: Header,
    pub twist: Twist,
}

/// A message struct with its ROS 2 type and CDR encoding.
pub trait Ros2Message: Serialize + DeserializeOwned {
    const TYPE: MsgType;

    /// CDR payload with encapsulation header (little endian).
    fn encode(&self) -> Result<Vec<u8>, AdapterError> {
        crate::cdr::encode(self, Self::TYPE.schema_name())
    }

    /// From a CDR payload with encapsulation header (either endianness); never panics.
    fn decode(payload: &[u8]) -> Result<Self, AdapterError> {
        crate::cdr::decode(payload, Self::TYPE.schema_name())
    }
}

impl Ros2Message for Imu {
    const TYPE: MsgType = MsgType::Imu;
}
impl Ros2Message for JointState {
    const TYPE: MsgType = MsgType::JointState;
}
impl Ros2Message for Odometry {
    const TYPE: MsgType = MsgType::Odometry;
}
impl Ros2Message for Twist {
    const TYPE: MsgType = MsgType::Twist;
}
impl Ros2Message for TwistStamped {
    const TYPE: MsgType = MsgType::TwistStamped;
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

const IMU_MSG: &str = "std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
";
const JOINT_STATE_MSG: &str = "std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
";
const ODOMETRY_MSG: &str = "std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
";
const TWIST_MSG_BODY: &str = "geometry_msgs/Vector3 linear
geometry_msgs/Vector3 angular
";
const TWIST_STAMPED_MSG: &str = "std_msgs/Header header
geometry_msgs/Twist twist
";
const HEADER_MSG: &str = "MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
";
const TIME_MSG: &str = "MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";
const QUATERNION_MSG: &str = "MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
";
const VECTOR3_MSG: &str = "MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
";
const POINT_MSG: &str = "MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
";
const POSE_MSG: &str = "MSG: geometry_msgs/Pose
geometry_msgs/Point position
geometry_msgs/Quaternion orientation
";
const POSE_COV_MSG: &str = "MSG: geometry_msgs/PoseWithCovariance
geometry_msgs/Pose pose
float64[36] covariance
";
const TWIST_MSG: &str = "MSG: geometry_msgs/Twist
geometry_msgs/Vector3 linear
geometry_msgs/Vector3 angular
";
const TWIST_COV_MSG: &str = "MSG: geometry_msgs/TwistWithCovariance
geometry_msgs/Twist twist
float64[36] covariance
";
