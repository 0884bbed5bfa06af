//! Planning (paper, "Traversability-Aware Navigation", "Path Evaluation"; DESIGN.md
//! "Planning"): A* over the 2.5-D map ([`GridView`], from [`crate::map::ElevationMap`])
//! with the paper's edge cost `sqrt(l^2 + dz^2) (1 + (1 - T_G) w_trav)` ([`CostModel`]),
//! 8-connected, Euclidean heuristic, step-limit obstacles, preallocated search state
//! ([`AStar`]). Settings: [`PlanConfig`] (the profile's `[plan]`).

mod astar;
mod config;
mod cost;
mod grid;
mod heap;

pub use astar::{AStar, PlanStats};
pub use config::{PlanConfig, UnknownCells, UnknownTraversability};
pub use cost::CostModel;
pub use grid::{Cell, GridView};
