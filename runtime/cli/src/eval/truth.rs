//! The ground truth a navigation evaluation scores against (paper, "Experimental Settings":
//! "terrain-specific effort signals" and "manually annotated grid maps"): the simulator's
//! `/gt/terrain_grid` (terrain id per 0.1 m cell of `world`), `/gt/effort_table` (normalised
//! effort `u` per terrain id) and `/gt/goals` (start, goal, start, goal, ...).
//!
//! Frames: the simulator's `odom` coincides with `world` at t = 0 and then drifts with the
//! odometry, so a map built in `odom` is scored in `world` as it is (the drift of a few
//! minutes' drive is centimetres to decimetres, below the 0.2 m map cell).

use cotrate_adapters::ros2_msgs::{PoseArray, TerrainEffortTable, TerrainGrid};

use cotrate_runtime::RuntimeError;

/// Terrain id of rocks, walls and curb faces in the terrain grid and label images.
pub const OBSTACLE_ID: u8 = 254;
/// Label of image pixels that see no ground.
pub const SKY_ID: u8 = 255;

/// One environment's ground truth.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    pub origin: [f64; 2],
    pub resolution: f64,
    pub width: usize,
    pub height: usize,
    /// Terrain id per cell, row-major (`row` along +y).
    pub terrain: Vec<u8>,
    /// Terrain names by id.
    pub names: Vec<String>,
    /// Normalised effort `u` in [0, 1] (min-max over the robot's terrains) by id (NaN for ids the table does not give).
    pub effort: Vec<f64>,
    /// Start/goal pairs (m, `world`).
    pub goals: Vec<([f64; 2], [f64; 2])>,
}

fn bad(reason: String) -> RuntimeError {
    RuntimeError::Eval { reason }
}

impl GroundTruth {
    /// From the three decoded ground-truth messages.
    pub fn new(
        grid: &TerrainGrid,
        table: &TerrainEffortTable,
        goals: &PoseArray,
    ) -> Result<Self, RuntimeError> {
        let (w, h) = (grid.width as usize, grid.height as usize);
        if w == 0 || h == 0 || grid.data.len() != w * h {
            return Err(bad(format!(
                "/gt/terrain_grid: {} cells for {w} x {h}",
                grid.data.len()
            )));
        }
        let resolution = f64::from(grid.resolution);
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(bad(format!("/gt/terrain_grid: resolution {resolution}")));
        }
        if table.ids.len() != table.effort.len() {
            return Err(bad(format!(
                "/gt/effort_table: {} ids, {} efforts",
                table.ids.len(),
                table.effort.len()
            )));
        }
        let mut effort = vec![f64::NAN; 256];
        let mut names = vec![String::new(); 256];
        for (k, (&id, &u)) in table.ids.iter().zip(&table.effort).enumerate() {
            effort[id as usize] = u;
            names[id as usize] = table.names.get(k).cloned().unwrap_or_default();
        }
        if goals.poses.len() < 2 || !goals.poses.len().is_multiple_of(2) {
            return Err(bad(format!(
                "/gt/goals: {} poses, want start/goal pairs",
                goals.poses.len()
            )));
        }
        let goals = goals
            .poses
            .chunks_exact(2)
            .map(|p| {
                (
                    [p[0].position.x, p[0].position.y],
                    [p[1].position.x, p[1].position.y],
                )
            })
            .collect();
        Ok(GroundTruth {
            origin: [grid.origin.x, grid.origin.y],
            resolution,
            width: w,
            height: h,
            terrain: grid.data.clone(),
            names,
            effort,
            goals,
        })
    }

    /// Terrain id at `p` (m, `world`), `None` outside the grid.
    pub fn terrain_at(&self, p: [f64; 2]) -> Option<u8> {
        let col = ((p[0] - self.origin[0]) / self.resolution).floor();
        let row = ((p[1] - self.origin[1]) / self.resolution).floor();
        let inside =
            (0.0..self.width as f64).contains(&col) && (0.0..self.height as f64).contains(&row);
        inside.then(|| self.terrain[row as usize * self.width + col as usize])
    }

    /// Normalised effort of terrain `id` (NaN: not a terrain).
    pub fn effort_of(&self, id: u8) -> f64 {
        self.effort[id as usize]
    }

    /// Ids the effort table gives, ascending.
    pub fn terrain_ids(&self) -> impl Iterator<Item = u8> + '_ {
        (0..=255u8).filter(|&i| self.effort[i as usize].is_finite())
    }
}
