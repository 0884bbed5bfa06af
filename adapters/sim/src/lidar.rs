//! Spinning LiDAR: `rings x columns` rays cast against the heightfield, obstacles and
//! vegetation canopy; hits become `x, y, z, intensity` float32 points in the `lidar` frame
//! (a `sensor_msgs/PointCloud2`, dense, misses dropped). Range noise 1 cm; the terrain's
//! micro-roughness shows in the points; intensity follows the terrain reflectivity and the
//! incidence angle. Beams of one column are cast bottom-up, each starting at the previous
//! beam's hit distance (as the camera does).

use rand_chacha::ChaCha8Rng;

use super::robot::{gauss, rotation};
use super::terrain::{OBSTACLE_ID, TERRAINS};
use super::world::World;
use super::LidarConfig;

/// Mounting and geometry of the LiDAR.
#[derive(Debug, Clone, PartialEq)]
pub struct LidarModel {
    pub cfg: LidarConfig,
    /// Position in `base_link` (m), axes parallel to `base_link`.
    pub mount: [f64; 3],
    dirs: Vec<[f64; 3]>,
}

impl LidarModel {
    pub fn new(cfg: LidarConfig, mount: [f64; 3]) -> Self {
        let mut dirs = Vec::with_capacity(cfg.rings * cfg.columns);
        let (lo, hi) = cfg.elevation_deg;
        // Column-major, rings bottom-up: each column is cast upward from the previous hit.
        for c in 0..cfg.columns {
            let az = std::f64::consts::TAU * c as f64 / cfg.columns as f64;
            for r in 0..cfg.rings {
                let el = if cfg.rings == 1 {
                    lo
                } else {
                    lo + (hi - lo) * r as f64 / (cfg.rings - 1) as f64
                }
                .to_radians();
                dirs.push([el.cos() * az.cos(), el.cos() * az.sin(), el.sin()]);
            }
        }
        LidarModel { cfg, mount, dirs }
    }

    /// Cast one sweep from the base pose; appends points to `data` (cleared first) as 16-byte
    /// little-endian `x, y, z, intensity` records. Returns the number of points.
    pub fn scan(
        &self,
        world: &World,
        base: [f64; 3],
        rpy: [f64; 3],
        rng: &mut ChaCha8Rng,
        data: &mut Vec<u8>,
    ) -> u32 {
        data.clear();
        let r = rotation(rpy[0], rpy[1], rpy[2]);
        let m = self.mount;
        let o = [
            base[0] + r[0][0] * m[0] + r[0][1] * m[1] + r[0][2] * m[2],
            base[1] + r[1][0] * m[0] + r[1][1] * m[1] + r[1][2] * m[2],
            base[2] + r[2][0] * m[0] + r[2][1] * m[1] + r[2][2] * m[2],
        ];
        let mut n = 0u32;
        let rings = self.cfg.rings;
        let mut prev_dh: Option<f64> = None;
        let mut column_done = false;
        for (k, dl) in self.dirs.iter().enumerate() {
            if k % rings == 0 {
                prev_dh = None;
                column_done = false;
            }
            if column_done {
                continue;
            }
            let d = [
                r[0][0] * dl[0] + r[0][1] * dl[1] + r[0][2] * dl[2],
                r[1][0] * dl[0] + r[1][1] * dl[1] + r[1][2] * dl[2],
                r[2][0] * dl[0] + r[2][1] * dl[1] + r[2][2] * dl[2],
            ];
            // A heightfield has no overhangs: a higher beam of the same column cannot hit nearer.
            let dh = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
            let t0 = prev_dh.map_or(0.3, |p| (0.97 * p / dh).max(0.3));
            let Some((t, p)) = world.raycast(o, d, t0, self.cfg.max_range_m) else {
                column_done = true;
                continue;
            };
            prev_dh = Some(((p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2)).sqrt());
            let id = world.terrain_at(p[0], p[1]);
            let (refl, micro) = if id == OBSTACLE_ID {
                (0.3, 0.0)
            } else {
                let tr = &TERRAINS[id as usize];
                (tr.reflectivity, tr.micro_height(world.tex_seed, p[0], p[1]))
            };
            let nn = world.normal(p[0], p[1]);
            let cosi = -(nn[0] * d[0] + nn[1] * d[1] + nn[2] * d[2]);
            let range = t + 0.01 * gauss(rng);
            // Point in the lidar frame: range along the beam, micro-roughness shifts z.
            let rz = micro * r[2][2];
            let pl = [dl[0] * range, dl[1] * range, dl[2] * range + rz];
            let intensity = (100.0 * refl * (0.3 + 0.7 * cosi.abs()) + 2.0 * gauss(rng)).max(0.0);
            for v in [pl[0], pl[1], pl[2], intensity] {
                data.extend_from_slice(&(v as f32).to_le_bytes());
            }
            n += 1;
        }
        n
    }
}
