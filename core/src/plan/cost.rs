//! The paper's edge cost (Eq. `R_edge`, "Path Evaluation"):
//! `R_edge = sqrt(l^2 + dz^2) * (1 + (1 - T_G) * w_trav)`, `l` the horizontal distance of
//! two 8-connected cells (`r` or `r sqrt 2`), `dz` their elevation difference, `T_G` the
//! mean of their traversabilities (clamped to [0, 1]). Obstacles: a cell whose height
//! differs from any known 8-neighbour's by more than the step limit (so a step blocks the
//! cells on both of its sides: one cell of margin), and unknown cells under
//! [`UnknownCells::Obstacle`]. Unknown elevation counts as `dz = 0`, unknown traversability
//! as the mean of the known ones ([`CostModel::prepare`], once per plan) or as
//! `unknown_traversability` ([`UnknownTraversability`]). Because `R_edge >= l`, the Euclidean distance is an
//! admissible heuristic.
//!
//! The planner, the brute-force check in the tests and the `pathfinding` comparison of
//! `runtime/cli/benches/plan.rs` (`cotrate::bench_plan`) all take their costs from here.

use super::{GridView, PlanConfig, UnknownCells, UnknownTraversability};
use crate::CoreError;

/// The 8 neighbour offsets `(dcol, drow)`.
const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Edge costs and obstacles of one [`PlanConfig`].
#[derive(Debug, Clone, Copy)]
pub struct CostModel {
    w_trav: f64,
    step_limit: f64,
    unknown: UnknownCells,
    unknown_from: UnknownTraversability,
    fixed_unknown_t: f64,
    /// The `T` unknown cells get, set by [`CostModel::prepare`].
    unknown_t: f64,
}

impl CostModel {
    pub fn new(cfg: &PlanConfig) -> Result<Self, CoreError> {
        cfg.validate()?;
        Ok(CostModel {
            w_trav: cfg.w_trav,
            step_limit: cfg.step_limit_m,
            unknown: cfg.unknown,
            unknown_from: cfg.unknown_traversability_from,
            fixed_unknown_t: cfg.unknown_traversability,
            unknown_t: cfg.unknown_traversability,
        })
    }

    /// Sets the `T` of unknown cells for plans on `grid` (the planner calls it before each
    /// plan; one pass over the layer, no allocation).
    pub fn prepare(&mut self, grid: &GridView) {
        self.unknown_t = match self.unknown_from {
            UnknownTraversability::Fixed => self.fixed_unknown_t,
            UnknownTraversability::MapMean => {
                let (mut sum, mut n) = (0.0f64, 0u64);
                for &t in grid.traversability.iter().filter(|t| t.is_finite()) {
                    sum += f64::from(t).clamp(0.0, 1.0);
                    n += 1;
                }
                if n == 0 {
                    self.fixed_unknown_t
                } else {
                    sum / n as f64
                }
            }
        };
    }

    /// The `T` unknown cells get (after [`CostModel::prepare`]).
    pub fn unknown_traversability(&self) -> f64 {
        self.unknown_t
    }

    /// The in-grid 8-neighbours of cell `i` (row-major index) with their horizontal
    /// distance in cells (1 or sqrt 2).
    pub fn neighbours(grid: &GridView, i: usize) -> impl Iterator<Item = (usize, f64)> {
        let (w, h) = (grid.width as i64, grid.height as i64);
        let (c, r) = ((i % grid.width) as i64, (i / grid.width) as i64);
        NEIGHBOURS.iter().filter_map(move |&(dc, dr)| {
            let (nc, nr) = (c + dc, r + dr);
            let inside = (0..w).contains(&nc) && (0..h).contains(&nr);
            let l = if dc != 0 && dr != 0 {
                std::f64::consts::SQRT_2
            } else {
                1.0
            };
            inside.then_some(((nr * w + nc) as usize, l))
        })
    }

    /// Whether the planner may not enter cell `i`.
    pub fn is_blocked(&self, grid: &GridView, i: usize) -> bool {
        let z = grid.elevation[i];
        if z.is_nan() {
            return self.unknown == UnknownCells::Obstacle;
        }
        Self::neighbours(grid, i).any(|(j, _)| {
            let dz = f64::from(grid.elevation[j] - z).abs();
            dz > self.step_limit // NaN neighbours compare false: no step to the unknown
        })
    }

    /// `T` of cell `i` for `T_G`.
    fn traversability(&self, grid: &GridView, i: usize) -> f64 {
        let t = grid.traversability[i];
        if t.is_nan() {
            self.unknown_t
        } else {
            f64::from(t).clamp(0.0, 1.0)
        }
    }

    /// `R_edge` from cell `a` to its neighbour `b` at `l_cells` cells horizontally (as
    /// [`CostModel::neighbours`] gives it); obstacles are not checked here.
    pub fn edge(&self, grid: &GridView, a: usize, b: usize, l_cells: f64) -> f64 {
        let l = l_cells * grid.resolution;
        let dz = f64::from(grid.elevation[b] - grid.elevation[a]);
        let dz = if dz.is_nan() { 0.0 } else { dz };
        let t_g = 0.5 * (self.traversability(grid, a) + self.traversability(grid, b));
        (l * l + dz * dz).sqrt() * (1.0 + (1.0 - t_g) * self.w_trav)
    }

    /// The admissible heuristic: horizontal Euclidean distance of two cells (m).
    pub fn heuristic(grid: &GridView, a: usize, b: usize) -> f64 {
        let (ca, cb) = (grid.cell(a), grid.cell(b));
        let dc = f64::from(ca[0]) - f64::from(cb[0]);
        let dr = f64::from(ca[1]) - f64::from(cb[1]);
        (dc * dc + dr * dr).sqrt() * grid.resolution
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_cost_is_the_papers_formula() {
        // 3 x 1 cells of 0.5 m: heights 0, 0.2, 1.0; traversability 1, 0.5, unknown.
        let (elev, trav) = ([0.0, 0.2, 1.0], [1.0, 0.5, f32::NAN]);
        let grid = GridView::new(3, 1, 0.5, [0.0, 0.0], &elev, &trav).unwrap();
        let cfg = PlanConfig {
            w_trav: 2.0,
            unknown_traversability: 0.25,
            unknown_traversability_from: UnknownTraversability::Fixed,
            ..PlanConfig::default()
        };
        let m = CostModel::new(&cfg).unwrap();
        let want = (0.25f64 + f64::from(0.2f32).powi(2)).sqrt() * (1.0 + (1.0 - 0.75) * 2.0);
        assert!((m.edge(&grid, 0, 1, 1.0) - want).abs() < 1e-9);
        let want = (0.25f64 + f64::from(0.8f32).powi(2)).sqrt() * (1.0 + (1.0 - 0.375) * 2.0);
        assert!((m.edge(&grid, 1, 2, 1.0) - want).abs() < 1e-6);
        // The 0.8 m step blocks both its sides, not the cell two away.
        assert_eq!(
            [0, 1, 2].map(|i| m.is_blocked(&grid, i)),
            [false, true, true]
        );
        assert_eq!(CostModel::neighbours(&grid, 0).count(), 1);
    }

    #[test]
    fn unknown_cells_cost_the_mean_of_the_known_ones() {
        let (elev, trav) = ([0.0; 4], [0.9, 0.7, f32::NAN, f32::NAN]);
        let grid = GridView::new(4, 1, 1.0, [0.0, 0.0], &elev, &trav).unwrap();
        let mut m = CostModel::new(&PlanConfig::default()).unwrap();
        m.prepare(&grid);
        assert!((m.unknown_traversability() - 0.8).abs() < 1e-6);
        // Unknown to unknown: T_G = 0.8, w_trav 1.
        assert!((m.edge(&grid, 2, 3, 1.0) - 1.2).abs() < 1e-6);
        // Nothing known yet: the fixed value.
        let none = [f32::NAN; 4];
        let blind = GridView::new(4, 1, 1.0, [0.0, 0.0], &elev, &none).unwrap();
        m.prepare(&blind);
        assert_eq!(m.unknown_traversability(), 0.5);
    }
}
