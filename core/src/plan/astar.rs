//! A* on the 2.5-D map (paper, "Path Evaluation": "A* search with a terrain-aware cost
//! function ... The heuristic uses Euclidean distance to ensure admissibility and optimal
//! paths with respect to the defined cost"). 8-connected, costs from [`CostModel`].
//!
//! [`AStar::new`] allocates the g-scores, parents, per-cell flags and the open set
//! ([`OpenSet`], an indexed heap with decrease-key) for one grid size; [`AStar::plan`]
//! resets them and allocates nothing (the path goes into the caller's buffer, which must
//! hold a grid's worth of cells: [`AStar::path_buffer`]). Obstacles are found lazily, when
//! a cell is first reached. The start cell may be an obstacle (the robot stands there);
//! a blocked goal other than the start is unreachable.
//!
//! ```
//! use cotrate_core::plan::{AStar, GridView, PlanConfig};
//! let (elev, trav) = (vec![0.0f32; 25], vec![1.0f32; 25]);
//! let grid = GridView::new(5, 5, 1.0, [0.0, 0.0], &elev, &trav).unwrap();
//! let mut astar = AStar::new(&PlanConfig::default(), 5, 5).unwrap();
//! let mut path = astar.path_buffer();
//! let plan = astar.plan(&grid, [0.5, 0.5], [4.5, 4.5], &mut path).unwrap();
//! assert_eq!(path.len(), 5); // the diagonal
//! assert!((plan.cost - 4.0 * 2f64.sqrt()).abs() < 1e-9);
//! ```

use super::heap::OpenSet;
use super::{Cell, CostModel, GridView, PlanConfig};
use crate::CoreError;

const CLOSED: u8 = 1;
const CHECKED: u8 = 2;
const BLOCKED: u8 = 4;
const NO_PARENT: u32 = u32::MAX;

/// What one plan found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStats {
    /// Sum of `R_edge` along the path.
    pub cost: f64,
    /// Cells taken off the open set.
    pub expanded: usize,
}

/// A* with preallocated state for one grid size.
#[derive(Debug, Clone)]
pub struct AStar {
    cost: CostModel,
    width: usize,
    height: usize,
    g: Vec<f64>,
    parent: Vec<u32>,
    flags: Vec<u8>,
    open: OpenSet,
}

impl AStar {
    /// State for `width x height` grids (fewer than 2^32 cells).
    pub fn new(cfg: &PlanConfig, width: usize, height: usize) -> Result<Self, CoreError> {
        let cells = width * height;
        if cells == 0 || cells >= NO_PARENT as usize {
            return Err(CoreError::Shape {
                what: "planner grid cells (0 < cells < 2^32)",
                expected: width.max(1) * height.max(1),
                got: cells,
            });
        }
        Ok(AStar {
            cost: CostModel::new(cfg)?,
            width,
            height,
            g: vec![f64::INFINITY; cells],
            parent: vec![NO_PARENT; cells],
            flags: vec![0; cells],
            open: OpenSet::new(cells),
        })
    }

    /// The cost model the planner uses.
    pub fn cost_model(&self) -> &CostModel {
        &self.cost
    }

    /// A path buffer large enough for any plan on this grid size.
    pub fn path_buffer(&self) -> Vec<Cell> {
        Vec::with_capacity(self.width * self.height)
    }

    /// Plans from `start` to `goal` (m, `odom`); `path` receives the cells start to goal.
    pub fn plan(
        &mut self,
        grid: &GridView,
        start: [f64; 2],
        goal: [f64; 2],
        path: &mut Vec<Cell>,
    ) -> Result<PlanStats, CoreError> {
        let outside = |what, p: [f64; 2]| CoreError::OutsideMap {
            what,
            x: p[0],
            y: p[1],
        };
        let s = grid.cell_of(start).ok_or(outside("start", start))?;
        let g = grid.cell_of(goal).ok_or(outside("goal", goal))?;
        self.plan_cells(grid, s, g, path)
    }

    /// Plans between two cells `[col, row]` of the grid.
    pub fn plan_cells(
        &mut self,
        grid: &GridView,
        start: Cell,
        goal: Cell,
        path: &mut Vec<Cell>,
    ) -> Result<PlanStats, CoreError> {
        if (grid.width, grid.height) != (self.width, self.height) {
            return Err(CoreError::Shape {
                what: "planner grid cells (width * height of AStar::new)",
                expected: self.width * self.height,
                got: grid.width * grid.height,
            });
        }
        if path.capacity() < self.width * self.height {
            return Err(CoreError::Shape {
                what: "path buffer capacity (AStar::path_buffer)",
                expected: self.width * self.height,
                got: path.capacity(),
            });
        }
        for (what, c) in [("start", start), ("goal", goal)] {
            if c[0] as usize >= self.width || c[1] as usize >= self.height {
                let [x, y] = grid.center_of(c);
                return Err(CoreError::OutsideMap { what, x, y });
            }
        }
        self.cost.prepare(grid);
        path.clear();
        let (s, t) = (grid.index(start), grid.index(goal));
        let expanded = self.search(grid, s, t);
        if self.g[t].is_infinite() {
            return Err(CoreError::Unreachable {
                start,
                goal,
                expanded,
            });
        }
        let mut at = t as u32;
        while at != NO_PARENT {
            path.push(grid.cell(at as usize));
            at = self.parent[at as usize];
        }
        path.reverse();
        Ok(PlanStats {
            cost: self.g[t],
            expanded,
        })
    }

    fn blocked(&mut self, grid: &GridView, i: usize) -> bool {
        if self.flags[i] & CHECKED == 0 {
            self.flags[i] |= CHECKED;
            if self.cost.is_blocked(grid, i) {
                self.flags[i] |= BLOCKED;
            }
        }
        self.flags[i] & BLOCKED != 0
    }

    /// Runs A* from `s` to `t`; returns the cells expanded. `g[t]` is finite iff reached.
    fn search(&mut self, grid: &GridView, s: usize, t: usize) -> usize {
        self.g.fill(f64::INFINITY);
        self.parent.fill(NO_PARENT);
        self.flags.fill(0);
        self.open.clear();
        if s != t && self.blocked(grid, t) {
            return 0;
        }
        self.g[s] = 0.0;
        self.open
            .push_or_decrease(s as u32, CostModel::heuristic(grid, s, t));
        let mut expanded = 0;
        while let Some(u) = self.open.pop() {
            let u = u as usize;
            expanded += 1;
            if u == t {
                break;
            }
            self.flags[u] |= CLOSED;
            for (v, l) in CostModel::neighbours(grid, u) {
                if self.flags[v] & CLOSED != 0 || self.blocked(grid, v) {
                    continue;
                }
                let g = self.g[u] + self.cost.edge(grid, u, v, l);
                if g < self.g[v] {
                    self.g[v] = g;
                    self.parent[v] = u as u32;
                    self.open
                        .push_or_decrease(v as u32, g + CostModel::heuristic(grid, v, t));
                }
            }
        }
        expanded
    }
}
