//! Shared test geometry and data for the vision stages (paper, "Visual Traversability
//! Estimation Model"): a forward camera over flat ground, a down-looking one, and synthetic
//! patch features of two terrains.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

use crate::camera::CameraSpec;
use crate::vae::tests::lcg;

fn spec(translation: [f64; 3], rotation: [f64; 4]) -> CameraSpec {
    CameraSpec {
        image_topic: "/cam".into(),
        info_topic: "/cam_info".into(),
        frame: "cam".into(),
        width: 64,
        height: 64,
        fx: 32.0,
        fy: 32.0,
        cx: 32.0,
        cy: 32.0,
        translation,
        rotation,
    }
}

/// 1 m above base_link, looking along base x (optical z = base x, x = -base y, y = -base z),
/// 64 x 64 px, 90 deg field of view.
pub fn ground_camera() -> CameraSpec {
    let r = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let c = q.coords;
    spec([0.0, 0.0, 1.0], [c.x, c.y, c.z, c.w])
}

/// 1 m above base_link looking straight down (optical x = base x, y = -base y): on an
/// 8 x 8 grid a patch is 0.25 m of ground, col = floor(4x + 4), row = floor(4 - 4y).
pub fn down_camera() -> CameraSpec {
    spec([0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0])
}

/// Patch features `[h*w][dim]` of two terrains (left half 0, right half 1: orthogonal base
/// vectors plus uniform noise of amplitude `noise`) and the terrain id per patch.
pub fn two_cluster_features(
    [h, w]: [usize; 2],
    dim: usize,
    noise: f32,
    seed: u64,
) -> (Vec<f32>, Vec<u32>) {
    let jitter = lcg(h * w * dim, seed);
    let gt: Vec<u32> = (0..h * w).map(|p| u32::from(p % w >= w / 2)).collect();
    let features = (0..h * w * dim)
        .map(|i| {
            let (p, k) = (i / dim, i % dim);
            let on = (k < dim / 2) == (gt[p] == 0);
            f32::from(u8::from(on)) + noise * jitter[i]
        })
        .collect();
    (features, gt)
}
