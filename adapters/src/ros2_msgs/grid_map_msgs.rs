//! `grid_map_msgs` (ROS 2 grid_map): GridMap and GridMapInfo, the layered 2.5-D map
//! (`elevation`, `traversability`, `count`) the navigation stage publishes.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::{Pose, POSE};
use super::schema::MsgDef;
use super::std_msgs::{Float32MultiArray, Header, FLOAT32_MULTI_ARRAY, HEADER};
use crate::cdr::{bounded_seq, bounded_string_seq};

/// grid_map_msgs/msg/GridMapInfo.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GridMapInfo {
    /// Cell edge (m).
    pub resolution: f64,
    /// Map extent along x (m).
    pub length_x: f64,
    /// Map extent along y (m).
    pub length_y: f64,
    /// Pose of the map centre in the header frame.
    pub pose: Pose,
}

/// grid_map_msgs/msg/GridMap: one `Float32MultiArray` per layer, `data[i]` holding
/// `layers[i]` (grid_map stores them column-major, dimensions `column_index`, `row_index`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GridMap {
    pub header: Header,
    pub info: GridMapInfo,
    #[serde(with = "bounded_string_seq")]
    pub layers: Vec<String>,
    #[serde(with = "bounded_string_seq")]
    pub basic_layers: Vec<String>,
    #[serde(with = "bounded_seq")]
    pub data: Vec<Float32MultiArray>,
    /// Circular-buffer start indices (0 for a map that does not scroll in place).
    pub outer_start_index: u16,
    pub inner_start_index: u16,
}

pub static GRID_MAP_INFO: MsgDef = MsgDef {
    name: "grid_map_msgs/msg/GridMapInfo",
    body: "float64 resolution\nfloat64 length_x\nfloat64 length_y\ngeometry_msgs/Pose pose\n",
    deps: &[&POSE],
};
pub static GRID_MAP: MsgDef = MsgDef {
    name: "grid_map_msgs/msg/GridMap",
    body: "std_msgs/Header header\ngrid_map_msgs/GridMapInfo info\nstring[] layers\nstring[] basic_layers\nstd_msgs/Float32MultiArray[] data\nuint16 outer_start_index\nuint16 inner_start_index\n",
    deps: &[&HEADER, &GRID_MAP_INFO, &FLOAT32_MULTI_ARRAY],
};
