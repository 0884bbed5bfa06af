//! `sensor_msgs`: Imu, JointState, Image, CompressedImage, CameraInfo, PointCloud2.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::{Quaternion, Vector3, QUATERNION, VECTOR3};
use super::schema::MsgDef;
use super::std_msgs::{Header, HEADER};
use crate::cdr::{bounded_seq, bounded_string, bounded_string_seq, bulk_bytes};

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

/// sensor_msgs/msg/Image.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    /// `rgb8`, `mono8`, ...
    #[serde(with = "bounded_string")]
    pub encoding: String,
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    #[serde(with = "bulk_bytes")]
    pub data: Vec<u8>,
}

/// sensor_msgs/msg/CompressedImage.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    /// `jpeg`, `png`, or `<encoding>; <jpeg|png> compressed <format>` (image_transport).
    #[serde(with = "bounded_string")]
    pub format: String,
    #[serde(with = "bulk_bytes")]
    pub data: Vec<u8>,
}

/// sensor_msgs/msg/RegionOfInterest.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

/// sensor_msgs/msg/CameraInfo.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    #[serde(with = "bounded_string")]
    pub distortion_model: String,
    #[serde(with = "bounded_seq")]
    pub d: Vec<f64>,
    /// Intrinsics K, row-major 3 x 3.
    pub k: [f64; 9],
    /// Rectification rotation R, row-major 3 x 3 (identity for a monocular camera).
    pub r: [f64; 9],
    /// Projection P = [K' | t], row-major 3 x 4.
    pub p: [f64; 12],
    /// Binning and region of interest (0 and empty: full resolution, whole image).
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterest,
}

/// sensor_msgs/msg/PointField.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointField {
    #[serde(with = "bounded_string")]
    pub name: String,
    pub offset: u32,
    /// One of the `PointField::*` datatype constants ([`PointField::FLOAT32`], ...).
    pub datatype: u8,
    pub count: u32,
}

impl PointField {
    pub const INT8: u8 = 1;
    pub const UINT8: u8 = 2;
    pub const INT16: u8 = 3;
    pub const UINT16: u8 = 4;
    pub const INT32: u8 = 5;
    pub const UINT32: u8 = 6;
    pub const FLOAT32: u8 = 7;
    pub const FLOAT64: u8 = 8;

    /// One element of `datatype` named `name` at byte `offset` of a point.
    pub fn new(name: &str, offset: u32, datatype: u8) -> PointField {
        PointField {
            name: name.to_string(),
            offset,
            datatype,
            count: 1,
        }
    }

    /// The `x, y, z, intensity` float32 layout (point_step 16) of the simulator and of most
    /// LiDAR drivers.
    pub fn xyzi_f32() -> Vec<PointField> {
        ["x", "y", "z", "intensity"]
            .iter()
            .zip(0..)
            .map(|(name, i)| PointField::new(name, 4 * i, PointField::FLOAT32))
            .collect()
    }
}

/// sensor_msgs/msg/PointCloud2.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    #[serde(with = "bounded_seq")]
    pub fields: Vec<PointField>,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    #[serde(with = "bulk_bytes")]
    pub data: Vec<u8>,
    pub is_dense: bool,
}

pub static IMU: MsgDef = MsgDef {
    name: "sensor_msgs/msg/Imu",
    body: "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n",
    deps: &[&HEADER, &QUATERNION, &VECTOR3],
};
pub static JOINT_STATE: MsgDef = MsgDef {
    name: "sensor_msgs/msg/JointState",
    body: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    deps: &[&HEADER],
};
pub static IMAGE: MsgDef = MsgDef {
    name: "sensor_msgs/msg/Image",
    body: "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n",
    deps: &[&HEADER],
};
pub static COMPRESSED_IMAGE: MsgDef = MsgDef {
    name: "sensor_msgs/msg/CompressedImage",
    body: "std_msgs/Header header\nstring format\nuint8[] data\n",
    deps: &[&HEADER],
};
pub static ROI: MsgDef = MsgDef {
    name: "sensor_msgs/msg/RegionOfInterest",
    body: "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
    deps: &[],
};
pub static CAMERA_INFO: MsgDef = MsgDef {
    name: "sensor_msgs/msg/CameraInfo",
    body: "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
    deps: &[&HEADER, &ROI],
};
pub static POINT_FIELD: MsgDef = MsgDef {
    name: "sensor_msgs/msg/PointField",
    body: "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n",
    deps: &[],
};
pub static POINT_CLOUD2: MsgDef = MsgDef {
    name: "sensor_msgs/msg/PointCloud2",
    body: "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
    deps: &[&HEADER, &POINT_FIELD],
};
