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

/// The definition is the interface package's `cotrate_msgs/msg/Score.msg`, so the MCAP
/// schema, the live topic and a ROS 2 workspace build of the package agree.
pub static SCORE: MsgDef = MsgDef {
    name: "cotrate_msgs/msg/Score",
    body: include_str!("../../../cotrate_msgs/msg/Score.msg"),
    deps: &[&HEADER],
};

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::mcap_writer::Ros2McapWriter;
    use crate::ros2_msgs::Ros2Message;

    /// The schema an MCAP output embeds for `/cotrate/score` is the package's `.msg` text
    /// followed by its dependencies.
    #[test]
    fn the_mcap_schema_is_the_interface_package_msg_file() {
        let pkg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cotrate_msgs");
        let msg = std::fs::read_to_string(pkg.join("msg/Score.msg")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("score.mcap");
        let mut w = Ros2McapWriter::create(&out).unwrap();
        let id = w.add_topic("/cotrate/score", Score::DEF).unwrap();
        let score = Score {
            header: Header::new(1_000_000_000, "base_link"),
            score: 0.5,
        };
        w.write_message(id, 1_000_000_000, &score).unwrap();
        w.finish().unwrap();
        let bytes = std::fs::read(&out).unwrap();
        let m = mcap::MessageStream::new(&bytes)
            .unwrap()
            .next()
            .unwrap()
            .unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "cotrate_msgs/msg/Score");
        let text = std::str::from_utf8(&schema.data).unwrap();
        assert!(text.starts_with(&msg), "schema:\n{text}");
        assert!(text.contains("MSG: std_msgs/Header\n"));
        let xml = std::fs::read_to_string(pkg.join("package.xml")).unwrap();
        assert!(xml.contains("<depend>std_msgs</depend>"));
        let cmake = std::fs::read_to_string(pkg.join("CMakeLists.txt")).unwrap();
        assert!(cmake.contains("\"msg/Score.msg\"") && cmake.contains("DEPENDENCIES std_msgs"));
    }
}
