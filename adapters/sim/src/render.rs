//! PNG pictures of the simulated world for people: a contact sheet with one camera frame per
//! terrain (robot standing on each continual-sequence field, tiles in the paper's terrain
//! order, left to right, top to bottom) and a top-down map of a scenario with its terrain
//! patches (textured, hill-shaded, patch borders outlined, obstacles dark), the start (red) and
//! goal (green) points joined by their straight lines.

use std::path::Path;

use super::camera::{self, camera_spec, surface_albedo, Gamma};
use super::record::build_world;
use super::terrain::{OBSTACLE_ID, TERRAINS};
use super::{legged, Robot, Scenario, SimConfig, SimError};

fn save_rgb(path: &Path, w: u32, h: u32, data: Vec<u8>) -> Result<(), SimError> {
    let img = image::RgbImage::from_raw(w, h, data).ok_or_else(|| SimError::Png {
        path: path.to_path_buf(),
        reason: "buffer size mismatch".into(),
    })?;
    img.save(path).map_err(|e| SimError::Png {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// Render one camera frame per terrain of the continual world of `seed` for `robot` and write
/// them as a 4 x 3 contact sheet to `out` (tile 12 is the label image of tile 1, grey levels
/// = terrain id).
pub fn render_contact_sheet(
    robot: Robot,
    seed: u64,
    camera_size: (u32, u32),
    out: &Path,
) -> Result<(), SimError> {
    let cfg = SimConfig {
        robot,
        scenario: Scenario::Continual,
        seed,
        camera_size,
        ..SimConfig::default()
    };
    cfg.validate()?;
    let (sw, world) = build_world(&cfg);
    let cam = camera_spec(robot, camera_size);
    let gamma = Gamma::new();
    let response = camera::Response {
        exposure: cfg.exposure,
        gamma: &gamma,
    };
    let (tw, th) = (camera_size.0 as usize, camera_size.1 as usize);
    let pad = 4usize;
    let (cols, rows) = (4usize, 3usize);
    let (sw_px, sh_px) = (cols * tw + (cols + 1) * pad, rows * th + (rows + 1) * pad);
    let mut sheet = vec![24u8; sw_px * sh_px * 3];
    let (mut rgb, mut label) = (Vec::new(), Vec::new());
    let mut first_label = Vec::new();
    let stand = match robot {
        Robot::Spot => legged::STAND,
        Robot::Husky => 0.25,
    };
    let loops: Vec<_> = sw.mission.legs.iter().filter(|l| l.looped).collect();
    for (k, leg) in loops.iter().enumerate().take(TERRAINS.len()) {
        let (a, b) = (leg.waypoints[0], leg.waypoints[1 % leg.waypoints.len()]);
        let yaw = (b[1] - a[1]).atan2(b[0] - a[0]);
        let z = world.solid_height(a[0], a[1]) + stand;
        let pose = camera::world_from_camera(&cam, [a[0], a[1], z], 0.0, 0.0, yaw);
        camera::render(&world, &cam, &pose, response, &mut rgb, &mut label);
        if k == 0 {
            first_label = label.clone();
        }
        blit(
            &mut sheet,
            sw_px,
            &rgb,
            tw,
            th,
            pad + (k % cols) * (tw + pad),
            pad + (k / cols) * (th + pad),
        );
    }
    let grey: Vec<u8> = first_label
        .iter()
        .flat_map(|&l| {
            let g = if l as usize >= TERRAINS.len() {
                if l == OBSTACLE_ID {
                    40
                } else {
                    0
                }
            } else {
                60 + 18 * l
            };
            [g, g, g]
        })
        .collect();
    if !grey.is_empty() {
        blit(
            &mut sheet,
            sw_px,
            &grey,
            tw,
            th,
            pad + 3 * (tw + pad),
            pad + 2 * (th + pad),
        );
    }
    save_rgb(out, sw_px as u32, sh_px as u32, sheet)
}

fn blit(dst: &mut [u8], dst_w: usize, src: &[u8], w: usize, h: usize, x0: usize, y0: usize) {
    for y in 0..h {
        let d = ((y0 + y) * dst_w + x0) * 3;
        dst[d..d + 3 * w].copy_from_slice(&src[y * w * 3..(y + 1) * w * 3]);
    }
}

/// Top-down picture of `scenario`'s world for `seed` at `px_per_m` pixels per metre.
pub fn render_top_down(
    scenario: Scenario,
    seed: u64,
    px_per_m: f64,
    out: &Path,
) -> Result<(), SimError> {
    if !(px_per_m.is_finite() && px_per_m > 0.5 && px_per_m <= 50.0) {
        return Err(SimError::InvalidConfig {
            field: "px_per_m",
            reason: "must be in (0.5, 50]".into(),
        });
    }
    let cfg = SimConfig {
        scenario,
        seed,
        ..SimConfig::default()
    };
    let (sw, world) = build_world(&cfg);
    let (wm, hm) = (world.nx as f64 * world.res, world.ny as f64 * world.res);
    let (w, h) = ((wm * px_per_m) as usize, (hm * px_per_m) as usize);
    if w * h > 40_000_000 {
        return Err(SimError::InvalidConfig {
            field: "px_per_m",
            reason: "picture would exceed 40 Mpx".into(),
        });
    }
    let gamma = Gamma::new();
    let mut img = vec![0u8; w * h * 3];
    let px = 1.0 / px_per_m;
    let to_world = |u: usize, v: usize| {
        (
            world.origin[0] + (u as f64 + 0.5) * px,
            world.origin[1] + hm - (v as f64 + 0.5) * px,
        )
    };
    let sun = [-0.5f64, 0.5, 0.7];
    for v in 0..h {
        for u in 0..w {
            let (x, y) = to_world(u, v);
            let id = world.terrain_at(x, y);
            let a = surface_albedo(&world, id, x, y, px);
            let n = world.normal(x, y);
            let shade =
                (0.55 + 0.6 * (n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2])).clamp(0.2, 1.4);
            let border = [(px, 0.0), (0.0, px)]
                .iter()
                .any(|(dx, dy)| world.terrain_at(x + dx, y + dy) != id);
            let i = (v * w + u) * 3;
            for k in 0..3 {
                let c = if border {
                    0.02
                } else if id == OBSTACLE_ID {
                    a[k] * 0.5
                } else {
                    a[k] * shade
                };
                img[i + k] = gamma.enc(c);
            }
        }
    }
    let mut dot = |x: f64, y: f64, r: f64, c: [u8; 3]| {
        let u0 = ((x - world.origin[0]) * px_per_m) as i64;
        let v0 = ((world.origin[1] + hm - y) * px_per_m) as i64;
        let rp = (r * px_per_m) as i64;
        for dv in -rp..=rp {
            for du in -rp..=rp {
                let (uu, vv) = (u0 + du, v0 + dv);
                if du * du + dv * dv <= rp * rp
                    && uu >= 0
                    && vv >= 0
                    && (uu as usize) < w
                    && (vv as usize) < h
                {
                    let i = (vv as usize * w + uu as usize) * 3;
                    img[i..i + 3].copy_from_slice(&c);
                }
            }
        }
    };
    for (s, g) in &sw.mission.goals {
        let steps = (((g[0] - s[0]).powi(2) + (g[1] - s[1]).powi(2)).sqrt() * px_per_m) as usize;
        for i in 0..=steps {
            let f = i as f64 / steps.max(1) as f64;
            dot(
                s[0] + f * (g[0] - s[0]),
                s[1] + f * (g[1] - s[1]),
                0.12,
                [250, 250, 250],
            );
        }
    }
    for (s, g) in &sw.mission.goals {
        dot(s[0], s[1], 0.9, [220, 30, 30]);
        dot(g[0], g[1], 0.9, [30, 200, 60]);
    }
    if sw.mission.goals.is_empty() {
        // Continual world: draw the mission route.
        for leg in &sw.mission.legs {
            for p in &leg.waypoints {
                dot(p[0], p[1], 0.3, [250, 250, 250]);
            }
        }
    }
    save_rgb(out, w as u32, h as u32, img)
}
