//! A* on the 2.5-D map (paper, "Path Evaluation"): optimal against a brute-force Dijkstra
//! on random grids, the traversability detour (and its absence with `w_trav = 0`), step
//! obstacles, the unknown-cell policy, and typed errors for bad requests.

use cotrate_core::plan::{AStar, Cell, CostModel, GridView, PlanConfig, UnknownCells};
use cotrate_core::CoreError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Brute-force Dijkstra (no heap: the cheapest open cell by linear scan) from `s`, with the
/// planner's obstacle rule (the start may be blocked) and edge costs.
fn dijkstra(grid: &GridView, cost: &CostModel, s: usize) -> Vec<f64> {
    let n = grid.width() * grid.height();
    let (mut dist, mut done) = (vec![f64::INFINITY; n], vec![false; n]);
    dist[s] = 0.0;
    while let Some(u) = (0..n)
        .filter(|&i| !done[i] && dist[i].is_finite())
        .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
    {
        done[u] = true;
        for (v, l) in CostModel::neighbours(grid, u) {
            if !cost.is_blocked(grid, v) {
                dist[v] = dist[v].min(dist[u] + cost.edge(grid, u, v, l));
            }
        }
    }
    dist
}

/// Random terrain: smooth slopes, some steps, some unknown cells.
fn random_layers(rng: &mut ChaCha8Rng, w: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
    let (sx, sy) = (rng.gen_range(-0.05..0.05), rng.gen_range(-0.05..0.05));
    let elev = (0..w * h)
        .map(|i| {
            let (c, r) = ((i % w) as f32, (i / w) as f32);
            match rng.gen_range(0..20) {
                0 => f32::NAN,
                1 => sx * c + sy * r + 0.6, // a step
                _ => sx * c + sy * r + rng.gen_range(0.0..0.1),
            }
        })
        .collect();
    let trav = (0..w * h)
        .map(|_| {
            if rng.gen_range(0..10) == 0 {
                f32::NAN
            } else {
                rng.gen_range(0.0..1.0)
            }
        })
        .collect();
    (elev, trav)
}

#[test]
fn astar_is_optimal_against_brute_force_dijkstra() {
    let mut reached = 0;
    for seed in 0..24u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (w, h) = (rng.gen_range(4..16), rng.gen_range(4..16));
        let (elev, trav) = random_layers(&mut rng, w, h);
        let grid = GridView::new(w, h, 0.25, [-1.0, 2.0], &elev, &trav).unwrap();
        let cfg = PlanConfig {
            w_trav: rng.gen_range(0.0..4.0),
            unknown: if seed % 2 == 0 {
                UnknownCells::Traversable
            } else {
                UnknownCells::Obstacle
            },
            ..PlanConfig::default()
        };
        let mut astar = AStar::new(&cfg, w, h).unwrap();
        let mut cost = *astar.cost_model();
        cost.prepare(&grid);
        let mut path = astar.path_buffer();
        for _ in 0..6 {
            let s: Cell = [rng.gen_range(0..w as u32), rng.gen_range(0..h as u32)];
            let t: Cell = [rng.gen_range(0..w as u32), rng.gen_range(0..h as u32)];
            let truth = dijkstra(&grid, &cost, grid.index(s))[grid.index(t)];
            match astar.plan_cells(&grid, s, t, &mut path) {
                Ok(stats) => {
                    reached += 1;
                    assert!(
                        (stats.cost - truth).abs() < 1e-9,
                        "seed {seed}: {stats:?} vs {truth}"
                    );
                    // The path is a chain of neighbours from s to t whose edges sum to the cost.
                    assert_eq!((path[0], *path.last().unwrap()), (s, t));
                    let mut sum = 0.0;
                    for pair in path.windows(2) {
                        let (a, b) = (grid.index(pair[0]), grid.index(pair[1]));
                        let (_, l) = CostModel::neighbours(&grid, a).find(|n| n.0 == b).unwrap();
                        assert!(!cost.is_blocked(&grid, b));
                        sum += cost.edge(&grid, a, b, l);
                    }
                    assert!((sum - stats.cost).abs() < 1e-9);
                }
                Err(CoreError::Unreachable { start, goal, .. }) => {
                    assert!(truth.is_infinite(), "seed {seed}: missed a path of {truth}");
                    assert_eq!((start, goal), (s, t));
                }
                Err(e) => panic!("{e}"),
            }
        }
    }
    assert!(
        reached > 60,
        "too few reachable pairs to mean anything: {reached}"
    );
}

/// 30 x 11 flat cells of 0.1 m, a strip of `T = 0` across columns 14-15, rows 0-7; the
/// rest `T = 1`.
fn strip() -> (Vec<f32>, Vec<f32>) {
    let (w, h) = (30, 11);
    let trav = (0..w * h)
        .map(|i| {
            let (c, r) = (i % w, i / w);
            if (14..16).contains(&c) && r < 8 {
                0.0
            } else {
                1.0
            }
        })
        .collect();
    (vec![0.0; w * h], trav)
}

#[test]
fn low_traversability_strip_is_avoided_only_when_weighted() {
    let (elev, trav) = strip();
    let grid = GridView::new(30, 11, 0.1, [0.0, 0.0], &elev, &trav).unwrap();
    let plan = |w_trav: f64| {
        let cfg = PlanConfig {
            w_trav,
            ..PlanConfig::default()
        };
        let mut astar = AStar::new(&cfg, 30, 11).unwrap();
        let mut path = astar.path_buffer();
        let stats = astar.plan_cells(&grid, [2, 2], [27, 2], &mut path).unwrap();
        (stats, path)
    };
    // Euclidean planner: straight through the strip.
    let (stats, path) = plan(0.0);
    assert!(path.iter().all(|c| c[1] == 2), "{path:?}");
    assert!((stats.cost - 2.5).abs() < 1e-9);
    // Weighted: around the strip's end (row 8 and above).
    let (stats, path) = plan(10.0);
    assert!(path.iter().all(|&c| trav[grid.index(c)] == 1.0), "{path:?}");
    assert!(path.iter().any(|c| c[1] >= 8));
    // Crossing would cost 2.2 + 2 x 0.1 x 6 (half-in edges) + 0.1 x 11 (both in) = 4.5.
    assert!(stats.cost > 2.5 && stats.cost < 4.5, "{stats:?}");
}

#[test]
fn steps_above_the_limit_are_obstacles() {
    // A 1 m wall across column 10 of a 21 x 21 grid, with a gap at rows 8-12.
    let (w, h) = (21, 21);
    let wall = |gap: bool| -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (c, r) = (i % w, i / w);
                let open = gap && (8..13).contains(&r);
                if c == 10 && !open {
                    1.0
                } else {
                    0.0
                }
            })
            .collect()
    };
    let trav = vec![1.0; w * h];
    let mut astar = AStar::new(&PlanConfig::default(), w, h).unwrap();
    let mut path = astar.path_buffer();
    let elev = wall(true);
    let grid = GridView::new(w, h, 0.2, [0.0, 0.0], &elev, &trav).unwrap();
    astar.plan_cells(&grid, [2, 2], [18, 2], &mut path).unwrap();
    let crossing: Vec<Cell> = path.iter().copied().filter(|c| c[0] == 10).collect();
    // The wall blocks its neighbours too: only rows 9-11 of the gap are free.
    assert!(
        crossing.iter().all(|c| (9..12).contains(&c[1])),
        "{crossing:?}"
    );
    // No gap: unreachable, a typed error with the cells.
    let elev = wall(false);
    let grid = GridView::new(w, h, 0.2, [0.0, 0.0], &elev, &trav).unwrap();
    let err = astar
        .plan_cells(&grid, [2, 2], [18, 2], &mut path)
        .unwrap_err();
    assert!(
        matches!(err, CoreError::Unreachable { start: [2, 2], goal: [18, 2], expanded } if expanded > 100),
        "{err}"
    );
    // A higher limit climbs the wall.
    let cfg = PlanConfig {
        step_limit_m: 1.5,
        ..PlanConfig::default()
    };
    let mut climber = AStar::new(&cfg, w, h).unwrap();
    let stats = climber
        .plan_cells(&grid, [2, 2], [18, 2], &mut path)
        .unwrap();
    let over = 14.0 * 0.2 + 2.0 * (0.04f64 + 1.0).sqrt();
    assert!((stats.cost - over).abs() < 1e-6, "{stats:?}");
}

#[test]
fn unknown_cells_follow_the_policy() {
    // A band of unknown cells across the middle of a 15 x 15 grid, open at the top row.
    let (w, h) = (15, 15);
    let elev: Vec<f32> = (0..w * h)
        .map(|i| {
            if i % w == 7 && i / w < 14 {
                f32::NAN
            } else {
                0.0
            }
        })
        .collect();
    let trav = vec![f32::NAN; w * h];
    let grid = GridView::new(w, h, 1.0, [0.0, 0.0], &elev, &trav).unwrap();
    let mut path = Vec::with_capacity(w * h);
    for (unknown, crosses_band) in [
        (UnknownCells::Traversable, true),
        (UnknownCells::Obstacle, false),
    ] {
        let cfg = PlanConfig {
            unknown,
            ..PlanConfig::default()
        };
        let mut astar = AStar::new(&cfg, w, h).unwrap();
        let stats = astar.plan_cells(&grid, [0, 0], [14, 0], &mut path).unwrap();
        let through = path.iter().any(|c| c[0] == 7 && c[1] < 14);
        assert_eq!(through, crosses_band, "{unknown:?}: {path:?}");
        if crosses_band {
            // Geometry only, T = unknown_traversability = 0.5: 14 m x 1.5.
            assert!((stats.cost - 21.0).abs() < 1e-9, "{stats:?}");
        }
    }
}

#[test]
fn bad_requests_are_typed_errors() {
    let (elev, trav) = (vec![0.0f32; 20], vec![1.0f32; 20]);
    let grid = GridView::new(5, 4, 0.5, [1.0, 1.0], &elev, &trav).unwrap();
    let mut astar = AStar::new(&PlanConfig::default(), 5, 4).unwrap();
    let mut path = astar.path_buffer();
    let err = astar.plan(&grid, [1.2, 1.2], [3.6, 1.2], &mut path);
    assert!(
        matches!(err, Err(CoreError::OutsideMap { what: "goal", .. })),
        "{err:?}"
    );
    let err = astar.plan(&grid, [0.9, 1.2], [2.0, 2.0], &mut path);
    assert!(
        matches!(err, Err(CoreError::OutsideMap { what: "start", .. })),
        "{err:?}"
    );
    let err = astar.plan(&grid, [1.2, 1.2], [f64::NAN, 2.0], &mut path);
    assert!(matches!(err, Err(CoreError::OutsideMap { .. })), "{err:?}");
    let err = astar.plan_cells(&grid, [0, 0], [5, 0], &mut path);
    assert!(matches!(err, Err(CoreError::OutsideMap { .. })), "{err:?}");
    let mut short = Vec::new();
    let err = astar.plan(&grid, [1.2, 1.2], [2.0, 2.0], &mut short);
    assert!(matches!(err, Err(CoreError::Shape { .. })), "{err:?}");
    let mut other = AStar::new(&PlanConfig::default(), 4, 5).unwrap();
    assert!(other
        .plan(&grid, [1.2, 1.2], [2.0, 2.0], &mut path)
        .is_err());
    assert!(GridView::new(5, 4, 0.5, [0.0, 0.0], &elev[..19], &trav).is_err());
    assert!(AStar::new(
        &PlanConfig {
            w_trav: -1.0,
            ..PlanConfig::default()
        },
        5,
        4
    )
    .is_err());
    // A good request after the bad ones still plans.
    let stats = astar
        .plan(&grid, [1.2, 1.2], [3.4, 2.9], &mut path)
        .unwrap();
    assert!(
        (stats.cost - (3.0 * 0.5 * 2f64.sqrt() + 0.5)).abs() < 1e-9,
        "{stats:?}"
    );
}
