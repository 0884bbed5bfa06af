//! Sensor geometry of a robot profile (paper, "Footprints and terrain masks" and "Mapping":
//! footprints are projected into keyframes with a pinhole model and the camera extrinsics;
//! LiDAR points are transformed into the camera frame): the camera's pinhole intrinsics and
//! its pose on `base_link`, and the LiDAR's pose.
//!
//! Extrinsics are ROS conventions: `translation` = position of the sensor frame in
//! `base_link` (m), `rotation` = quaternion `[x, y, z, w]` of `base_link <- sensor`, exactly
//! what the robot publishes on `/tf_static`; the camera frame is the optical frame (x right,
//! y down, z forward). Intrinsics are given at `width x height`; [`CameraSpec::scaled_to`]
//! gives them at another resolution (a log's `CameraInfo` size).
//!
//! ```
//! use cotrate_core::camera::CameraSpec;
//! // A camera 1 m above base_link looking straight down (optical z = -base z).
//! let cam = CameraSpec {
//!     image_topic: "/cam".into(), info_topic: "/cam_info".into(), frame: "cam".into(),
//!     width: 100, height: 100, fx: 50.0, fy: 50.0, cx: 50.0, cy: 50.0,
//!     translation: [0.0, 0.0, 1.0], rotation: [1.0, 0.0, 0.0, 0.0],
//! };
//! assert_eq!(cam.project_base([0.0, 0.0, 0.0]), Some([50.0, 50.0]));
//! assert_eq!(cam.project_base([0.0, 0.0, 2.0]), None); // behind the camera
//! ```

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// A forward camera: topics, pinhole intrinsics, pose on `base_link`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// `sensor_msgs/Image` topic.
    pub image_topic: String,
    /// `sensor_msgs/CameraInfo` topic.
    pub info_topic: String,
    /// Optical frame id (child of `base_link` in `/tf_static`).
    pub frame: String,
    /// Image size the intrinsics are given at (px).
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Optical frame position in `base_link` (m).
    pub translation: [f64; 3],
    /// `base_link <- optical` rotation, quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

/// A LiDAR: topic and pose on `base_link`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarSpec {
    /// `sensor_msgs/PointCloud2` topic.
    pub topic: String,
    pub frame: String,
    pub translation: [f64; 3],
    /// `base_link <- lidar` rotation, quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

/// Where the robot's pose comes from: a `nav_msgs/msg/Odometry` topic whose `pose.pose` is
/// `odom <- base_link` (REP-105). Vision (keyframe and footprint poses) and mapping (cloud
/// poses) need it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// `nav_msgs/msg/Odometry` topic.
    pub topic: String,
    /// Poses kept for interpolation (default 512: 10 s at 50 Hz).
    #[serde(default = "PoseSpec::default_capacity")]
    pub capacity: usize,
    /// How long after the newest pose it still answers for a stamp, s (default 0.1).
    #[serde(default = "PoseSpec::default_max_hold_s")]
    pub max_hold_s: f64,
}

impl PoseSpec {
    fn default_capacity() -> usize {
        512
    }

    fn default_max_hold_s() -> f64 {
        0.1
    }

    /// The pose buffer this spec describes.
    pub fn buffer(&self) -> crate::pose::PoseBuffer {
        crate::pose::PoseBuffer::new(self.capacity, self.max_hold_s)
    }

    pub fn validate(&self) -> Result<(), crate::CoreError> {
        if self.topic.is_empty() {
            return crate::CoreError::invalid("pose.topic", "must name an Odometry topic");
        }
        if !(2..=1 << 20).contains(&self.capacity) {
            return crate::CoreError::invalid("pose.capacity", "must lie in 2..=2^20");
        }
        if !(self.max_hold_s.is_finite() && self.max_hold_s >= 0.0) {
            return crate::CoreError::invalid("pose.max_hold_s", "must be finite and >= 0");
        }
        Ok(())
    }
}

/// `base_link <- sensor` as an isometry (the quaternion is normalised).
fn pose(translation: [f64; 3], rotation: [f64; 4]) -> Isometry3<f64> {
    let [x, y, z, w] = rotation;
    Isometry3::from_parts(
        Translation3::new(translation[0], translation[1], translation[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// Why an extrinsic rotation is not usable, if it is not (finite, norm within 1e-3 of 1).
pub(crate) fn check_rotation(rotation: &[f64; 4]) -> Option<&'static str> {
    let n = rotation.iter().map(|v| v * v).sum::<f64>().sqrt();
    (!(n.is_finite() && (n - 1.0).abs() < 1e-3)).then_some("must be a unit quaternion [x, y, z, w]")
}

impl CameraSpec {
    /// `base_link <- optical`.
    pub fn base_from_camera(&self) -> Isometry3<f64> {
        pose(self.translation, self.rotation)
    }

    /// The same camera at another image size (intrinsics scaled per axis).
    pub fn scaled_to(&self, width: u32, height: u32) -> CameraSpec {
        let (sx, sy) = (
            f64::from(width) / f64::from(self.width),
            f64::from(height) / f64::from(self.height),
        );
        CameraSpec {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: self.cx * sx,
            cy: self.cy * sy,
            ..self.clone()
        }
    }

    /// Pixel `[u, v]` of a point given in `base_link`, if it lies in front of the camera and
    /// inside the image.
    pub fn project_base(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        let c = self
            .base_from_camera()
            .inverse_transform_point(&Point3::new(p[0], p[1], p[2]));
        self.project_optical(&c)
    }

    /// Pixel `[u, v]` (at `width x height`; pixel `i` spans `[i, i + 1)`) of a point given in
    /// the optical frame, if it lies in front of the camera and inside the image. The one
    /// pinhole model of the project: mapping ("Traversability-Aware Navigation") projects
    /// LiDAR points already moved into the camera frame with it.
    pub fn project_optical(&self, c: &Point3<f64>) -> Option<[f64; 2]> {
        if c.z.is_nan() || c.z <= 1e-6 {
            return None;
        }
        let (u, v) = (self.fx * c.x / c.z + self.cx, self.fy * c.y / c.z + self.cy);
        let inside =
            (0.0..f64::from(self.width)).contains(&u) && (0.0..f64::from(self.height)).contains(&v);
        inside.then_some([u, v])
    }

    /// Why the spec is not usable, if it is not: `(field, reason)`.
    pub(crate) fn problem(&self) -> Option<(&'static str, &'static str)> {
        if self.width == 0 || self.height == 0 {
            return Some(("camera.width", "width and height must be > 0"));
        }
        if !(self.fx.is_finite() && self.fx > 0.0 && self.fy.is_finite() && self.fy > 0.0) {
            return Some(("camera.fx", "fx and fy must be finite and > 0"));
        }
        if !((0.0..=f64::from(self.width)).contains(&self.cx)
            && (0.0..=f64::from(self.height)).contains(&self.cy))
        {
            return Some(("camera.cx", "the principal point must lie in the image"));
        }
        if !self.translation.iter().all(|v| v.is_finite()) {
            return Some(("camera.translation", "must be finite"));
        }
        check_rotation(&self.rotation).map(|r| ("camera.rotation", r))
    }
}

impl LidarSpec {
    /// `base_link <- lidar`.
    pub fn base_from_lidar(&self) -> Isometry3<f64> {
        pose(self.translation, self.rotation)
    }

    pub(crate) fn problem(&self) -> Option<(&'static str, &'static str)> {
        if !self.translation.iter().all(|v| v.is_finite()) {
            return Some(("lidar.translation", "must be finite"));
        }
        check_rotation(&self.rotation).map(|r| ("lidar.rotation", r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn down_camera() -> CameraSpec {
        CameraSpec {
            image_topic: "/cam".into(),
            info_topic: "/cam_info".into(),
            frame: "cam".into(),
            width: 200,
            height: 100,
            fx: 100.0,
            fy: 80.0,
            cx: 100.0,
            cy: 50.0,
            translation: [0.5, 0.0, 1.0],
            // 180 deg about x: optical z = -base z, optical y = -base y, optical x = base x.
            rotation: [1.0, 0.0, 0.0, 0.0],
        }
    }

    #[test]
    fn projection_follows_the_pinhole_model() {
        let cam = down_camera();
        // 1 m below the camera, 0.2 m ahead (base x = optical x), 0.1 m left (base y =
        // -optical y).
        let [u, v] = cam.project_base([0.7, 0.1, 0.0]).unwrap();
        assert!((u - (100.0 + 100.0 * 0.2)).abs() < 1e-9, "{u}");
        assert!((v - (50.0 - 80.0 * 0.1)).abs() < 1e-9, "{v}");
        assert_eq!(cam.project_base([0.5, 0.0, 1.5]), None, "behind");
        assert_eq!(cam.project_base([5.0, 0.0, 0.0]), None, "outside the image");
        // Scaling keeps the projection in normalised image coordinates.
        let half = cam.scaled_to(100, 50);
        let [uh, vh] = half.project_base([0.7, 0.1, 0.0]).unwrap();
        assert!((uh - u / 2.0).abs() < 1e-9 && (vh - v / 2.0).abs() < 1e-9);
    }

    #[test]
    fn bad_specs_name_their_field() {
        let mut cam = down_camera();
        assert_eq!(cam.problem(), None);
        cam.rotation = [0.0, 0.0, 0.0, 2.0];
        assert_eq!(cam.problem().unwrap().0, "camera.rotation");
        cam = down_camera();
        cam.fx = f64::NAN;
        assert_eq!(cam.problem().unwrap().0, "camera.fx");
        cam = down_camera();
        cam.cx = 500.0;
        assert_eq!(cam.problem().unwrap().0, "camera.cx");
    }
}
