//! Message definitions and their `ros2msg` schema text, in the form rosbag2 (and the
//! `rosbags` writer of the real Jackal log) stores it in MCAP: the type's own fields with
//! fully qualified field types, then every transitive dependency once, depth first, each
//! after a line of 80 `=` and a `MSG: pkg/Type` line.

/// One ROS 2 message definition: its `pkg/msg/Type` name, field text, direct dependencies.
#[derive(Debug)]
pub struct MsgDef {
    /// Canonical ROS 2 name, as MCAP schema names and rosbag2 metadata spell it.
    pub name: &'static str,
    /// The `.msg` field lines (constants included), each ending in `\n`.
    pub body: &'static str,
    /// Message types the fields use (not builtin primitives).
    pub deps: &'static [&'static MsgDef],
}

impl MsgDef {
    /// `pkg/Type`: the name inside `MSG:` lines and field types.
    pub fn short_name(&self) -> String {
        self.name.replacen("/msg/", "/", 1)
    }

    /// Full `ros2msg` schema text.
    pub fn schema_text(&self) -> String {
        fn visit(d: &'static MsgDef, order: &mut Vec<&'static MsgDef>) {
            for &dep in d.deps {
                if !order.iter().any(|o| o.name == dep.name) {
                    order.push(dep);
                    visit(dep, order);
                }
            }
        }
        let mut order = Vec::new();
        for &dep in self.deps {
            if !order.iter().any(|o: &&MsgDef| o.name == dep.name) {
                order.push(dep);
                visit(dep, &mut order);
            }
        }
        let mut text = self.body.to_string();
        for d in order {
            text.push_str(&"=".repeat(80));
            text.push_str("\nMSG: ");
            text.push_str(&d.short_name());
            text.push('\n');
            text.push_str(d.body);
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use crate::ros2_msgs::{nav_msgs::ODOMETRY, sensor_msgs::POINT_CLOUD2};

    #[test]
    fn each_dependency_once_depth_first() {
        let s = ODOMETRY.schema_text();
        let blocks: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            blocks,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
            ]
        );
        assert!(s.starts_with("std_msgs/Header header\n"));
        assert!(POINT_CLOUD2.schema_text().contains("uint8 FLOAT32=7\n"));
    }
}
