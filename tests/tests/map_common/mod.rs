//! Helpers of the map / planning tests (`map_*.rs`): a small [`MapGroup`] with a forward
//! camera, PointCloud2 messages built from point lists, and a flat floor with a box.
#![allow(dead_code)]

/// The core tests' counting allocator (`map_alloc.rs`).
#[path = "../../../core/tests/common/alloc.rs"]
pub mod alloc;

/// The adapters' runner of the independent Python decoders (`map_run.rs`).
#[path = "../../../adapters/tests/common/python.rs"]
pub mod python;

use cotrate_adapters::ros2_msgs::{PointCloud2, PointField};
use cotrate_core::camera::CameraSpec;
use cotrate_core::map::MapConfig;
use cotrate_core::plan::PlanConfig;
use cotrate_runtime::map_group::MapGroup;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// A 12 m map, LiDAR 0.5 m above `base_link`, a 32 x 24 forward camera tilted down.
pub fn group() -> MapGroup {
    let cfg = MapConfig {
        extent_xy_m: 12.0,
        max_points_per_cloud: 16384,
        ..MapConfig::default()
    };
    MapGroup::new(
        &cfg,
        &PlanConfig::default(),
        Isometry3::translation(0.0, 0.0, 0.5),
        Some(&camera()),
    )
    .unwrap()
}

/// A forward camera 0.5 m up, optical z along base x, tilted 30 deg down.
pub fn camera() -> CameraSpec {
    let tilt = UnitQuaternion::from_euler_angles(0.0, 30f64.to_radians(), 0.0);
    let optical = UnitQuaternion::from_basis_unchecked(&[
        nalgebra::Vector3::new(0.0, -1.0, 0.0),
        nalgebra::Vector3::new(0.0, 0.0, -1.0),
        nalgebra::Vector3::new(1.0, 0.0, 0.0),
    ]);
    let q = tilt * optical;
    CameraSpec {
        image_topic: "/cam".into(),
        info_topic: "/cam_info".into(),
        frame: "cam".into(),
        width: 32,
        height: 24,
        fx: 16.0,
        fy: 16.0,
        cx: 16.0,
        cy: 12.0,
        translation: [0.0, 0.0, 0.5],
        rotation: [q.i, q.j, q.k, q.w],
    }
}

/// `x, y, z` float32 clouds (point_step 12) of `points`.
pub fn cloud(points: &[[f32; 3]]) -> PointCloud2 {
    let mut data = Vec::with_capacity(points.len() * 12);
    for p in points {
        p.iter()
            .for_each(|v| data.extend_from_slice(&v.to_le_bytes()));
    }
    let n = points.len() as u32;
    PointCloud2 {
        height: 1,
        width: n,
        point_step: 12,
        row_step: 12 * n,
        data,
        fields: ["x", "y", "z"]
            .iter()
            .zip(0..)
            .map(|(name, i)| PointField::new(name, 4 * i, PointField::FLOAT32))
            .collect(),
        ..PointCloud2::default()
    }
}

/// A floor 0.5 m below the LiDAR (`base_link` at z = 0) on a 0.1 m lattice over +-5 m, and a
/// 0.6 m box at x in [2, 2.6], y in [-0.3, 0.3] (top face and sides), in the LiDAR frame.
pub fn floor_and_box() -> Vec<[f32; 3]> {
    let mut pts = Vec::new();
    for i in -50..50 {
        for j in -50..50 {
            let (x, y) = (i as f32 * 0.1 + 0.05, j as f32 * 0.1 + 0.05);
            let in_box = (2.0..2.6).contains(&x) && (-0.3..0.3).contains(&y);
            pts.push([x, y, if in_box { 0.1 } else { -0.5 }]);
        }
    }
    pts
}

/// The robot at `(x, y)` with yaw 0.
pub fn at(x: f64, y: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, 0.0), UnitQuaternion::identity())
}
