//! `[plan]` settings of a robot profile (paper, "Path Evaluation"): the traversability
//! weight `w_trav` of the edge cost, the step limit above which a cell is an obstacle, and
//! the policy for cells the map has not seen. Every field has a default; unknown keys are
//! rejected.

use serde::{Deserialize, Serialize};

use crate::CoreError;

/// What the planner does with a cell of unknown elevation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum UnknownCells {
    /// Free at geometry-only cost (flat, `dz = 0`) with `unknown_traversability` as its
    /// `T`: the robot may plan into what it has not mapped yet (the default; the paper's
    /// goals lie beyond the mapped area at the start).
    #[default]
    Traversable,
    /// Never entered.
    Obstacle,
}

/// Where the `T` of a cell without a traversability comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum UnknownTraversability {
    /// The mean `T` of the grid's cells that have one, taken once per plan
    /// (`unknown_traversability` while none has): an unseen cell costs what a seen one costs
    /// on average, neither a lure nor a wall, whatever the scale of the predictions (a head
    /// that predicts 0.9-1.0 everywhere would otherwise make every unseen cell five times
    /// dearer than a seen one at `w_trav = 8` and its paths hug the mapped area).
    #[default]
    MapMean,
    /// `unknown_traversability` as given.
    Fixed,
}

/// Planner parameters; checked by [`PlanConfig::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanConfig {
    /// `w_trav` of `R_edge = sqrt(l^2 + dz^2) (1 + (1 - T_G) w_trav)`; 0 = the Euclidean
    /// (geometry-only) planner. Paper: "a tunable weight"; default 1 (a `T = 0` cell costs
    /// twice its length).
    pub w_trav: f64,
    /// A cell whose height differs from a known 8-neighbour's by more than this is an
    /// obstacle (m). Default 0.3 m (a kerb Spot climbs, a Husky marginally).
    pub step_limit_m: f64,
    /// Cells of unknown elevation.
    pub unknown: UnknownCells,
    /// `T` of a cell whose traversability is unknown (unmapped, or mapped but never seen
    /// by the camera), in [0, 1], under `unknown_traversability_from = "fixed"` or while
    /// no cell has a `T`. Default 0.5.
    pub unknown_traversability: f64,
    /// `"map-mean"` (default) or `"fixed"`: see [`UnknownTraversability`].
    pub unknown_traversability_from: UnknownTraversability,
}

impl Default for PlanConfig {
    fn default() -> Self {
        PlanConfig {
            w_trav: 1.0,
            step_limit_m: 0.3,
            unknown: UnknownCells::Traversable,
            unknown_traversability: 0.5,
            unknown_traversability_from: UnknownTraversability::MapMean,
        }
    }
}

impl PlanConfig {
    /// Checks every field; the error names the first bad one (`plan.<field>`).
    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = CoreError::invalid::<()>;
        if !(self.w_trav.is_finite() && self.w_trav >= 0.0) {
            return bad("plan.w_trav", "must be finite and >= 0");
        }
        if !(self.step_limit_m.is_finite() && self.step_limit_m > 0.0) {
            return bad("plan.step_limit_m", "must be finite and > 0");
        }
        if !(0.0..=1.0).contains(&self.unknown_traversability) {
            return bad("plan.unknown_traversability", "must lie in [0, 1]");
        }
        Ok(())
    }
}
