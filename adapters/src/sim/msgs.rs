//! ROS 2 messages the simulated world publishes: serde mirrors of the message layouts,
//! serialised to CDR (little endian, with the 4-byte encapsulation header) by the `cdr`
//! crate, and their full `ros2msg` schema text including every dependency, as MCAP's `ros2`
//! profile requires.
//!
//! Standard types: sensor_msgs/{Imu, JointState, Image, CameraInfo, PointCloud2},
//! nav_msgs/Odometry, geometry_msgs/{Twist, PoseStamped, PoseArray}, tf2_msgs/TFMessage,
//! std_msgs/UInt8. Ground-truth types (package `cotrate_sim_msgs`, documented in the schema
//! text): `TerrainGrid`, `HeightGrid`, `TerrainEffortTable`.

use serde::ser::{Serialize, SerializeTuple, Serializer};

/// builtin_interfaces/Time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    pub fn from_ns(ns: u64) -> Self {
        Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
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

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl From<[f64; 4]> for Quaternion {
    fn from(q: [f64; 4]) -> Self {
        Quaternion {
            x: q[0],
            y: q[1],
            z: q[2],
            w: q[3],
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// Fixed array of 36 doubles (serde derives stop at 32).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cov36(pub [f64; 36]);

impl Serialize for Cov36 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

/// A byte sequence serialised in one call (`uint8[]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bytes<'a>(pub &'a [u8]);

impl Serialize for Bytes<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0)
    }
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JointState<'a> {
    pub header: Header,
    pub name: &'a [String],
    pub position: &'a [f64],
    pub velocity: &'a [f64],
    pub effort: &'a [f64],
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Cov36,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Cov36,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Image<'a> {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Bytes<'a>,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RegionOfInterest {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterest,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PointField {
    pub name: String,
    pub offset: u32,
    pub datatype: u8,
    pub count: u32,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PointCloud2<'a> {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub fields: &'a [PointField],
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    pub data: Bytes<'a>,
    pub is_dense: bool,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseArray {
    pub header: Header,
    pub poses: Vec<Pose>,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct UInt8 {
    pub data: u8,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TerrainGrid<'a> {
    pub header: Header,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    pub origin: Vector3,
    pub class_names: Vec<String>,
    pub data: Bytes<'a>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HeightGrid<'a> {
    pub header: Header,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    pub origin: Vector3,
    pub solid: &'a [f32],
    pub canopy: &'a [f32],
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TerrainEffortTable {
    pub header: Header,
    pub robot: String,
    pub names: Vec<String>,
    pub ids: Vec<u8>,
    pub mean_power_w: Vec<f64>,
    pub effort: Vec<f64>,
    pub rolling_resistance: Vec<f64>,
    pub sinkage_m: Vec<f64>,
    pub slip: Vec<f64>,
    pub roughness_rms_m: Vec<f64>,
}

/// Serialise `msg` as CDR little endian into `buf` (cleared first).
pub fn encode<T: Serialize>(msg: &T, buf: &mut Vec<u8>) -> Result<(), String> {
    buf.clear();
    cdr::serialize_into::<_, _, _, cdr::CdrLe>(&mut *buf, msg, cdr::Infinite)
        .map_err(|e| e.to_string())
}

/// A message definition: name, body text, direct dependencies.
pub struct MsgDef {
    pub name: &'static str,
    pub body: &'static str,
    pub deps: &'static [&'static MsgDef],
}

impl MsgDef {
    /// Full `ros2msg` schema text: the body, then every transitive dependency once, each
    /// after a separator line and `MSG: <name>`.
    pub fn schema_text(&self) -> String {
        let mut order: Vec<&'static MsgDef> = Vec::new();
        fn visit(d: &'static MsgDef, order: &mut Vec<&'static MsgDef>) {
            for dep in d.deps {
                if !order.iter().any(|o| o.name == dep.name) {
                    order.push(dep);
                    visit(dep, order);
                }
            }
        }
        for dep in self.deps {
            if !order.iter().any(|o| o.name == dep.name) {
                order.push(dep);
                visit(dep, &mut order);
            }
        }
        let mut s = self.body.to_string();
        for d in order {
            s.push_str("\n================================================================================\nMSG: ");
            s.push_str(d.name);
            s.push('\n');
            s.push_str(d.body);
        }
        s
    }
}

pub static TIME: MsgDef = MsgDef {
    name: "builtin_interfaces/Time",
    body: "int32 sec\nuint32 nanosec\n",
    deps: &[],
};
pub static HEADER: MsgDef = MsgDef {
    name: "std_msgs/Header",
    body: "builtin_interfaces/Time stamp\nstring frame_id\n",
    deps: &[&TIME],
};
pub static VECTOR3: MsgDef = MsgDef {
    name: "geometry_msgs/Vector3",
    body: "float64 x\nfloat64 y\nfloat64 z\n",
    deps: &[],
};
pub static POINT: MsgDef = MsgDef {
    name: "geometry_msgs/Point",
    body: "float64 x\nfloat64 y\nfloat64 z\n",
    deps: &[],
};
pub static QUATERNION: MsgDef = MsgDef {
    name: "geometry_msgs/Quaternion",
    body: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    deps: &[],
};
pub static POSE: MsgDef = MsgDef {
    name: "geometry_msgs/Pose",
    body: "Point position\nQuaternion orientation\n",
    deps: &[&POINT, &QUATERNION],
};
pub static TWIST: MsgDef = MsgDef {
    name: "geometry_msgs/Twist",
    body: "Vector3 linear\nVector3 angular\n",
    deps: &[&VECTOR3],
};
pub static POSE_COV: MsgDef = MsgDef {
    name: "geometry_msgs/PoseWithCovariance",
    body: "Pose pose\nfloat64[36] covariance\n",
    deps: &[&POSE],
};
pub static TWIST_COV: MsgDef = MsgDef {
    name: "geometry_msgs/TwistWithCovariance",
    body: "Twist twist\nfloat64[36] covariance\n",
    deps: &[&TWIST],
};
pub static IMU: MsgDef = MsgDef {
    name: "sensor_msgs/Imu",
    body: "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n",
    deps: &[&HEADER, &QUATERNION, &VECTOR3],
};
pub static JOINT_STATE: MsgDef = MsgDef {
    name: "sensor_msgs/JointState",
    body: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    deps: &[&HEADER],
};
pub static ODOMETRY: MsgDef = MsgDef {
    name: "nav_msgs/Odometry",
    body: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    deps: &[&HEADER, &POSE_COV, &TWIST_COV],
};
pub static IMAGE: MsgDef = MsgDef {
    name: "sensor_msgs/Image",
    body: "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
    deps: &[&HEADER],
};
pub static ROI: MsgDef = MsgDef {
    name: "sensor_msgs/RegionOfInterest",
    body: "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
    deps: &[],
};
pub static CAMERA_INFO: MsgDef = MsgDef {
    name: "sensor_msgs/CameraInfo",
    body: "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
    deps: &[&HEADER, &ROI],
};
pub static POINT_FIELD: MsgDef = MsgDef {
    name: "sensor_msgs/PointField",
    body: "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n",
    deps: &[],
};
pub static POINT_CLOUD2: MsgDef = MsgDef {
    name: "sensor_msgs/PointCloud2",
    body: "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
    deps: &[&HEADER, &POINT_FIELD],
};
pub static TRANSFORM: MsgDef = MsgDef {
    name: "geometry_msgs/Transform",
    body: "Vector3 translation\nQuaternion rotation\n",
    deps: &[&VECTOR3, &QUATERNION],
};
pub static TRANSFORM_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/TransformStamped",
    body: "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    deps: &[&HEADER, &TRANSFORM],
};
pub static TF_MESSAGE: MsgDef = MsgDef {
    name: "tf2_msgs/TFMessage",
    body: "geometry_msgs/TransformStamped[] transforms\n",
    deps: &[&TRANSFORM_STAMPED],
};
pub static POSE_STAMPED: MsgDef = MsgDef {
    name: "geometry_msgs/PoseStamped",
    body: "std_msgs/Header header\nPose pose\n",
    deps: &[&HEADER, &POSE],
};
pub static POSE_ARRAY: MsgDef = MsgDef {
    name: "geometry_msgs/PoseArray",
    body: "std_msgs/Header header\nPose[] poses\n",
    deps: &[&HEADER, &POSE],
};
pub static UINT8: MsgDef = MsgDef {
    name: "std_msgs/UInt8",
    body: "uint8 data\n",
    deps: &[],
};
pub static TERRAIN_GRID: MsgDef = MsgDef {
    name: "cotrate_sim_msgs/TerrainGrid",
    body: "# Ground-truth terrain class of every cell of the simulated world (frame `world`,\n\
# which coincides with `odom` at the start of the log).\n\
uint8 OBSTACLE=254\n\
std_msgs/Header header\n\
float32 resolution           # cell edge (m)\n\
uint32 width                 # cells along x\n\
uint32 height                # cells along y\n\
geometry_msgs/Point origin   # world position of the outer corner of cell (0, 0)\n\
string[] class_names         # class_names[id] names terrain id `id`\n\
uint8[] data                 # row-major, data[iy * width + ix]: terrain id or OBSTACLE\n",
    deps: &[&HEADER, &POINT],
};
pub static HEIGHT_GRID: MsgDef = MsgDef {
    name: "cotrate_sim_msgs/HeightGrid",
    body: "# Ground-truth heightfield of the simulated world on the same grid as TerrainGrid.\n\
std_msgs/Header header\n\
float32 resolution           # cell edge (m)\n\
uint32 width                 # cells along x\n\
uint32 height                # cells along y\n\
geometry_msgs/Point origin   # world position of the outer corner of cell (0, 0)\n\
float32[] solid              # solid surface height (m): ground, curbs, rocks, walls\n\
float32[] canopy             # vegetation height above `solid` (m)\n",
    deps: &[&HEADER, &POINT],
};
pub static EFFORT_TABLE: MsgDef = MsgDef {
    name: "cotrate_sim_msgs/TerrainEffortTable",
    body: "# Ground-truth effort per terrain for one robot: mean simulated motor power while\n\
# driving straight at nominal speed on flat ground of that terrain, and that power\n\
# normalised by the largest one (effort in (0, 1]). Arrays are indexed by terrain id.\n\
std_msgs/Header header\n\
string robot\n\
string[] names\n\
uint8[] ids\n\
float64[] mean_power_w\n\
float64[] effort\n\
float64[] rolling_resistance\n\
float64[] sinkage_m\n\
float64[] slip\n\
float64[] roughness_rms_m\n",
    deps: &[&HEADER],
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_text_lists_each_dependency_once() {
        let s = ODOMETRY.schema_text();
        assert_eq!(s.matches("MSG: std_msgs/Header").count(), 1);
        assert_eq!(s.matches("MSG: geometry_msgs/Quaternion").count(), 1);
        assert!(s.contains("MSG: builtin_interfaces/Time"));
        assert!(s.starts_with("std_msgs/Header header\n"));
    }

    #[test]
    fn cdr_has_encapsulation_and_alignment() {
        let mut buf = Vec::new();
        let h = Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "a".into(),
        };
        encode(
            &PoseStamped {
                header: h,
                pose: Pose {
                    position: [1.0, 2.0, 3.0].into(),
                    orientation: [0.0, 0.0, 0.0, 1.0].into(),
                },
            },
            &mut buf,
        )
        .unwrap();
        assert_eq!(&buf[..4], &[0, 1, 0, 0]);
        // sec, nanosec, len=2, "a\0", pad to 8 -> first f64 at payload offset 16.
        assert_eq!(buf.len(), 4 + 16 + 7 * 8);
        assert_eq!(f64::from_le_bytes(buf[20..28].try_into().unwrap()), 1.0);
    }
}
