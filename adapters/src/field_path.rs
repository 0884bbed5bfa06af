//! Field paths: from a profile channel's `field` string to a scalar of a decoded ROS 2 message.
//!
//! Grammar: a dotted path into the message as ROS names it, with `[i]` for an array element:
//! `linear_acceleration.z`, `twist.twist.linear.x` (Odometry), `linear.x` (Twist),
//! `twist.linear.x` (TwistStamped), `pose.covariance[35]`, `header.stamp.sec`. JointState
//! arrays take an index or a joint name: `position[3]`, `effort[front_left_knee]` (the name is
//! looked up in the message's `name` list, so the publisher's joint order does not matter).
//!
//! A path is resolved once, at open, into a [`FieldGetter`]; reading a value per message is
//! then a slot lookup in a flattened copy of the message (fixed layouts) or an array access.
//!
//! ```
//! use cotrate_adapters::field_path::FieldGetter;
//! use cotrate_adapters::ros2_msgs::{MsgType, Ros2Msg, Twist};
//! let g = FieldGetter::resolve(MsgType::Twist, "angular.z").unwrap();
//! let mut t = Twist::default();
//! t.angular.z = 0.5;
//! assert_eq!(g.get(&Ros2Msg::Twist(t)), Some(0.5));
//! ```

use crate::ros2_msgs::{Header, MsgType, Quaternion, Ros2Msg, Vector3};

/// Slots in the largest flattened layout (Odometry: 87).
const MAX_SLOTS: usize = 96;

/// One part of a fixed message layout.
#[derive(Clone, Copy)]
enum Part {
    /// `prefix.sec`, `prefix.nanosec`.
    Stamp(&'static str),
    /// `prefix.x|y|z`.
    Vec3(&'static str),
    /// `prefix.x|y|z|w`.
    Quat(&'static str),
    /// `prefix[i]`, i < n.
    Array(&'static str, usize),
}

impl Part {
    fn slots(self) -> usize {
        match self {
            Part::Stamp(_) => 2,
            Part::Vec3(_) => 3,
            Part::Quat(_) => 4,
            Part::Array(_, n) => n,
        }
    }

    /// Slot of `path` within this part, if it names one.
    fn find(self, path: &str) -> Option<usize> {
        let member = |prefix: &str, names: &[&str]| {
            let rest = path.strip_prefix(prefix)?.strip_prefix('.')?;
            names.iter().position(|n| *n == rest)
        };
        match self {
            Part::Stamp(p) => member(p, &["sec", "nanosec"]),
            Part::Vec3(p) => member(p, &["x", "y", "z"]),
            Part::Quat(p) => member(p, &["x", "y", "z", "w"]),
            Part::Array(p, n) => {
                let i: usize = path
                    .strip_prefix(p)?
                    .strip_prefix('[')?
                    .strip_suffix(']')?
                    .parse()
                    .ok()?;
                (i < n).then_some(i)
            }
        }
    }
}

const IMU_LAYOUT: &[Part] = &[
    Part::Stamp("header.stamp"),
    Part::Quat("orientation"),
    Part::Array("orientation_covariance", 9),
    Part::Vec3("angular_velocity"),
    Part::Array("angular_velocity_covariance", 9),
    Part::Vec3("linear_acceleration"),
    Part::Array("linear_acceleration_covariance", 9),
];
const ODOMETRY_LAYOUT: &[Part] = &[
    Part::Stamp("header.stamp"),
    Part::Vec3("pose.pose.position"),
    Part::Quat("pose.pose.orientation"),
    Part::Array("pose.covariance", 36),
    Part::Vec3("twist.twist.linear"),
    Part::Vec3("twist.twist.angular"),
    Part::Array("twist.covariance", 36),
];
const TWIST_LAYOUT: &[Part] = &[Part::Vec3("linear"), Part::Vec3("angular")];
const TWIST_STAMPED_LAYOUT: &[Part] = &[
    Part::Stamp("header.stamp"),
    Part::Vec3("twist.linear"),
    Part::Vec3("twist.angular"),
];
const JOINT_STATE_LAYOUT: &[Part] = &[Part::Stamp("header.stamp")];

fn layout(ty: MsgType) -> &'static [Part] {
    match ty {
        MsgType::Imu => IMU_LAYOUT,
        MsgType::Odometry => ODOMETRY_LAYOUT,
        MsgType::Twist => TWIST_LAYOUT,
        MsgType::TwistStamped => TWIST_STAMPED_LAYOUT,
        MsgType::JointState => JOINT_STATE_LAYOUT,
    }
}

/// Which JointState array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointArray {
    Position,
    Velocity,
    Effort,
}

/// An element of a JointState array: by index or by joint name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JointKey {
    Index(usize),
    Name(String),
}

/// A resolved field path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FieldGetter {
    /// A slot of the message's fixed flattened layout.
    Slot { ty: MsgType, slot: usize },
    /// A JointState array element.
    Joint { array: JointArray, key: JointKey },
}

impl FieldGetter {
    /// Resolve `path` for messages of type `ty`; `None` if the path names no scalar of it.
    pub fn resolve(ty: MsgType, path: &str) -> Option<FieldGetter> {
        let mut base = 0;
        for part in layout(ty) {
            if let Some(i) = part.find(path) {
                return Some(FieldGetter::Slot { ty, slot: base + i });
            }
            base += part.slots();
        }
        if ty != MsgType::JointState {
            return None;
        }
        let (name, rest) = path.split_once('[')?;
        let key = rest.strip_suffix(']')?;
        let array = match name {
            "position" => JointArray::Position,
            "velocity" => JointArray::Velocity,
            "effort" => JointArray::Effort,
            _ => return None,
        };
        if key.is_empty() || key.contains(['[', ']']) {
            return None;
        }
        let key = match key.parse::<usize>() {
            Ok(i) => JointKey::Index(i),
            Err(_) => JointKey::Name(key.to_string()),
        };
        Some(FieldGetter::Joint { array, key })
    }

    /// The first supported type for which every path resolves.
    pub fn infer_type<'a>(paths: impl Iterator<Item = &'a str> + Clone) -> Option<MsgType> {
        MsgType::ALL
            .into_iter()
            .find(|&ty| paths.clone().all(|p| FieldGetter::resolve(ty, p).is_some()))
    }

    /// The value in `msg`, or `None` if the message lacks it (wrong type, short array,
    /// unknown joint name).
    pub fn get(&self, msg: &Ros2Msg) -> Option<f64> {
        match self {
            FieldGetter::Slot { ty, slot } => {
                if *ty != msg.msg_type() {
                    return None;
                }
                let mut slots = [0.0; MAX_SLOTS];
                flatten(msg, &mut slots);
                slots.get(*slot).copied()
            }
            FieldGetter::Joint { array, key } => {
                let Ros2Msg::JointState(js) = msg else {
                    return None;
                };
                let values = match array {
                    JointArray::Position => &js.position,
                    JointArray::Velocity => &js.velocity,
                    JointArray::Effort => &js.effort,
                };
                let i = match key {
                    JointKey::Index(i) => *i,
                    JointKey::Name(n) => js.name.iter().position(|m| m == n)?,
                };
                values.get(i).copied()
            }
        }
    }
}

/// Writes a message's fixed layout into `out`, in the order of its layout table.
fn flatten(msg: &Ros2Msg, out: &mut [f64; MAX_SLOTS]) {
    let mut w = SlotWriter { out, n: 0 };
    match msg {
        Ros2Msg::Imu(m) => {
            w.stamp(&m.header);
            w.quat(&m.orientation);
            w.array(&m.orientation_covariance);
            w.vec3(&m.angular_velocity);
            w.array(&m.angular_velocity_covariance);
            w.vec3(&m.linear_acceleration);
            w.array(&m.linear_acceleration_covariance);
        }
        Ros2Msg::Odometry(m) => {
            w.stamp(&m.header);
            w.vec3(&m.pose.pose.position);
            w.quat(&m.pose.pose.orientation);
            w.array(&m.pose.covariance);
            w.vec3(&m.twist.twist.linear);
            w.vec3(&m.twist.twist.angular);
            w.array(&m.twist.covariance);
        }
        Ros2Msg::Twist(m) => {
            w.vec3(&m.linear);
            w.vec3(&m.angular);
        }
        Ros2Msg::TwistStamped(m) => {
            w.stamp(&m.header);
            w.vec3(&m.twist.linear);
            w.vec3(&m.twist.angular);
        }
        Ros2Msg::JointState(m) => w.stamp(&m.header),
    }
}

struct SlotWriter<'a> {
    out: &'a mut [f64; MAX_SLOTS],
    n: usize,
}

impl SlotWriter<'_> {
    fn array(&mut self, xs: &[f64]) {
        let end = (self.n + xs.len()).min(MAX_SLOTS);
        let take = end - self.n;
        self.out[self.n..end].copy_from_slice(&xs[..take]);
        self.n = end;
    }
    fn stamp(&mut self, h: &Header) {
        self.array(&[f64::from(h.stamp.sec), f64::from(h.stamp.nanosec)]);
    }
    fn vec3(&mut self, v: &Vector3) {
        self.array(&[v.x, v.y, v.z]);
    }
    fn quat(&mut self, q: &Quaternion) {
        self.array(&[q.x, q.y, q.z, q.w]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2_msgs::{JointState, Odometry};

    #[test]
    fn layouts_fit_and_match_flatten_order() {
        for ty in MsgType::ALL {
            assert!(layout(ty).iter().map(|p| p.slots()).sum::<usize>() <= MAX_SLOTS);
        }
        let mut o = Odometry::default();
        o.twist.twist.angular.z = 3.0;
        o.twist.covariance[35] = 7.0;
        o.pose.pose.orientation.w = 0.5;
        let m = Ros2Msg::Odometry(o);
        let get = |p| FieldGetter::resolve(MsgType::Odometry, p).unwrap().get(&m);
        assert_eq!(get("twist.twist.angular.z"), Some(3.0));
        assert_eq!(get("twist.covariance[35]"), Some(7.0));
        assert_eq!(get("pose.pose.orientation.w"), Some(0.5));
        assert!(FieldGetter::resolve(MsgType::Odometry, "twist.covariance[36]").is_none());
        assert!(FieldGetter::resolve(MsgType::Odometry, "linear_acceleration.z").is_none());
    }

    #[test]
    fn joint_by_index_and_name() {
        let js = JointState {
            name: vec!["a".into(), "b".into()],
            position: vec![1.0, 2.0],
            effort: vec![5.0],
            ..Default::default()
        };
        let m = Ros2Msg::JointState(js);
        let get = |p| {
            FieldGetter::resolve(MsgType::JointState, p)
                .unwrap()
                .get(&m)
        };
        assert_eq!(get("position[1]"), Some(2.0));
        assert_eq!(get("position[b]"), Some(2.0));
        assert_eq!(get("effort[b]"), None);
        assert_eq!(get("velocity[0]"), None);
    }

    #[test]
    fn inference_picks_the_type_the_fields_name() {
        let t = |ps: &[&str]| FieldGetter::infer_type(ps.iter().copied());
        assert_eq!(
            t(&["linear_acceleration.z", "angular_velocity.x"]),
            Some(MsgType::Imu)
        );
        assert_eq!(t(&["twist.twist.linear.x"]), Some(MsgType::Odometry));
        assert_eq!(
            t(&["position[3]", "effort[knee]"]),
            Some(MsgType::JointState)
        );
        assert_eq!(t(&["linear.x"]), Some(MsgType::Twist));
        assert_eq!(t(&["twist.linear.x"]), Some(MsgType::TwistStamped));
        assert_eq!(t(&["linear.x", "twist.linear.x"]), None);
    }
}
