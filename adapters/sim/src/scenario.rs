//! Scenario layouts and missions reproducing the paper's protocol.
//!
//! * `Continual`: 11 terrain fields in a snake of 4 x 3, visited in the paper's order
//!   (Fig. 3): asphalt first for the reference drive (`min(300 s, seconds / 2)`, i.e. the
//!   5-minute reference of a >= 10-minute log), then one equal block per further terrain. The
//!   robot loops inside a field for its block, then crosses the shared edge into the next one,
//!   so the terrains are first driven on in exactly the paper's order. Fields are 26 m for
//!   blocks of 30 s and more, smaller for shorter blocks ([`continual_field_scale`]) so that
//!   the robot keeps to the schedule.
//! * `E1`/`E2`/`E3`: the navigation test environments (Sec. "Experimental Settings"):
//!   E1 grass/asphalt/cobblestone/coarse gravel, E2 grass/cobblestone with grass/asphalt/
//!   cobblestone, E3 grass/cobblestone/sand/bare dirt, with raised walkways (curbs), rocks,
//!   walls and start/goal pairs; the robot drives the straight start -> goal lines in turn.
//!
//! Every position is jittered by the seed, so different seeds give different worlds.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::terrain::id_of;
use super::world::{seg_dist, Layout, Obstacle, Patch, Shape};
use super::Scenario;

/// One stretch of the mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    pub waypoints: Vec<[f64; 2]>,
    /// Cycle through the waypoints until `until_s` (leaving early enough to reach the next
    /// transit leg's first waypoint by then); otherwise end at the last waypoint.
    pub looped: bool,
    pub until_s: f64,
}

/// A navigation start/goal pair.
pub type GoalPair = ([f64; 2], [f64; 2]);

/// The robot's route through the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub start: [f64; 2],
    pub start_yaw: f64,
    pub legs: Vec<Leg>,
    /// Navigation start/goal pairs (E1-E3), for planners and the top-down picture.
    pub goals: Vec<GoalPair>,
}

/// A scenario's world layout and mission.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioWorld {
    pub layout: Layout,
    pub mission: Mission,
}

fn tid(name: &str) -> u8 {
    // Names below are compile-time constants of the terrain table; fall back to asphalt.
    id_of(name).unwrap_or(0)
}

fn jit(rng: &mut ChaCha8Rng, a: f64) -> f64 {
    rng.gen_range(-a..=a)
}

/// Build the layout and mission of `scenario` for a log of `seconds`.
pub fn build(scenario: Scenario, seconds: f64, rng: &mut ChaCha8Rng) -> ScenarioWorld {
    match scenario {
        Scenario::Continual => continual(seconds, rng),
        Scenario::E1 | Scenario::E2 | Scenario::E3 => environment(scenario, seconds, rng),
    }
}

/// Duration of each continual block: reference (asphalt) first, then 10 equal blocks.
pub fn continual_blocks(seconds: f64) -> [f64; 11] {
    let reference = (seconds / 2.0).min(300.0);
    let rest = (seconds - reference) / 10.0;
    let mut b = [rest; 11];
    b[0] = reference;
    b
}

fn rounded_loop(
    [x0, y0, x1, y1]: [f64; 4],
    r: f64,
    jitter: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<[f64; 2]> {
    let mut pts = Vec::new();
    let corners = [
        (x1 - r, y0 + r, -90.0f64),
        (x1 - r, y1 - r, 0.0),
        (x0 + r, y1 - r, 90.0),
        (x0 + r, y0 + r, 180.0),
    ];
    for (cx, cy, a0) in corners {
        for k in 0..=3 {
            let a = (a0 + 30.0 * k as f64).to_radians();
            pts.push([
                cx + r * a.cos() + jit(rng, jitter),
                cy + r * a.sin() + jit(rng, jitter),
            ]);
        }
    }
    pts
}

/// Scale of a continual world's fields for terrain blocks of `block_s` seconds: 1 (26 m
/// fields) for blocks of 30 s and more, smaller below, so that the robot crosses a field
/// within its block at its ~1 m/s (a 26 m field takes ~26 s: with the 8 s blocks of a 160 s
/// log the robot would reach only the fourth terrain by the end).
pub fn continual_field_scale(block_s: f64) -> f64 {
    if block_s >= 30.0 {
        1.0
    } else {
        (0.8 * block_s / 30.0).max(0.15)
    }
}

fn continual(seconds: f64, rng: &mut ChaCha8Rng) -> ScenarioWorld {
    let blocks = continual_blocks(seconds);
    let scale = continual_field_scale(blocks[1]);
    let f = (26.0 + jit(rng, 1.5)) * scale;
    let border = 16.0;
    let cell = |k: usize| -> (f64, f64) {
        let row = k / 4;
        let col = if row.is_multiple_of(2) {
            k % 4
        } else {
            3 - k % 4
        };
        (col as f64 * f, row as f64 * f)
    };
    let mut patches = Vec::new();
    let mut legs = Vec::new();
    let mut routes: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut until = 0.0;
    let mut start = [0.0, 0.0];
    for (k, block) in blocks.iter().enumerate() {
        let (x0, y0) = cell(k);
        patches.push(Patch {
            shape: Shape::Rect {
                x0,
                y0,
                x1: x0 + f,
                y1: y0 + f,
            },
            terrain: k as u8,
            curb_m: 0.0,
        });
        // Decoration in one corner (another terrain, never driven on): mixed images.
        let other = ((k + 3 + rng.gen_range(0..7)) % 11) as u8;
        let (cxn, cyn) = (rng.gen_range(0..2) as f64, rng.gen_range(0..2) as f64);
        patches.push(Patch {
            shape: Shape::Disc {
                cx: x0 + 2.0 * scale + cxn * (f - 4.0 * scale),
                cy: y0 + 2.0 * scale + cyn * (f - 4.0 * scale),
                r: 2.2 * scale,
            },
            terrain: other,
            curb_m: 0.0,
        });
        let inset = (5.5 + jit(rng, 0.5)) * scale;
        let lp = rounded_loop(
            [x0 + inset, y0 + inset, x0 + f - inset, y0 + f - inset],
            3.5 * scale,
            0.3 * scale,
            rng,
        );
        if k == 0 {
            start = lp[0];
        }
        until += block;
        routes.push(lp.iter().copied().chain(std::iter::once(lp[0])).collect());
        legs.push(Leg {
            waypoints: lp,
            looped: true,
            until_s: until,
        });
        if k < 10 {
            let (nx0, ny0) = cell(k + 1);
            let (c0, c1) = ([x0 + f / 2.0, y0 + f / 2.0], [nx0 + f / 2.0, ny0 + f / 2.0]);
            let mid = [(c0[0] + c1[0]) / 2.0, (c0[1] + c1[1]) / 2.0];
            let dir = [(c1[0] - c0[0]) / f, (c1[1] - c0[1]) / f];
            let half = 3.0 * scale;
            let a = [mid[0] - half * dir[0], mid[1] - half * dir[1]];
            let b = [mid[0] + half * dir[0], mid[1] + half * dir[1]];
            routes.push(vec![c0, a, b, c1]);
            legs.push(Leg {
                waypoints: vec![a, b],
                looped: false,
                until_s: f64::INFINITY,
            });
        }
    }
    let size = [4.0 * f + 2.0 * border, 3.0 * f + 2.0 * border];
    let origin = [-border, -border];
    let mut obstacles = Vec::new();
    scatter_rocks(
        &mut obstacles,
        rng,
        40,
        [0.0, 0.0, 4.0 * f, 3.0 * f],
        &routes,
        4.5 * scale.max(0.5),
    );
    // A boundary wall along the south edge and a few free-standing walls outside the fields.
    obstacles.push(Obstacle::Wall {
        a: [-6.0, -5.0],
        b: [4.0 * f + 6.0, -5.0],
        thick: 0.3,
        h: 1.2,
    });
    obstacles.push(Obstacle::Wall {
        a: [-5.0, -4.0],
        b: [-5.0, 3.0 * f + 4.0],
        thick: 0.3,
        h: 1.0,
    });
    let mut layout = Layout {
        origin,
        size,
        background: tid("grass"),
        patches,
        obstacles,
        hills_m: 0.6,
    };
    layout.hills_m += jit(rng, 0.2);
    let yaw = heading(start, legs[0].waypoints[1]);
    ScenarioWorld {
        layout,
        mission: Mission {
            start,
            start_yaw: yaw,
            legs,
            goals: Vec::new(),
        },
    }
}

fn heading(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[1] - a[1]).atan2(b[0] - a[0])
}

fn scatter_rocks(
    out: &mut Vec<Obstacle>,
    rng: &mut ChaCha8Rng,
    n: usize,
    area: [f64; 4],
    routes: &[Vec<[f64; 2]>],
    clearance: f64,
) {
    let mut tries = 0;
    let mut placed = 0;
    while placed < n && tries < 50 * n {
        tries += 1;
        let cx = rng.gen_range(area[0]..area[2]);
        let cy = rng.gen_range(area[1]..area[3]);
        let r = rng.gen_range(0.3..0.9);
        let h = rng.gen_range(0.25..0.7);
        let near = routes.iter().any(|pl| {
            pl.windows(2)
                .any(|s| seg_dist(cx, cy, s[0], s[1]) < r + clearance)
        });
        if !near {
            out.push(Obstacle::Rock { cx, cy, r, h });
            placed += 1;
        }
    }
}

fn environment(scenario: Scenario, seconds: f64, rng: &mut ChaCha8Rng) -> ScenarioWorld {
    let mut j = |a: f64| jit(rng, a);
    let (o1, o2, o3, o4) = (j(1.5), j(1.5), j(1.5), j(1.5));
    let path = |pts: &[[f64; 2]], hw: f64| Shape::Path {
        pts: pts.to_vec(),
        half_width: hw,
    };
    let (patches, goals): (Vec<Patch>, Vec<GoalPair>) = match scenario {
        Scenario::E1 => (
            vec![
                Patch {
                    shape: Shape::Rect {
                        x0: 15.0 + o1,
                        y0: 15.0 + o2,
                        x1: 35.0 + o1,
                        y1: 35.0 + o2,
                    },
                    terrain: tid("coarse_gravel"),
                    curb_m: 0.0,
                },
                Patch {
                    shape: Shape::Rect {
                        x0: 31.0 + o3,
                        y0: 31.0 + o4,
                        x1: 46.0,
                        y1: 46.0,
                    },
                    terrain: tid("cobblestone"),
                    curb_m: 0.0,
                },
                Patch {
                    shape: path(
                        &[[5.0, 8.0 + o3], [45.0 + o4, 8.0 + o3], [45.0 + o4, 44.0]],
                        1.6,
                    ),
                    terrain: tid("asphalt"),
                    curb_m: 0.06,
                },
            ],
            vec![
                ([6.0, 9.0 + o3], [40.0, 40.0]),
                ([8.0, 32.0], [42.0 + o4, 14.0]),
                ([24.0, 4.0], [26.0, 46.0]),
            ],
        ),
        Scenario::E2 => (
            vec![
                Patch {
                    shape: Shape::Rect {
                        x0: 3.0,
                        y0: 3.0,
                        x1: 22.0 + o1,
                        y1: 16.0 + o2,
                    },
                    terrain: tid("cobblestone_grass"),
                    curb_m: 0.0,
                },
                Patch {
                    shape: path(
                        &[[5.0 + o3, 3.0], [5.0 + o3, 45.0 + o4], [46.0, 45.0 + o4]],
                        1.6,
                    ),
                    terrain: tid("asphalt"),
                    curb_m: 0.06,
                },
                Patch {
                    shape: path(&[[22.0 + o1, 6.0], [45.0, 6.0], [45.0, 40.0 + o2]], 1.6),
                    terrain: tid("cobblestone"),
                    curb_m: 0.0,
                },
            ],
            vec![
                ([9.0, 9.0], [42.0, 42.0]),
                ([6.0 + o3, 40.0], [40.0, 6.0]),
                // Beside the asphalt walkway, 3 m from its centre line on grass: the
                // straight line stays on grass, the walkway is the cheaper way for a robot
                // that knows the terrain (on Spot the E2 terrains differ little in effort,
                // so the two diagonals alone leave no choice worth a detour).
                ([8.0 + o3, 18.0], [8.0 + o3, 40.0]),
            ],
        ),
        _ => (
            vec![
                Patch {
                    shape: Shape::Rect {
                        x0: 24.0 + o1,
                        y0: 20.0 + o2,
                        x1: 48.0,
                        y1: 48.0,
                    },
                    terrain: tid("bare_dirt"),
                    curb_m: 0.0,
                },
                Patch {
                    shape: Shape::Disc {
                        cx: 36.0 + o3,
                        cy: 34.0 + o4,
                        r: 6.5,
                    },
                    terrain: tid("sand"),
                    curb_m: 0.0,
                },
                Patch {
                    shape: path(
                        &[[3.0, 10.0 + o2], [45.0, 10.0 + o2], [45.0, 19.0 + o2]],
                        1.5,
                    ),
                    terrain: tid("cobblestone"),
                    curb_m: 0.0,
                },
                Patch {
                    shape: path(&[[10.0 + o1, 10.0], [10.0 + o1, 46.0]], 1.5),
                    terrain: tid("cobblestone"),
                    curb_m: 0.0,
                },
            ],
            vec![
                ([5.0, 10.0 + o2], [40.0, 40.0]),
                ([10.0 + o1, 44.0], [44.0, 13.0 + o2]),
                ([20.0, 30.0], [36.0 + o3, 34.0 + o4]),
            ],
        ),
    };
    let mut route: Vec<[f64; 2]> = Vec::new();
    for (s, g) in &goals {
        route.push(*s);
        route.push(*g);
    }
    let routes = vec![route
        .iter()
        .copied()
        .chain(std::iter::once(route[0]))
        .collect::<Vec<_>>()];
    let mut obstacles = Vec::new();
    scatter_rocks(
        &mut obstacles,
        rng,
        12,
        [1.0, 1.0, 49.0, 49.0],
        &routes,
        2.5,
    );
    obstacles.push(Obstacle::Wall {
        a: [-1.5, -1.5],
        b: [51.5, -1.5],
        thick: 0.3,
        h: 1.0,
    });
    obstacles.push(Obstacle::Wall {
        a: [51.5, -1.5],
        b: [51.5, 51.5],
        thick: 0.3,
        h: 1.0,
    });
    let wy = rng.gen_range(20.0..30.0);
    obstacles.push(Obstacle::Wall {
        a: [-1.5, wy],
        b: [-1.5, 51.5],
        thick: 0.25,
        h: 0.8,
    });
    let layout = Layout {
        origin: [-14.0, -14.0],
        size: [78.0, 78.0],
        background: tid("grass"),
        patches,
        obstacles,
        hills_m: 0.35 + jit(rng, 0.1),
    };
    let start = goals[0].0;
    let yaw = heading(start, goals[0].1);
    let legs = vec![Leg {
        waypoints: route[1..]
            .iter()
            .copied()
            .chain(std::iter::once(route[0]))
            .collect(),
        looped: true,
        until_s: seconds,
    }];
    ScenarioWorld {
        layout,
        mission: Mission {
            start,
            start_yaw: yaw,
            legs,
            goals,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn continual_blocks_start_with_the_reference() {
        let b = continual_blocks(600.0);
        assert_eq!(b[0], 300.0);
        assert!((b[1] - 30.0).abs() < 1e-9);
        assert!((b.iter().sum::<f64>() - 600.0).abs() < 1e-9);
    }

    #[test]
    fn seeds_change_layouts() {
        let a = build(Scenario::E1, 60.0, &mut ChaCha8Rng::seed_from_u64(1));
        let b = build(Scenario::E1, 60.0, &mut ChaCha8Rng::seed_from_u64(2));
        assert_ne!(a, b);
        assert_eq!(
            a,
            build(Scenario::E1, 60.0, &mut ChaCha8Rng::seed_from_u64(1))
        );
    }
}
