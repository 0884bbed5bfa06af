//! Forward pinhole camera: renders the heightfield with the terrain textures, Lambert shading
//! under the run's lighting and distance haze, through the camera's exposure and white
//! balance ([`Exposure`]), into an `rgb8` image, and the matching
//! ground-truth label image (`mono8`, terrain id per pixel, [`OBSTACLE_ID`] for rocks, walls
//! and curb faces, [`SKY_ID`] where no ground is seen).
//!
//! Rays of one image column are cast bottom-up and each starts at the previous hit's
//! horizontal distance (a heightfield has no overhangs, so a higher ray cannot hit nearer),
//! which with the world's max-height tiles keeps a 320 x 240 frame at a few milliseconds.
//! Frames: `camera` is the ROS optical frame (z forward, x right, y down). The camera itself
//! is `cotrate_core::camera::CameraSpec` (the one pinhole model the profiles use); this file
//! only casts its rays.

use cotrate_core::camera::CameraSpec;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::noise;
use super::terrain::{OBSTACLE_ID, SKY_ID, TERRAINS};
use super::world::{Lighting, World};
use super::{Robot, SimError};

/// How the camera sets its exposure and white balance.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Exposure {
    /// Auto-exposure and auto white balance metered on the scene's illumination: per channel
    /// gain `1 / ((ambient + sun * sin(elevation)) * tint)`, so flat ground of a given albedo
    /// gives the same pixel under every run's sun, sky and tint (what a robot camera's AE and
    /// AWB do); hills' shading and haze remain.
    #[default]
    Metered,
    /// One exposure for every run: the frame's level and colour follow the run's lighting
    /// (a brighter sun, an overcast sky or a warm tint move every terrain's colour).
    Fixed,
}

impl std::str::FromStr for Exposure {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        match s {
            "metered" => Ok(Exposure::Metered),
            "fixed" => Ok(Exposure::Fixed),
            _ => Err(SimError::UnknownName {
                what: "exposure (metered | fixed)",
                name: s.to_string(),
            }),
        }
    }
}

impl Exposure {
    /// Per-channel gain applied to the radiance before the camera's gamma.
    pub fn gain(self, l: &Lighting) -> [f64; 3] {
        match self {
            Exposure::Fixed => [1.0; 3],
            Exposure::Metered => {
                let e = (l.ambient + l.sun * l.sun_dir[2].max(0.0)).max(1e-3);
                [
                    1.0 / (e * l.tint[0]),
                    1.0 / (e * l.tint[1]),
                    1.0 / (e * l.tint[2]),
                ]
            }
        }
    }
}

/// Horizontal field of view of every simulated camera (deg; Alvium-like optics).
pub const HFOV_DEG: f64 = 90.0;
/// Farthest ground the renderer looks for (m).
pub const MAX_RANGE: f64 = 60.0;
/// Image topic, camera-info topic and optical frame of the simulated camera.
pub const IMAGE_TOPIC: &str = "/camera/image_raw";
pub const INFO_TOPIC: &str = "/camera/camera_info";
pub const FRAME: &str = "camera";

/// Where each robot carries its camera: position in `base_link` (m), downward tilt (deg).
fn mount(robot: Robot) -> ([f64; 3], f64) {
    match robot {
        Robot::Spot => ([0.42, 0.0, 0.05], 22.0),
        Robot::Husky => ([0.35, 0.0, 0.40], 18.0),
    }
}

/// The camera of `robot` at `size` (px) in the one camera model of the project: square
/// pixels, [`HFOV_DEG`], principal point at the image centre, optical frame tilted down.
pub fn camera_spec(robot: Robot, size: (u32, u32)) -> CameraSpec {
    let (translation, tilt_deg) = mount(robot);
    let fx = 0.5 * f64::from(size.0) / (0.5 * HFOV_DEG.to_radians()).tan();
    let (s, c) = tilt_deg.to_radians().sin_cos();
    // Columns: the optical x (right), y (down), z (forward, tilted down) axes in base_link.
    let base_from_optical = Rotation3::from_matrix_unchecked(Matrix3::new(
        0.0, -s, c, //
        -1.0, 0.0, 0.0, //
        0.0, -c, -s,
    ));
    let q = UnitQuaternion::from_rotation_matrix(&base_from_optical);
    CameraSpec {
        image_topic: IMAGE_TOPIC.into(),
        info_topic: INFO_TOPIC.into(),
        frame: FRAME.into(),
        width: size.0,
        height: size.1,
        fx,
        fy: fx,
        cx: 0.5 * f64::from(size.0),
        cy: 0.5 * f64::from(size.1),
        translation,
        rotation: [q.i, q.j, q.k, q.w],
    }
}

/// `world <- optical` for a base pose (position, ZYX Euler angles).
pub fn world_from_camera(
    cam: &CameraSpec,
    base_pos: [f64; 3],
    roll: f64,
    pitch: f64,
    yaw: f64,
) -> Isometry3<f64> {
    let world_from_base = Isometry3::from_parts(
        Translation3::new(base_pos[0], base_pos[1], base_pos[2]),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    );
    world_from_base * cam.base_from_camera()
}

/// The (unnormalised) optical-frame ray through the centre of pixel `(u, v)`: the inverse of
/// the pinhole projection `CameraSpec::project_base` uses.
pub fn pixel_ray(cam: &CameraSpec, u: usize, v: usize) -> Vector3<f64> {
    Vector3::new(
        (u as f64 + 0.5 - cam.cx) / cam.fx,
        (v as f64 + 0.5 - cam.cy) / cam.fy,
        1.0,
    )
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

/// The camera's response: exposure and white balance, then gamma.
#[derive(Clone, Copy)]
pub struct Response<'a> {
    pub exposure: Exposure,
    pub gamma: &'a Gamma,
}

/// Render one frame into `rgb` (w*h*3) and `label` (w*h); both are resized as needed.
/// The two halves of the columns are rendered on two scoped threads (pure function of the
/// inputs, so the result does not depend on scheduling).
pub fn render(
    world: &World,
    cam: &CameraSpec,
    world_from_camera: &Isometry3<f64>,
    response: Response<'_>,
    rgb: &mut Vec<u8>,
    label: &mut Vec<u8>,
) {
    let pos: [f64; 3] = world_from_camera.translation.vector.into();
    let r_wo = world_from_camera.rotation.to_rotation_matrix().into_inner();
    let (w, h) = (cam.width as usize, cam.height as usize);
    rgb.resize(w * h * 3, 0);
    label.resize(w * h, 0);
    let half = w / 2;
    let (left, right) = std::thread::scope(|s| {
        let a = s.spawn(|| render_columns(world, cam, pos, &r_wo, response, 0, half));
        let b = render_columns(world, cam, pos, &r_wo, response, half, w);
        (a.join(), b)
    });
    // A panic in the helper thread cannot happen for finite inputs; fall back to rendering
    // the left half here rather than propagating it.
    let left = left.unwrap_or_else(|_| render_columns(world, cam, pos, &r_wo, response, 0, half));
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
    cam: &CameraSpec,
    pos: [f64; 3],
    r_wo: &Matrix3<f64>,
    response: Response<'_>,
    u0: usize,
    u1: usize,
) -> Vec<(Vec<u8>, Vec<u8>)> {
    let h = cam.height as usize;
    let l = world.lighting;
    let gain = response.exposure.gain(&l);
    let mut out = Vec::with_capacity(u1 - u0);
    for u in u0..u1 {
        let mut crgb = vec![0u8; 3 * h];
        let mut clab = vec![0u8; h];
        let mut prev_dh: Option<f64> = None;
        let mut sky_above = false;
        for v in (0..h).rev() {
            let d: [f64; 3] = (r_wo * pixel_ray(cam, u, v)).normalize().into();
            let hit = if sky_above {
                None
            } else {
                let dh = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
                let t0 = prev_dh.map_or(0.05, |p| 0.97 * p / dh);
                world.raycast(pos, d, t0, MAX_RANGE)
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
                crgb[3 * v + k] = response.gamma.enc(color[k] * gain[k]);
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
        for robot in [Robot::Spot, Robot::Husky] {
            let cam = camera_spec(robot, (64, 48));
            let r = cam.base_from_camera().rotation;
            // optical z points forward and down, optical x to the robot's right
            let z = r * Vector3::z();
            assert!(z.x > 0.9 && z.z < 0.0, "{z:?}");
            assert!((r * Vector3::x()).y < -0.99);
            // a ray along the optical axis comes back to the principal point
            let p = cam.base_from_camera() * nalgebra::Point3::new(0.0, 0.0, 3.0);
            let [u, v] = cam.project_base([p.x, p.y, p.z]).unwrap();
            assert!((u - 32.0).abs() < 1e-9 && (v - 24.0).abs() < 1e-9);
        }
    }
}
