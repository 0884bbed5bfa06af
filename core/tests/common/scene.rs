//! Synthetic LiDAR scenes and camera predictions for the mapping tests and `benches/voxel.rs`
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

/// A `width x height` pinhole camera with focal length `f` px, the principal point in the
/// middle, mounted at the `base_link` origin.
pub fn pinhole(width: u32, height: u32, f: f64) -> CameraSpec {
    CameraSpec {
        image_topic: "/cam".into(),
        info_topic: "/cam_info".into(),
        frame: "cam".into(),
        width,
        height,
        fx: f,
        fy: f,
        cx: f64::from(width) / 2.0,
        cy: f64::from(height) / 2.0,
        translation: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
    }
}

/// A 100 x 100 px camera 50 m above the `odom` origin looking straight down (optical z =
/// -odom z), with its pose `odom <- optical`: it sees +-50 m around the origin.
pub fn camera_overhead() -> (CameraSpec, Isometry3<f64>) {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    (
        pinhole(100, 100, 50.0),
        Isometry3::from_parts(Translation3::new(0.0, 0.0, 50.0), rot),
    )
}

/// A row-major image of `f(u, v) = 0.1 + 0.02 u + 0.05 v` sampled at pixel centres
/// (`linear_value`).
pub fn linear_image(width: usize, height: usize) -> Vec<f32> {
    (0..width * height)
        .map(|k| linear_value((k % width) as f64 + 0.5, (k / width) as f64 + 0.5) as f32)
        .collect()
}

pub fn linear_value(u: f64, v: f64) -> f64 {
    0.1 + 0.02 * u + 0.05 * v
}
