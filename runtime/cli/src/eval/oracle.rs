//! The `oracle` method: traversability images rendered from the simulator's
//! ground-truth label image (`/gt/terrain_label`, terrain id per pixel) and the effort table,
//! the upper bound a learned method can reach with this map and planner.
//!
//! The `label-oracle` method renders the same label image with each terrain's mean
//! self-supervised label `T_V` on the training world ([`Oracle::from_labels`]) in place of
//! `1 - u`: the paths a head that reproduced its labels exactly would give, so a method's
//! shortfall splits into what the labels lose and what the head loses.
//!
//! `T = 1 - u` (`u` the table's min-max effort in [0, 1]: the easiest terrain 1, the hardest 0), obstacle pixels 0, sky pixels
//! NaN (not predicted). With it the edge cost `sqrt(l^2 + dz^2) (1 + (1 - T) w_trav)` is, on
//! flat ground, `ds (1 + w_trav u)`: the planner minimises `length + w_trav U` on the map,
//! while `euclidean` minimises the length alone.

use std::collections::BTreeMap;

use cotrate_core::CoreError;

use super::truth::{GroundTruth, OBSTACLE_ID};
use super::{PredictionBuffer, TravSource};
use cotrate_runtime::RuntimeError;

/// Label id -> traversability.
#[derive(Debug, Clone)]
pub struct Oracle {
    table: [f32; 256],
}

impl Oracle {
    pub fn new(gt: &GroundTruth) -> Self {
        Self::painted(gt, |id| 1.0 - gt.effort_of(id))
    }

    /// Each terrain's `T` from `labels` (terrain name -> mean label); a terrain without a
    /// finite label is NaN (not predicted: the map's other cells stand in for it).
    pub fn from_labels(gt: &GroundTruth, labels: &BTreeMap<String, f64>) -> Self {
        Self::painted(gt, |id| {
            let name = gt.names.get(id as usize).map(String::as_str).unwrap_or("");
            labels.get(name).copied().unwrap_or(f64::NAN)
        })
    }

    /// Every terrain of `gt` at `t_of(id)` clamped to [0, 1] (NaN stays NaN: not
    /// predicted), obstacles at 0.
    fn painted(gt: &GroundTruth, t_of: impl Fn(u8) -> f64) -> Self {
        let mut table = [f32::NAN; 256];
        for id in gt.terrain_ids() {
            table[id as usize] = t_of(id).clamp(0.0, 1.0) as f32;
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
    ) -> Result<bool, RuntimeError> {
        let Some(label) = label else {
            return Ok(false);
        };
        if label.len() != width * height || rgb.len() != 3 * width * height {
            return Err(CoreError::Shape {
                what: "oracle label image (width * height, rgb8 beside it)",
                expected: width * height,
                got: label.len(),
            }
            .into());
        }
        let data = out.reset(width, height)?;
        for (t, &id) in data.iter_mut().zip(label) {
            *t = self.table[id as usize];
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Terrains 0 ("asphalt", u 0) and 1 ("sand", u 1) and 2 ("grass", u 0.4).
    fn truth() -> GroundTruth {
        let mut effort = vec![f64::NAN; 256];
        let mut names = vec![String::new(); 256];
        for (id, (name, u)) in [("asphalt", 0.0), ("sand", 1.0), ("grass", 0.4)]
            .into_iter()
            .enumerate()
        {
            effort[id] = u;
            names[id] = name.to_string();
        }
        GroundTruth {
            origin: [0.0, 0.0],
            resolution: 1.0,
            width: 3,
            height: 1,
            terrain: vec![0, 1, 2],
            names,
            effort,
            goals: Vec::new(),
        }
    }

    #[test]
    fn the_label_oracle_paints_each_terrain_with_its_mean_label() {
        let gt = truth();
        let labels: BTreeMap<String, f64> = [("asphalt", 0.9), ("sand", 1.7), ("grass", f64::NAN)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        let o = Oracle::from_labels(&gt, &labels);
        assert_eq!(o.of(0), 0.9);
        assert_eq!(o.of(1), 1.0, "clamped to [0, 1]");
        assert!(o.of(2).is_nan(), "no finite label: not predicted");
        assert_eq!(o.of(OBSTACLE_ID), 0.0);
        let truth = Oracle::new(&gt);
        assert_eq!((truth.of(0), truth.of(1)), (1.0, 0.0));
        assert!((truth.of(2) - 0.6).abs() < 1e-6);
    }
}
