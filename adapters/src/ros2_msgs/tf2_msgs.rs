//! `tf2_msgs`: TFMessage.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::{TransformStamped, TRANSFORM_STAMPED};
use super::schema::MsgDef;
use crate::cdr::bounded_seq;

/// tf2_msgs/msg/TFMessage.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    #[serde(with = "bounded_seq")]
    pub transforms: Vec<TransformStamped>,
}

pub static TF_MESSAGE: MsgDef = MsgDef {
    name: "tf2_msgs/msg/TFMessage",
    body: "geometry_msgs/TransformStamped[] transforms\n",
    deps: &[&TRANSFORM_STAMPED],
};
