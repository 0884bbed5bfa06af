//! Forward pinhole camera: renders the heightfield with the terrain textures, Lambert shading
//! under the run's lighting and distance haze into an `rgb8` image, and the matching
//! ground-truth label image (`mono8`, terrain id per pixel, [`OBSTACLE_ID`] for rocks, walls
//! and curb faces, [`SKY_ID`] where no ground is seen).
//!
//! Rays of one image column are cast bottom-up and each starts at the previous hit's
//! horizontal distance (a heightfield has no overhangs, so a higher ray cannot hit nearer),
//! which with the world's max-height tiles keeps a 320 x 240 frame at a few milliseconds.
//! Frames: `camera` is the ROS optical frame (z forward, x right, y down).

use super::noise;
use super::robot::rotation;
use super::terrain::{OBSTACLE_ID, SKY_ID, TERRAINS};
use super::world::World;

/// Intrinsics and mounting of the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Camera position in `base_link` (m).
    pub mount: [f64; 3],
    /// Downward tilt (rad).
    pub tilt: f64,
    pub max_range: f64,
}

impl CameraModel {
    /// A camera with horizontal field of view `hfov_deg`.
    pub fn new(width: u32, height: u32, hfov_deg: f64, mount: [f64; 3], tilt_deg: f64) -> Self {
        let fx = 0.5 * width as f64 / (0.5 * hfov_deg.to_radians()).tan();
        CameraModel {
            width,
            height,
            fx,
            fy: fx,
            cx: 0.5 * width as f64,
            cy: 0.5 * height as f64,
            mount,
            tilt: tilt_deg.to_radians(),
            max_range: 60.0,
        }
    }

    /// Rotation `base_link` <- optical frame (columns: optical x, y, z in base coordinates).
    pub fn base_from_optical(&self) -> [[f64; 3]; 3] {
        let (s, c) = self.tilt.sin_cos();
        // x_opt = (0,-1,0), y_opt = (-s,0,-c), z_opt = (c,0,-s)
        [[0.0, -s, c], [-1.0, 0.0, 0.0], [0.0, -c, -s]]
    }

    /// Quaternion (x, y, z, w) of [`Self::base_from_optical`].
    pub fn base_from_optical_quat(&self) -> [f64; 4] {
        mat_to_quat(&self.base_from_optical())
    }

    /// Row-major K.
    pub fn k(&self) -> [f64; 9] {
        [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]
    }
}

/// Rotation matrix to quaternion (x, y, z, w).
pub fn mat_to_quat(m: &[[f64; 3]; 3]) -> [f64; 4] {
    let tr = m[0][0] + m[1][1] + m[2][2];
    if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
            0.25 * s,
        ]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[2][1] - m[1][2]) / s,
        ]
    } else if m[1][1] > m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
            (m[0][2] - m[2][0]) / s,
        ]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
            (m[1][0] - m[0][1]) / s,
        ]
    }
}

fn matmul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}

/// Camera pose in the world for a base pose: (position, world <- optical rotation).
pub fn camera_pose(
    cam: &CameraModel,
    base_pos: [f64; 3],
    roll: f64,
    pitch: f64,
    yaw: f64,
) -> ([f64; 3], [[f64; 3]; 3]) {
    let rb = rotation(roll, pitch, yaw);
    let m = cam.mount;
    let p = [
        base_pos[0] + rb[0][0] * m[0] + rb[0][1] * m[1] + rb[0][2] * m[2],
        base_pos[1] + rb[1][0] * m[0] + rb[1][1] * m[1] + rb[1][2] * m[2],
        base_pos[2] + rb[2][0] * m[0] + rb[2][1] * m[1] + rb[2][2] * m[2],
    ];
    (p, matmul(&rb, &cam.base_from_optical()))
}

/// sRGB encoding table for linear values in [0, 1].
pub struct Gamma([u8; 1024]);

impl Gamma {
    pub fn new() -> Self {
        let mut t = [0u8; 1024];
        for (i, v) in t.iter_mut().enumerate() {
            *v = ((i as f64 / 1023.0).powf(1.0 / 2.2) * 255.0 + 0.5) as u8;
        }
        Gamma(t)
    }
    #[inline]
    pub fn enc(&self, x: f64) -> u8 {
        self.0[(x.clamp(0.0, 1.0) * 1023.0) as usize]
    }
}

impl Default for Gamma {
    fn default() -> Self {
        Self::new()
    }
}

/// Albedo of the surface at a hit point.
pub fn surface_albedo(world: &World, id: u8, x: f64, y: f64, footprint: f64) -> [f64; 3] {
    if id == OBSTACLE_ID {
        let n = noise::fbm(world.tex_seed ^ 0xB0B, x, y, 0.3, 3);
        let g = 0.40 * (1.0 + 0.3 * n);
        [g * 1.05, g, g * 0.92]
    } else {
        TERRAINS[id.min(10) as usize].albedo(world.tex_seed, x, y, footprint)
    }
}

/// Render one frame into `rgb` (w*h*3) and `label` (w*h); both are resized as needed.
/// The two halves of the columns are rendered on two scoped threads (pure function of the
/// inputs, so the result does not depend on scheduling).
pub fn render(
    world: &World,
    cam: &CameraModel,
    pos: [f64; 3],
    r_wo: &[[f64; 3]; 3],
    gamma: &Gamma,
    rgb: &mut Vec<u8>,
    label: &mut Vec<u8>,
) {
    let (w, h) = (cam.width as usize, cam.height as usize);
    rgb.resize(w * h * 3, 0);
    label.resize(w * h, 0);
    let half = w / 2;
    let (left, right) = std::thread::scope(|s| {
        let a = s.spawn(|| render_columns(world, cam, pos, r_wo, gamma, 0, half));
        let b = render_columns(world, cam, pos, r_wo, gamma, half, w);
        (a.join(), b)
    });
    // A panic in the helper thread cannot happen for finite inputs; fall back to rendering
    // the left half here rather than propagating it.
    let left = left.unwrap_or_else(|_| render_columns(world, cam, pos, r_wo, gamma, 0, half));
    for (u0, cols) in [(0, &left), (half, &right)] {
        for (j, (crgb, clab)) in cols.iter().enumerate() {
            let u = u0 + j;
            for v in 0..h {
                let i = v * w + u;
                rgb[3 * i..3 * i + 3].copy_from_slice(&crgb[3 * v..3 * v + 3]);
                label[i] = clab[v];
            }
        }
    }
}

/// Render columns `u0..u1`, each as (rgb of h pixels, label of h pixels), top row first.
fn render_columns(
    world: &World,
    cam: &CameraModel,
    pos: [f64; 3],
    r_wo: &[[f64; 3]; 3],
    gamma: &Gamma,
    u0: usize,
    u1: usize,
) -> Vec<(Vec<u8>, Vec<u8>)> {
    let h = cam.height as usize;
    let l = world.lighting;
    let mut out = Vec::with_capacity(u1 - u0);
    for u in u0..u1 {
        let mut crgb = vec![0u8; 3 * h];
        let mut clab = vec![0u8; h];
        let mut prev_dh: Option<f64> = None;
        let mut sky_above = false;
        for v in (0..h).rev() {
            let ro = [
                (u as f64 + 0.5 - cam.cx) / cam.fx,
                (v as f64 + 0.5 - cam.cy) / cam.fy,
                1.0,
            ];
            let mut d = [
                r_wo[0][0] * ro[0] + r_wo[0][1] * ro[1] + r_wo[0][2] * ro[2],
                r_wo[1][0] * ro[0] + r_wo[1][1] * ro[1] + r_wo[1][2] * ro[2],
                r_wo[2][0] * ro[0] + r_wo[2][1] * ro[1] + r_wo[2][2] * ro[2],
            ];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            for c in d.iter_mut() {
                *c /= n;
            }
            let hit = if sky_above {
                None
            } else {
                let dh = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
                let t0 = prev_dh.map_or(0.05, |p| 0.97 * p / dh);
                world.raycast(pos, d, t0, cam.max_range)
            };
            let color = match hit {
                Some((t, p)) => {
                    prev_dh = Some(((p[0] - pos[0]).powi(2) + (p[1] - pos[1]).powi(2)).sqrt());
                    let id = world.terrain_at(p[0], p[1]);
                    clab[v] = id;
                    let a = surface_albedo(world, id, p[0], p[1], t / cam.fx);
                    let nn = world.normal(p[0], p[1]);
                    let lam = (nn[0] * l.sun_dir[0] + nn[1] * l.sun_dir[1] + nn[2] * l.sun_dir[2])
                        .max(0.0);
                    let light = l.ambient + l.sun * lam;
                    let fog = 1.0 - (-t / 90.0).exp();
                    let mut c = [0.0; 3];
                    for k in 0..3 {
                        c[k] = a[k] * light * l.tint[k] * (1.0 - fog) + l.sky[k] * fog;
                    }
                    c
                }
                None => {
                    sky_above = true;
                    clab[v] = SKY_ID;
                    let e = d[2].max(0.0);
                    [
                        l.sky[0] * (1.0 - 0.4 * e),
                        l.sky[1] * (1.0 - 0.25 * e),
                        l.sky[2],
                    ]
                }
            };
            for k in 0..3 {
                crgb[3 * v + k] = gamma.enc(color[k]);
            }
        }
        out.push((crgb, clab));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optical_frame_looks_forward_and_down() {
        let cam = CameraModel::new(64, 48, 90.0, [0.3, 0.0, 0.2], 20.0);
        let m = cam.base_from_optical();
        // optical z column points forward and slightly down
        assert!(m[0][2] > 0.9 && m[2][2] < 0.0);
        let q = cam.base_from_optical_quat();
        let n: f64 = q.iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-9);
    }
}
