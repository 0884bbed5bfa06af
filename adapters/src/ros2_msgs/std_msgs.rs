//! `builtin_interfaces` and `std_msgs`: Time, Header, UInt8, Float32MultiArray (with its
//! MultiArrayLayout and MultiArrayDimension, the layer arrays of a grid map).

use serde::{Deserialize, Serialize};

use super::schema::MsgDef;
use crate::cdr::{bounded_seq, bounded_string, bulk_seq};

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

impl Header {
    /// A header stamped `t_ns` in frame `frame_id`.
    pub fn new(t_ns: u64, frame_id: &str) -> Header {
        Header {
            stamp: Time::from_ns(t_ns),
            frame_id: frame_id.to_string(),
        }
    }
}

/// std_msgs/msg/UInt8.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UInt8 {
    pub data: u8,
}

/// std_msgs/msg/MultiArrayDimension.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    #[serde(with = "bounded_string")]
    pub label: String,
    pub size: u32,
    pub stride: u32,
}

/// std_msgs/msg/MultiArrayLayout.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    #[serde(with = "bounded_seq")]
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}

/// std_msgs/msg/Float32MultiArray.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float32MultiArray {
    pub layout: MultiArrayLayout,
    #[serde(with = "bulk_seq")]
    pub data: Vec<f32>,
}

pub static TIME: MsgDef = MsgDef {
    name: "builtin_interfaces/msg/Time",
    body: "int32 sec\nuint32 nanosec\n",
    deps: &[],
};
pub static HEADER: MsgDef = MsgDef {
    name: "std_msgs/msg/Header",
    body: "builtin_interfaces/Time stamp\nstring frame_id\n",
    deps: &[&TIME],
};
pub static UINT8: MsgDef = MsgDef {
    name: "std_msgs/msg/UInt8",
    body: "uint8 data\n",
    deps: &[],
};
pub static MULTI_ARRAY_DIMENSION: MsgDef = MsgDef {
    name: "std_msgs/msg/MultiArrayDimension",
    body: "string label\nuint32 size\nuint32 stride\n",
    deps: &[],
};
pub static MULTI_ARRAY_LAYOUT: MsgDef = MsgDef {
    name: "std_msgs/msg/MultiArrayLayout",
    body: "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n",
    deps: &[&MULTI_ARRAY_DIMENSION],
};
pub static FLOAT32_MULTI_ARRAY: MsgDef = MsgDef {
    name: "std_msgs/msg/Float32MultiArray",
    body: "std_msgs/MultiArrayLayout layout\nfloat32[] data\n",
    deps: &[&MULTI_ARRAY_LAYOUT],
};
