//! Synthetic LiDAR scenes and camera predictions for the mapping tests and `benches/plan.rs`
//! (included there with `#[path]`): an Ouster-like spinning scan of flat ground inside a
//! cylindrical wall, and a camera high above `odom` looking straight down, so that every
//! point of a test scene projects into its (constant or linear) prediction image.
#![allow(dead_code)]

use cotrate_core::camera::CameraSpec;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// An OS0-128-like scan (paper, "Datasets": Ouster OS0-128 at 10 Hz) in the sensor frame:
/// `rows` beams over +-45 deg elevation, `cols` azimuth steps; beams hit the ground
/// `height` m below or, over the half of the azimuth facing +y, a wall `wall_m` away,
/// whichever is nearer; beams that hit nothing within 50 m give no return (NaN, as the
/// driver publishes them).
pub fn ouster_scan(rows: usize, cols: usize, height: f64, wall_m: f64) -> Vec<[f32; 3]> {
    let mut cloud = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        let el = (-45.0 + 90.0 * r as f64 / (rows - 1) as f64).to_radians();
        for c in 0..cols {
            let az = std::f64::consts::TAU * c as f64 / cols as f64;
            let ground = if el < 0.0 {
                height / (-el).sin()
            } else {
                f64::INFINITY
            };
            let wall = if az < std::f64::consts::PI {
                wall_m / el.cos()
            } else {
                f64::INFINITY
            };
            let range = ground.min(wall);
            cloud.push(if range < 50.0 {
                let (h, z) = (range * el.cos(), range * el.sin());
                [(h * az.cos()) as f32, (h * az.sin()) as f32, z as f32]
            } else {
                [f32::NAN; 3]
            });
        }
    }
    cloud
}

/// A 100 x 100 px camera 50 m above the `odom` origin looking straight down (optical z =
/// -odom z), with its pose `odom <- optical`: it sees +-50 m around the origin.
pub fn camera_overhead() -> (CameraSpec, Isometry3<f64>) {
    let cam = CameraSpec {
        image_topic: "/cam".into(),
        info_topic: "/cam_info".into(),
        frame: "cam".into(),
        width: 100,
        height: 100,
        fx: 50.0,
        fy: 50.0,
        cx: 50.0,
        cy: 50.0,
        translation: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
    };
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    (
        cam,
        Isometry3::from_parts(Translation3::new(0.0, 0.0, 50.0), rot),
    )
}
