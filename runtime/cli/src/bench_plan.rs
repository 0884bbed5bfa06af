//! `cotrate bench plan` (paper, "Path Evaluation"): our A* on a `size x size` 2.5-D grid with
//! the paper's edge cost against the `pathfinding` crate's `astar` on the same grid and costs
//! in the same process (both must find paths of equal cost, checked before timing), and the
//! whole map + plan cycle of the planning rate group ([`cotrate_runtime::map_group::MapGroup`]: one
//! Ouster-like cloud fused, the 2.5-D map cut, a plan across it).
//!
//! The grid, the `pathfinding` call and the equal-cost check live here once; the criterion
//! bench `runtime/cli/benches/plan.rs` uses them too. `pathfinding` gets its obstacles
//! precomputed outside the timing (its successor closure reads a `Vec<bool>`) and integer
//! costs (micrometres, rounded up, so its heuristic stays admissible); ours finds obstacles
//! lazily inside `plan`.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use cotrate_core::plan::{AStar, Cell, CostModel, GridView, PlanConfig};
use cotrate_core::CoreError;

use crate::bench_map::median;
use cotrate_runtime::RuntimeError;

/// Cell edge of the benchmark grid (m).
pub const RESOLUTION_M: f64 = 0.1;

/// Rolling hills, 3 % rocks (0.5 m steps: obstacles; none near the corners where the plan
/// starts and ends) and a smooth traversability field: `(elevation, traversability)`,
/// row-major `size x size` at [`RESOLUTION_M`].
pub fn terrain(size: usize) -> (Vec<f32>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let mut elev = Vec::with_capacity(size * size);
    let mut trav = Vec::with_capacity(size * size);
    let extent = size as f32 * RESOLUTION_M as f32;
    for i in 0..size * size {
        let (x, y) = (
            (i % size) as f32 * RESOLUTION_M as f32,
            (i / size) as f32 * RESOLUTION_M as f32,
        );
        let hills = 0.5 * (x / 5.0).sin() * (y / 7.0).cos();
        let corner = (x < 2.0 && y < 2.0) || (x > extent - 3.0 && y > extent - 3.0);
        let rock = if rng.gen_range(0..100) < 3 && !corner {
            0.5
        } else {
            0.0
        };
        elev.push(hills + rock);
        trav.push(0.5 + 0.45 * (x / 3.0 + (y / 4.0).sin()).sin());
    }
    (elev, trav)
}

/// Start and goal cells of the benchmark plan: near opposite corners.
pub fn corners(size: usize) -> (Cell, Cell) {
    let s = size as u32;
    (
        [s / 40, s / 40],
        [s - s / 40, s - s / 20].map(|v| v.min(s - 1)),
    )
}

/// `R_edge` in micrometres, rounded up.
fn micro(cost: f64) -> u64 {
    (cost * 1e6).ceil() as u64
}

/// The `pathfinding` crate's A* on the same grid and costs.
pub struct Theirs<'a> {
    grid: GridView<'a>,
    cost: CostModel,
    blocked: Vec<bool>,
}

impl<'a> Theirs<'a> {
    /// Precomputes the obstacles of `cost` on `grid` (outside any timing).
    pub fn new(grid: GridView<'a>, cost: CostModel) -> Self {
        let blocked = (0..grid.width() * grid.height())
            .map(|i| cost.is_blocked(&grid, i))
            .collect();
        Theirs {
            grid,
            cost,
            blocked,
        }
    }

    /// Path (row-major indices) and its cost in micrometres.
    pub fn plan(&self, s: usize, t: usize) -> Option<(Vec<usize>, u64)> {
        let (grid, cost) = (&self.grid, &self.cost);
        pathfinding::prelude::astar(
            &s,
            |&u| {
                CostModel::neighbours(grid, u)
                    .filter(|&(v, _)| !self.blocked[v])
                    .map(|(v, l)| (v, micro(cost.edge(grid, u, v, l))))
                    .collect::<Vec<_>>()
            },
            |&u| (CostModel::heuristic(grid, u, t) * 1e6).floor() as u64,
            |&u| u == t,
        )
    }

    /// `R_edge` summed along a path of row-major indices, in f64.
    pub fn path_cost(&self, path: &[usize]) -> f64 {
        path.windows(2)
            .map(|p| {
                let l = CostModel::neighbours(&self.grid, p[0])
                    .find(|n| n.0 == p[1])
                    .map_or(f64::NAN, |n| n.1);
                self.cost.edge(&self.grid, p[0], p[1], l)
            })
            .sum()
    }
}

/// Both planners' costs for one start/goal: ours (f64) and theirs (f64 along their path).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EqualCost {
    pub cost: f64,
    pub pathfinding_cost: f64,
    pub expanded: usize,
    pub path_cells: usize,
}

/// Plans with both and checks that they found the same optimum: ours no worse than theirs
/// under the f64 cost, and theirs, in rounded-up integer costs, within a micrometre per
/// edge of ours.
pub fn equal_cost(
    astar: &mut AStar,
    theirs: &Theirs,
    start: Cell,
    goal: Cell,
    path: &mut Vec<Cell>,
) -> Result<EqualCost, RuntimeError> {
    let grid = theirs.grid;
    let ours = astar.plan_cells(&grid, start, goal, path)?;
    let (s, t) = (grid.index(start), grid.index(goal));
    let (their_path, their_micro) = theirs.plan(s, t).ok_or(CoreError::Unreachable {
        start,
        goal,
        expanded: 0,
    })?;
    let their_cost = theirs.path_cost(&their_path);
    let slack = their_path.len() as f64 * 1e-6;
    if ours.cost > their_cost + 1e-9 || (their_micro as f64 * 1e-6 - ours.cost).abs() > slack {
        return Err(RuntimeError::Bench {
            reason: format!(
                "planners disagree: ours {} vs pathfinding {their_cost} ({their_micro} um)",
                ours.cost
            ),
        });
    }
    Ok(EqualCost {
        cost: ours.cost,
        pathfinding_cost: their_cost,
        expanded: ours.expanded,
        path_cells: path.len(),
    })
}

/// The `bench plan` JSON (exact keys).
#[derive(Debug, Clone, Serialize)]
pub struct PlanBenchReport {
    pub size: usize,
    /// Our A*, median over `runs` (ms).
    pub median_ms: f64,
    /// `pathfinding::astar` on the same grid and cost, median over `runs` (ms).
    pub pathfinding_median_ms: f64,
    pub runs: usize,
    pub check: EqualCost,
    /// One planning-group cycle: cloud fused, 2.5-D map cut, plan (ms, median).
    pub cycle_median_ms: f64,
    /// The cycle's parts (ms, medians).
    pub cycle_insert_median_ms: f64,
    pub cycle_elevation_median_ms: f64,
    pub cycle_plan_median_ms: f64,
    pub cycle_points: usize,
}

/// Times both planners `runs` times each (interleaved) on the `size x size` grid, then the
/// map + plan cycle.
pub fn bench_plan(
    size: usize,
    runs: usize,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<PlanBenchReport, RuntimeError> {
    if !(8..=4000).contains(&size) {
        return Err(RuntimeError::Bench {
            reason: format!("--size {size}: must lie in 8..=4000"),
        });
    }
    let runs = runs.max(1);
    let (elev, trav) = terrain(size);
    let grid = GridView::new(size, size, RESOLUTION_M, [0.0, 0.0], &elev, &trav)?;
    let mut astar = AStar::new(&PlanConfig::default(), size, size)?;
    let mut their_cost = *astar.cost_model();
    their_cost.prepare(&grid);
    let theirs = Theirs::new(grid, their_cost);
    let mut path = astar.path_buffer();
    let (start, goal) = corners(size);
    let check = equal_cost(&mut astar, &theirs, start, goal, &mut path)?;
    let (s, t) = (grid.index(start), grid.index(goal));
    let (mut ours_ms, mut theirs_ms) = (Vec::new(), Vec::new());
    let cycle_runs = runs.min(10);
    let total = (2 * runs + cycle_runs) as u64;
    for i in 0..runs {
        let t0 = Instant::now();
        std::hint::black_box(astar.plan_cells(&grid, start, goal, &mut path)?.cost);
        ours_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        let t0 = Instant::now();
        std::hint::black_box(theirs.plan(s, t).map(|p| p.1));
        theirs_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        progress(2 * i as u64 + 2, total);
    }
    let cycle = crate::bench_map::map_plan_cycle(cycle_runs, &mut |done| {
        progress((2 * runs) as u64 + done, total)
    })?;
    Ok(PlanBenchReport {
        size,
        median_ms: median(&mut ours_ms),
        pathfinding_median_ms: median(&mut theirs_ms),
        runs,
        check,
        cycle_median_ms: cycle.total_ms,
        cycle_insert_median_ms: cycle.insert_ms,
        cycle_elevation_median_ms: cycle.elevation_ms,
        cycle_plan_median_ms: cycle.plan_ms,
        cycle_points: cycle.points,
    })
}
