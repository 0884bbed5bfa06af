//! `diagnostic_msgs`: DiagnosticArray, DiagnosticStatus, KeyValue (ROS 2 Humble). `cotrate
//! live` publishes one status per executive rate group on `/diagnostics` once per second,
//! the convention operators watch (`rqt_robot_monitor`, `ros2 topic echo /diagnostics`).

use serde::{Deserialize, Serialize};

use super::schema::MsgDef;
use super::std_msgs::{Header, HEADER};
use crate::cdr::{bounded_seq, bounded_string};

/// diagnostic_msgs/msg/KeyValue.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    #[serde(with = "bounded_string")]
    pub key: String,
    #[serde(with = "bounded_string")]
    pub value: String,
}

/// diagnostic_msgs/msg/DiagnosticStatus (`level`: [`DiagnosticStatus::OK`] ..
/// [`DiagnosticStatus::STALE`]; ROS 2 `byte` is one octet).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    #[serde(with = "bounded_string")]
    pub name: String,
    #[serde(with = "bounded_string")]
    pub message: String,
    #[serde(with = "bounded_string")]
    pub hardware_id: String,
    #[serde(with = "bounded_seq")]
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// diagnostic_msgs/msg/DiagnosticArray.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    #[serde(with = "bounded_seq")]
    pub status: Vec<DiagnosticStatus>,
}

pub static KEY_VALUE: MsgDef = MsgDef {
    name: "diagnostic_msgs/msg/KeyValue",
    body: "string key\nstring value\n",
    deps: &[],
};
pub static DIAGNOSTIC_STATUS: MsgDef = MsgDef {
    name: "diagnostic_msgs/msg/DiagnosticStatus",
    body: "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values\n",
    deps: &[&KEY_VALUE],
};
pub static DIAGNOSTIC_ARRAY: MsgDef = MsgDef {
    name: "diagnostic_msgs/msg/DiagnosticArray",
    body: "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n",
    deps: &[&HEADER, &DIAGNOSTIC_STATUS],
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2_msgs::Ros2Message;

    /// The CDR layout a ROS 2 peer expects: header, status count, then per status the level
    /// octet followed by three strings (4-aligned lengths) and the key/value sequence.
    #[test]
    fn a_diagnostic_array_round_trips_and_has_the_ros2_wire_layout() {
        let a = DiagnosticArray {
            header: Header::new(2_500_000_000, ""),
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "cotrate: vision".into(),
                message: "2 overruns".into(),
                hardware_id: "cotrate".into(),
                values: vec![KeyValue {
                    key: "p99_us".into(),
                    value: "41000".into(),
                }],
            }],
        };
        let bytes = a.encode().unwrap();
        assert_eq!(DiagnosticArray::decode(&bytes).unwrap(), a);
        // encapsulation 4, stamp 8, frame_id "" = len 1 + NUL (4 + 1, padded to 4) = 8,
        // then the status count at offset 4 + 8 + 8 = 20 (body offset 16).
        assert_eq!(u32::from_le_bytes(bytes[20..24].try_into().unwrap()), 1);
        assert_eq!(bytes[24], DiagnosticStatus::WARN);
        // name length after the level octet, aligned to 4.
        assert_eq!(u32::from_le_bytes(bytes[28..32].try_into().unwrap()), 16);
        assert!(DIAGNOSTIC_ARRAY
            .schema_text()
            .contains("MSG: diagnostic_msgs/KeyValue"));
    }
}
