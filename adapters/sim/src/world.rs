//! The simulated world: a seeded heightfield (gentle hills, bumps, raised walkways with curbs,
//! rocks and walls) covered by terrain patches, sampled on a regular grid, plus the queries the
//! robot, the camera and the LiDAR need (contact height with terrain micro-roughness, surface
//! height with vegetation canopy, ray casting with max-height tiles for empty-space skipping).
//!
//! Frame: `world` (x east, y north, z up, metres); the log's `odom` frame coincides with it at
//! t = 0. Cell `(ix, iy)` covers `[origin + i*res, origin + (i+1)*res)`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::noise;
use super::terrain::{OBSTACLE_ID, TERRAINS};

/// A terrain patch shape, in world metres.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Rect {
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
    },
    Disc {
        cx: f64,
        cy: f64,
        r: f64,
    },
    /// A polyline of half width `half_width` (walkways, roads).
    Path {
        pts: Vec<[f64; 2]>,
        half_width: f64,
    },
}

impl Shape {
    /// Signed "inside" test with boundary wobble already applied by the caller.
    fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Shape::Rect { x0, y0, x1, y1 } => x >= *x0 && x < *x1 && y >= *y0 && y < *y1,
            Shape::Disc { cx, cy, r } => (x - cx).powi(2) + (y - cy).powi(2) < r * r,
            Shape::Path { pts, half_width } => pts
                .windows(2)
                .any(|s| seg_dist(x, y, s[0], s[1]) < *half_width),
        }
    }
}

/// Distance from (x, y) to segment a-b.
pub fn seg_dist(x: f64, y: f64, a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let u = if l2 > 0.0 {
        (((x - a[0]) * dx + (y - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((x - a[0] - u * dx).powi(2) + (y - a[1] - u * dy).powi(2)).sqrt()
}

/// One painted terrain region; later patches paint over earlier ones.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    pub shape: Shape,
    pub terrain: u8,
    /// Raised by this much (m) above the surroundings: walkways with curbs.
    pub curb_m: f64,
}

/// A solid obstacle (label [`OBSTACLE_ID`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    Rock {
        cx: f64,
        cy: f64,
        r: f64,
        h: f64,
    },
    Wall {
        a: [f64; 2],
        b: [f64; 2],
        thick: f64,
        h: f64,
    },
}

/// Everything needed to build a world grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub origin: [f64; 2],
    pub size: [f64; 2],
    pub background: u8,
    pub patches: Vec<Patch>,
    pub obstacles: Vec<Obstacle>,
    /// Amplitude (m) of the gentle large-scale slopes.
    pub hills_m: f64,
}

/// Per-run lighting: sun direction, sun and ambient intensity, colour tint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    pub sun_dir: [f64; 3],
    pub sun: f64,
    pub ambient: f64,
    pub tint: [f64; 3],
    pub sky: [f64; 3],
}

impl Lighting {
    pub fn random(rng: &mut ChaCha8Rng) -> Self {
        let el = rng.gen_range(20.0f64..65.0).to_radians();
        let az = rng.gen_range(0.0..std::f64::consts::TAU);
        let overcast = rng.gen_range(0.0..1.0f64);
        let warm = rng.gen_range(-0.08..0.08);
        Lighting {
            sun_dir: [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()],
            sun: 1.1 * (1.0 - 0.7 * overcast),
            ambient: 0.35 + 0.35 * overcast,
            tint: [1.0 + warm, 1.0, 1.0 - warm],
            sky: [
                0.55 + 0.2 * overcast,
                0.68 + 0.12 * overcast,
                0.90 - 0.05 * overcast,
            ],
        }
    }
}

const TILE: usize = 8;

/// The world grid and its queries.
#[derive(Debug, Clone)]
pub struct World {
    pub res: f64,
    pub nx: usize,
    pub ny: usize,
    pub origin: [f64; 2],
    /// Solid height (m): ground, curbs, rocks, walls.
    pub solid: Vec<f32>,
    /// Vegetation canopy above the solid height (m).
    pub canopy: Vec<f32>,
    /// Terrain id per cell (0..=10 or [`OBSTACLE_ID`]).
    pub terrain: Vec<u8>,
    /// Seed of the texture / micro-roughness fields.
    pub tex_seed: u32,
    pub lighting: Lighting,
    /// Ray-visible surface: solid + 0.8 canopy.
    surf: Vec<f32>,
    tile_max: Vec<f32>,
    /// Max surface slope (dz/dxy) per tile, dilated like `tile_max`.
    tile_grad: Vec<f32>,
    ntx: usize,
    nty: usize,
    pub z_max: f64,
}

impl World {
    /// Rasterise a layout at `res` metres per cell.
    pub fn build(layout: &Layout, res: f64, rng: &mut ChaCha8Rng) -> World {
        let nx = (layout.size[0] / res).ceil() as usize;
        let ny = (layout.size[1] / res).ceil() as usize;
        let seed: u32 = rng.gen();
        let tex_seed: u32 = rng.gen();
        let lighting = Lighting::random(rng);
        let mut solid = vec![0f32; nx * ny];
        let mut canopy = vec![0f32; nx * ny];
        let mut terrain = vec![layout.background; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                let x = layout.origin[0] + (ix as f64 + 0.5) * res;
                let y = layout.origin[1] + (iy as f64 + 0.5) * res;
                let mut z = layout.hills_m * noise::fbm(seed, x, y, 30.0, 3)
                    + 0.06 * noise::fbm(seed ^ 0x77, x, y, 4.0, 2);
                // Wobbly patch borders: shift the test point by low-frequency noise.
                let wx = x + 0.35 * noise::value(seed ^ 0x31, x * 0.7, y * 0.7);
                let wy = y + 0.35 * noise::value(seed ^ 0x32, x * 0.7, y * 0.7);
                let mut id = layout.background;
                let mut curb = 0.0;
                for p in &layout.patches {
                    if p.shape.contains(wx, wy) {
                        id = p.terrain;
                        curb = p.curb_m;
                    }
                }
                z += curb;
                let veg = TERRAINS[id as usize].vegetation_m;
                let c = veg * (0.8 + 0.4 * (0.5 + 0.5 * noise::fbm(seed ^ 0x99, x, y, 1.5, 2)));
                let i = iy * nx + ix;
                solid[i] = z as f32;
                terrain[i] = id;
                canopy[i] = c as f32;
            }
        }
        for o in &layout.obstacles {
            let (x0, y0, x1, y1) = match *o {
                Obstacle::Rock { cx, cy, r, .. } => (cx - r, cy - r, cx + r, cy + r),
                Obstacle::Wall { a, b, thick, .. } => (
                    a[0].min(b[0]) - thick,
                    a[1].min(b[1]) - thick,
                    a[0].max(b[0]) + thick,
                    a[1].max(b[1]) + thick,
                ),
            };
            let ix0 = (((x0 - layout.origin[0]) / res).floor().max(0.0) as usize).min(nx);
            let ix1 = (((x1 - layout.origin[0]) / res).ceil().max(0.0) as usize).min(nx);
            let iy0 = (((y0 - layout.origin[1]) / res).floor().max(0.0) as usize).min(ny);
            let iy1 = (((y1 - layout.origin[1]) / res).ceil().max(0.0) as usize).min(ny);
            for iy in iy0..iy1 {
                for ix in ix0..ix1 {
                    let x = layout.origin[0] + (ix as f64 + 0.5) * res;
                    let y = layout.origin[1] + (iy as f64 + 0.5) * res;
                    let add = match *o {
                        Obstacle::Rock { cx, cy, r, h } => {
                            let d2 = ((x - cx).powi(2) + (y - cy).powi(2)) / (r * r);
                            if d2 < 1.0 {
                                h * (1.0 - d2).powf(0.6)
                                    * (0.85
                                        + 0.3 * (0.5 + 0.5 * noise::value(seed, x * 3.0, y * 3.0)))
                            } else {
                                0.0
                            }
                        }
                        Obstacle::Wall { a, b, thick, h } => {
                            if seg_dist(x, y, a, b) < 0.5 * thick {
                                h
                            } else {
                                0.0
                            }
                        }
                    };
                    if add > 0.02 {
                        let i = iy * nx + ix;
                        solid[i] += add as f32;
                        terrain[i] = OBSTACLE_ID;
                        canopy[i] = 0.0;
                    }
                }
            }
        }
        // Curb faces are obstacles in the labels: a cell whose neighbour is a step >= 4 cm lower.
        let mut faces = Vec::new();
        for iy in 1..ny.saturating_sub(1) {
            for ix in 1..nx.saturating_sub(1) {
                let i = iy * nx + ix;
                let z = solid[i];
                let lower = [i - 1, i + 1, i - nx, i + nx]
                    .iter()
                    .any(|&j| z - solid[j] > 0.04);
                if lower && terrain[i] != OBSTACLE_ID {
                    faces.push(i);
                }
            }
        }
        for i in faces {
            terrain[i] = OBSTACLE_ID;
            canopy[i] = 0.0;
        }
        let surf: Vec<f32> = solid
            .iter()
            .zip(&canopy)
            .map(|(s, c)| s + 0.8 * c)
            .collect();
        let ntx = nx.div_ceil(TILE);
        let nty = ny.div_ceil(TILE);
        let mut tile_max = vec![f32::MIN; ntx * nty];
        let mut tile_grad = vec![0f32; ntx * nty];
        let mut z_max = f64::MIN;
        for iy in 0..ny {
            for ix in 0..nx {
                let i = iy * nx + ix;
                let s = surf[i];
                let gx = if ix + 1 < nx {
                    (surf[i + 1] - s).abs()
                } else {
                    0.0
                };
                let gy = if iy + 1 < ny {
                    (surf[i + nx] - s).abs()
                } else {
                    0.0
                };
                let t = (iy / TILE) * ntx + ix / TILE;
                tile_max[t] = tile_max[t].max(s);
                tile_grad[t] = tile_grad[t].max((gx + gy) / res as f32);
                z_max = z_max.max(s as f64);
            }
        }
        // Bilinear interpolation reaches into neighbouring tiles: dilate by one tile.
        let dilate = |src: &[f32]| {
            let mut out = src.to_vec();
            for ty in 0..nty {
                for tx in 0..ntx {
                    let mut m = f32::MIN;
                    for j in ty.saturating_sub(1)..(ty + 2).min(nty) {
                        for i in tx.saturating_sub(1)..(tx + 2).min(ntx) {
                            m = m.max(src[j * ntx + i]);
                        }
                    }
                    out[ty * ntx + tx] = m;
                }
            }
            out
        };
        let tile_max = dilate(&tile_max);
        let tile_grad = dilate(&tile_grad);
        World {
            res,
            nx,
            ny,
            origin: layout.origin,
            solid,
            canopy,
            terrain,
            tex_seed,
            lighting,
            surf,
            tile_max,
            tile_grad,
            ntx,
            nty,
            z_max,
        }
    }

    #[inline]
    fn cell_f(&self, x: f64, y: f64) -> (f64, f64) {
        let inv = 1.0 / self.res;
        let fx = ((x - self.origin[0]) * inv - 0.5).clamp(0.0, (self.nx - 1) as f64 - 1e-6);
        let fy = ((y - self.origin[1]) * inv - 0.5).clamp(0.0, (self.ny - 1) as f64 - 1e-6);
        (fx, fy)
    }

    #[inline]
    fn bilinear(&self, grid: &[f32], x: f64, y: f64) -> f64 {
        let (fx, fy) = self.cell_f(x, y);
        let ix = (fx as usize).min(self.nx.saturating_sub(2));
        let iy = (fy as usize).min(self.ny.saturating_sub(2));
        let (tx, ty) = (fx - ix as f64, fy - iy as f64);
        let i = iy * self.nx + ix;
        let a = grid[i] as f64;
        let b = grid[i + 1] as f64;
        let c = grid[i + self.nx] as f64;
        let d = grid[i + self.nx + 1] as f64;
        let ab = a + (b - a) * tx;
        let cd = c + (d - c) * tx;
        ab + (cd - ab) * ty
    }

    /// Cell index of (x, y), clamped to the grid.
    #[inline]
    pub fn cell(&self, x: f64, y: f64) -> usize {
        let ix = ((x - self.origin[0]) / self.res)
            .floor()
            .clamp(0.0, (self.nx - 1) as f64) as usize;
        let iy = ((y - self.origin[1]) / self.res)
            .floor()
            .clamp(0.0, (self.ny - 1) as f64) as usize;
        iy * self.nx + ix
    }

    /// Terrain id at (x, y).
    #[inline]
    pub fn terrain_at(&self, x: f64, y: f64) -> u8 {
        self.terrain[self.cell(x, y)]
    }

    /// The terrain whose physics applies at (x, y) (obstacle cells act like asphalt-hard ground).
    #[inline]
    pub fn physics_terrain(&self, x: f64, y: f64) -> &'static super::terrain::Terrain {
        let id = self.terrain_at(x, y);
        &TERRAINS[if (id as usize) < TERRAINS.len() {
            id as usize
        } else {
            0
        }]
    }

    /// Macro solid height (m).
    #[inline]
    pub fn solid_height(&self, x: f64, y: f64) -> f64 {
        self.bilinear(&self.solid, x, y)
    }

    /// Height a foot or wheel touches before sinking: solid + terrain micro-roughness.
    pub fn contact_height(&self, x: f64, y: f64) -> f64 {
        self.solid_height(x, y) + self.physics_terrain(x, y).micro_height(self.tex_seed, x, y)
    }

    /// Height seen by rays: solid + 80 % of the canopy.
    #[inline]
    pub fn surface_height(&self, x: f64, y: f64) -> f64 {
        self.bilinear(&self.surf, x, y)
    }

    /// Unit surface normal from central differences.
    pub fn normal(&self, x: f64, y: f64) -> [f64; 3] {
        let i = self.cell(x, y);
        let (ix, iy) = (i % self.nx, i / self.nx);
        let at = |ix: usize, iy: usize| {
            self.surf[iy.min(self.ny - 1) * self.nx + ix.min(self.nx - 1)] as f64
        };
        let dzdx = (at(ix + 1, iy) - at(ix.saturating_sub(1), iy)) / (2.0 * self.res);
        let dzdy = (at(ix, iy + 1) - at(ix, iy.saturating_sub(1))) / (2.0 * self.res);
        let n = (1.0 + dzdx * dzdx + dzdy * dzdy).sqrt();
        [-dzdx / n, -dzdy / n, 1.0 / n]
    }

    /// First intersection of the ray `o + t d` (d unit) with the surface for t in
    /// [t_min, t_max]: returns (t, hit point).
    ///
    /// Walks the max-height tiles along the ray (2-D DDA): a tile whose top the ray stays
    /// above is skipped whole; inside the others the ray advances by Lipschitz-safe steps
    /// (the gap to the surface can shrink at most at `slope * |d_xy| - d_z` per metre), then a
    /// bisection refines the hit.
    pub fn raycast(
        &self,
        o: [f64; 3],
        d: [f64; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, [f64; 3])> {
        let tile_m = TILE as f64 * self.res;
        let at = |t: f64| [o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t];
        let dh = (d[0] * d[0] + d[1] * d[1]).sqrt();
        // Tile coordinates (unclamped; outside the grid the edge tiles repeat).
        let p0 = at(t_min);
        let gx = (p0[0] - self.origin[0]) / tile_m;
        let gy = (p0[1] - self.origin[1]) / tile_m;
        let (mut tx, mut ty) = (gx.floor() as i64, gy.floor() as i64);
        let step_x: i64 = if d[0] >= 0.0 { 1 } else { -1 };
        let step_y: i64 = if d[1] >= 0.0 { 1 } else { -1 };
        let inv = |v: f64| {
            if v.abs() > 1e-12 {
                tile_m / v.abs()
            } else {
                f64::INFINITY
            }
        };
        let (dtx, dty) = (inv(d[0]), inv(d[1]));
        let frac = |g: f64, s: i64| {
            if s > 0 {
                1.0 - (g - g.floor())
            } else {
                g - g.floor()
            }
        };
        let mut next_x = t_min + frac(gx, step_x) * dtx;
        let mut next_y = t_min + frac(gy, step_y) * dty;
        let mut t = t_min;
        let mut tiles = 0u32;
        while t <= t_max && tiles < 4096 {
            tiles += 1;
            let t_exit = next_x.min(next_y).min(t_max);
            let cx = tx.clamp(0, self.ntx as i64 - 1) as usize;
            let cy = ty.clamp(0, self.nty as i64 - 1) as usize;
            let ti = cy * self.ntx + cx;
            let tm = self.tile_max[ti] as f64 + 0.02;
            let z_in = o[2] + d[2] * t;
            let z_out = o[2] + d[2] * t_exit;
            if z_in.min(z_out) <= tm {
                // The ray dips below this tile's top: march it.
                let mut tt = if z_in > tm {
                    t + (z_in - tm) / -d[2]
                } else {
                    t
                };
                let grad = self.tile_grad[ti] as f64;
                let close = grad * dh - d[2];
                let mut t_prev = tt;
                let mut guard = 0u32;
                while tt <= t_exit && guard < 4096 {
                    guard += 1;
                    let p = at(tt);
                    let h = self.surface_height(p[0], p[1]);
                    let gap = p[2] - h;
                    if gap <= 0.0 {
                        let (mut lo, mut hi) = (t_prev, tt);
                        for _ in 0..4 {
                            let m = 0.5 * (lo + hi);
                            let q = at(m);
                            if q[2] <= self.surface_height(q[0], q[1]) {
                                hi = m;
                            } else {
                                lo = m;
                            }
                        }
                        return Some((hi, at(hi)));
                    }
                    t_prev = tt;
                    let safe = if close > 1e-9 {
                        gap / close
                    } else {
                        f64::INFINITY
                    };
                    let min_step = (0.003 * tt).max(0.025);
                    let next = tt + safe.max(min_step);
                    if next > t_exit && tt < t_exit {
                        // Check the exit point too, so thin features at tile edges are seen.
                        tt = t_exit;
                    } else {
                        tt = next;
                    }
                }
            }
            if d[2] >= 0.0 && z_out > self.z_max + 0.02 {
                return None;
            }
            t = t_exit;
            if t >= t_max {
                break;
            }
            if next_x < next_y {
                tx += step_x;
                next_x += dtx;
            } else {
                ty += step_y;
                next_y += dty;
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn flat() -> World {
        let layout = Layout {
            origin: [-10.0, -10.0],
            size: [20.0, 20.0],
            background: 0,
            patches: vec![Patch {
                shape: Shape::Disc {
                    cx: 0.0,
                    cy: 0.0,
                    r: 3.0,
                },
                terrain: 9,
                curb_m: 0.0,
            }],
            obstacles: vec![Obstacle::Wall {
                a: [5.0, -5.0],
                b: [5.0, 5.0],
                thick: 0.3,
                h: 1.0,
            }],
            hills_m: 0.0,
        };
        World::build(&layout, 0.1, &mut ChaCha8Rng::seed_from_u64(1))
    }

    #[test]
    fn patches_obstacles_and_raycast() {
        let w = flat();
        assert_eq!(w.terrain_at(0.0, 0.0), 9);
        assert_eq!(w.terrain_at(-8.0, 0.0), 0);
        assert_eq!(w.terrain_at(5.0, 0.0), OBSTACLE_ID);
        // Horizontal ray at 0.5 m hits the wall face near x = 4.85.
        let (t, p) = w
            .raycast([0.0, 0.0, 0.5], [1.0, 0.0, 0.0], 0.1, 20.0)
            .unwrap();
        assert!((t - 4.85).abs() < 0.15, "t = {t}, p = {p:?}");
        // A downward ray hits the ground.
        let s = 0.5f64.sqrt();
        let (_, p) = w
            .raycast([-5.0, 0.0, 1.0], [s, 0.0, -s], 0.0, 20.0)
            .unwrap();
        assert!((p[0] + 4.0).abs() < 0.15 && p[2].abs() < 0.1, "{p:?}");
        // An upward ray misses.
        assert!(w
            .raycast([0.0, 0.0, 0.5], [0.0, 0.6, 0.8], 0.0, 30.0)
            .is_none());
    }
}
