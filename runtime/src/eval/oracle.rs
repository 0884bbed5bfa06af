//! The `oracle` method (issue 10): traversability images rendered from the simulator's
//! ground-truth label image (`/gt/terrain_label`, terrain id per pixel) and the effort table,
//! the upper bound a learned method can reach with this map and planner.
//!
//! `T = (u_max - u) / (u_max - u_min)` over the table's terrains (the easiest terrain 1,
//! the hardest 0), obstacle pixels 0, sky pixels NaN (not predicted).

use cotrate_core::CoreError;

use super::truth::{GroundTruth, OBSTACLE_ID};
use super::{PredictionBuffer, TravSource};

/// Label id -> traversability.
#[derive(Debug, Clone)]
pub struct Oracle {
    table: [f32; 256],
}

impl Oracle {
    pub fn new(gt: &GroundTruth) -> Self {
        let efforts: Vec<f64> = gt.terrain_ids().map(|i| gt.effort_of(i)).collect();
        let lo = efforts.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = efforts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let span = (hi - lo).max(1e-9);
        let mut table = [f32::NAN; 256];
        for id in gt.terrain_ids() {
            table[id as usize] = ((hi - gt.effort_of(id)) / span) as f32;
        }
        table[OBSTACLE_ID as usize] = 0.0;
        Oracle { table }
    }

    /// Traversability of label `id`.
    pub fn of(&self, id: u8) -> f32 {
        self.table[id as usize]
    }
}

impl TravSource for Oracle {
    fn predict(
        &mut self,
        _stamp: f64,
        rgb: &[u8],
        width: usize,
        height: usize,
        label: Option<&[u8]>,
        out: &mut PredictionBuffer,
    ) -> Result<bool, CoreError> {
        let Some(label) = label else {
            return Ok(false);
        };
        if label.len() != width * height || rgb.len() != 3 * width * height {
            return Err(CoreError::Shape {
                what: "oracle label image (width * height, rgb8 beside it)",
                expected: width * height,
                got: label.len(),
            });
        }
        let data = out.reset(width, height)?;
        for (t, &id) in data.iter_mut().zip(label) {
            *t = self.table[id as usize];
        }
        Ok(true)
    }
}
