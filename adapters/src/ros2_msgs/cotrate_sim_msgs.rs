//! `cotrate_sim_msgs`: the ground truth a simulated log carries (`cotrate-sim` writes them,
//! [`crate::labelled_log`] reads the effort table). Documented in their schema text.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::{Point, POINT};
use super::schema::MsgDef;
use super::std_msgs::{Header, HEADER};
use crate::cdr::{bounded_seq, bounded_string, bounded_string_seq, bulk_bytes, bulk_seq};

/// cotrate_sim_msgs/msg/TerrainGrid.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TerrainGrid {
    pub header: Header,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    pub origin: Point,
    #[serde(with = "bounded_string_seq")]
    pub class_names: Vec<String>,
    #[serde(with = "bulk_bytes")]
    pub data: Vec<u8>,
}

/// cotrate_sim_msgs/msg/HeightGrid.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HeightGrid {
    pub header: Header,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    pub origin: Point,
    #[serde(with = "bulk_seq")]
    pub solid: Vec<f32>,
    #[serde(with = "bulk_seq")]
    pub canopy: Vec<f32>,
}

/// cotrate_sim_msgs/msg/TerrainEffortTable.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TerrainEffortTable {
    pub header: Header,
    #[serde(with = "bounded_string")]
    pub robot: String,
    #[serde(with = "bounded_string_seq")]
    pub names: Vec<String>,
    #[serde(with = "bounded_seq")]
    pub ids: Vec<u8>,
    #[serde(with = "bounded_seq")]
    pub mean_power_w: Vec<f64>,
    #[serde(with = "bounded_seq")]
    pub effort: Vec<f64>,
    #[serde(with = "bounded_seq")]
    pub rolling_resistance: Vec<f64>,
    #[serde(with = "bounded_seq")]
    pub sinkage_m: Vec<f64>,
    #[serde(with = "bounded_seq")]
    pub slip: Vec<f64>,
    #[serde(with = "bounded_seq")]
    pub roughness_rms_m: Vec<f64>,
}

pub static TERRAIN_GRID: MsgDef = MsgDef {
    name: "cotrate_sim_msgs/msg/TerrainGrid",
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
    name: "cotrate_sim_msgs/msg/HeightGrid",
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
    name: "cotrate_sim_msgs/msg/TerrainEffortTable",
    body: "# Ground-truth effort per terrain for one robot: mean simulated motor power while\n\
# driving straight at nominal speed on flat ground of that terrain, and that power\n\
# min-max normalised over the terrains (easiest 0, hardest 1). Arrays are indexed by id.\n\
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
