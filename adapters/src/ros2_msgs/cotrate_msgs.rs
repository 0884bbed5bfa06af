//! `cotrate_msgs`: COTRATE's own outputs. Score: one traversability score `T_S` in [0, 1]
//! of the terrain assessment module (paper, "Problem definition": scores learned from the
//! proprioceptive and inertial data), stamped with the window it was computed from.

use serde::{Deserialize, Serialize};

use super::schema::MsgDef;
use super::std_msgs::{Header, HEADER};

/// cotrate_msgs/msg/Score.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Score {
    pub header: Header,
    pub score: f32,
}

pub static SCORE: MsgDef = MsgDef {
    name: "cotrate_msgs/msg/Score",
    body: "std_msgs/Header header\nfloat32 score\n",
    deps: &[&HEADER],
};
