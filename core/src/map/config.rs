//! `[map]` settings of a robot profile (paper, "Traversability-Aware Navigation"): the
//! extent and resolution of the robot-centred voxel grid, the height band `h_max` of the
//! 2.5-D map, the seeded, bounded RANSAC of the ground plane, the age limit of the camera
//! prediction a LiDAR point may take its traversability from, and the per-cloud point budget.
//!
//! Every field has a default, so `[map]` may be empty; unknown keys are rejected.

use serde::{Deserialize, Serialize};

use crate::CoreError;

/// Mapping parameters; [`MapConfig::validate`] once, then plain values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// Side of the square, robot-centred map in x and y (m). Default 40 m: the paper's
    /// test environments are a few tens of metres across and the OS0-128 sees ~35 m.
    pub extent_xy_m: f64,
    /// Height of the voxel grid, centred on the robot (m). Default 6 m.
    pub extent_z_m: f64,
    /// Voxel edge = 2.5-D cell edge (m). Default 0.2 m (200 x 200 x 30 voxels, 14 MB).
    pub resolution_m: f64,
    /// Voxels up to this height above the ground plane enter the 2.5-D map (m). Paper:
    /// `h_max`, 1 m.
    pub h_max_m: f64,
    /// RANSAC hypotheses per ground-plane fit (bounded cost). Default 100.
    pub ransac_iterations: u32,
    /// RANSAC inlier distance, vertical (m). Default 0.1 m.
    pub ransac_threshold_m: f64,
    /// RANSAC seed: the same map gives the same plane on every machine. Default 0.
    pub ransac_seed: u64,
    /// Planes steeper than this are not ground (deg). Default 30 deg.
    pub ground_max_tilt_deg: f64,
    /// A LiDAR point takes the traversability of the closest camera prediction only if that
    /// prediction is at most this far from the cloud in time (s); otherwise geometry only.
    /// Default 0.5 s (five frames at the paper's 10 Hz camera).
    pub max_prediction_age_s: f64,
    /// A LiDAR point takes a camera traversability only if it lies within this distance of
    /// the camera (m); farther points give geometry only, and their cells keep what nearer
    /// views gave them. Default none (the paper projects every point). Why a limit: a patch
    /// far away covers metres of ground at a grazing angle, a mix of terrains the head never
    /// saw labelled (footprints are labelled a few metres ahead), and its prediction is
    /// biased (BENCHMARKS.md, "Map and plan", "Traversability range").
    pub max_traversability_range_m: Option<f64>,
    /// Points of one cloud beyond this many are dropped and counted (bounded cost per cloud).
    /// Default 131 072: one full OS0-128 scan (128 x 1024).
    pub max_points_per_cloud: usize,
    /// The recursive moving average of a voxel's traversability weighs a new sample by
    /// `1 / min(n, average_window)` (n = the voxel's update count): a plain mean for the
    /// first `average_window` samples, then an exponential average that follows change.
    /// Default 20.
    pub average_window: u32,
}

impl Default for MapConfig {
    fn default() -> Self {
        MapConfig {
            extent_xy_m: 40.0,
            extent_z_m: 6.0,
            resolution_m: 0.2,
            h_max_m: 1.0,
            ransac_iterations: 100,
            ransac_threshold_m: 0.1,
            ransac_seed: 0,
            ground_max_tilt_deg: 30.0,
            max_prediction_age_s: 0.5,
            max_traversability_range_m: None,
            max_points_per_cloud: 128 * 1024,
            average_window: 20,
        }
    }
}

/// Voxels per axis above which a map is refused (2^26 voxels = 800 MB is not a robot map).
const MAX_VOXELS: f64 = (1u64 << 26) as f64;

impl MapConfig {
    /// Voxels along x and y (even, at least 2).
    pub fn cells_xy(&self) -> usize {
        (((self.extent_xy_m / self.resolution_m) / 2.0).round() as usize * 2).max(2)
    }

    /// Voxels along z (even, at least 2).
    pub fn cells_z(&self) -> usize {
        (((self.extent_z_m / self.resolution_m) / 2.0).round() as usize * 2).max(2)
    }

    /// Checks every field; the error names the first bad one (`map.<field>`).
    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = CoreError::invalid::<()>;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.resolution_m) {
            return bad("map.resolution_m", "must be finite and > 0");
        }
        if !positive(self.extent_xy_m) || self.extent_xy_m < 2.0 * self.resolution_m {
            return bad("map.extent_xy_m", "must be finite and >= 2 x resolution_m");
        }
        if !positive(self.extent_z_m) || self.extent_z_m < 2.0 * self.resolution_m {
            return bad("map.extent_z_m", "must be finite and >= 2 x resolution_m");
        }
        let voxels =
            (self.extent_xy_m / self.resolution_m).powi(2) * self.extent_z_m / self.resolution_m;
        if voxels > MAX_VOXELS {
            return bad(
                "map.resolution_m",
                "more than 2^26 voxels: coarser or smaller",
            );
        }
        if !positive(self.h_max_m) {
            return bad("map.h_max_m", "must be finite and > 0");
        }
        if self.ransac_iterations == 0 {
            return bad("map.ransac_iterations", "must be > 0");
        }
        if !positive(self.ransac_threshold_m) {
            return bad("map.ransac_threshold_m", "must be finite and > 0");
        }
        if !(self.ground_max_tilt_deg.is_finite()
            && self.ground_max_tilt_deg > 0.0
            && self.ground_max_tilt_deg < 90.0)
        {
            return bad("map.ground_max_tilt_deg", "must lie in (0, 90)");
        }
        if !(self.max_prediction_age_s.is_finite() && self.max_prediction_age_s >= 0.0) {
            return bad("map.max_prediction_age_s", "must be finite and >= 0");
        }
        if let Some(r) = self.max_traversability_range_m {
            if !positive(r) {
                return bad("map.max_traversability_range_m", "must be finite and > 0");
            }
        }
        if self.max_points_per_cloud == 0 {
            return bad("map.max_points_per_cloud", "must be > 0");
        }
        if self.average_window == 0 {
            return bad("map.average_window", "must be > 0");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_sized_as_documented() {
        let c = MapConfig::default();
        c.validate().unwrap();
        assert_eq!((c.cells_xy(), c.cells_z()), (200, 30));
    }

    #[test]
    fn bad_values_name_their_field() {
        let field = |c: MapConfig| match c.validate() {
            Err(CoreError::InvalidProfile { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let d = MapConfig::default;
        assert_eq!(
            field(MapConfig {
                resolution_m: 0.0,
                ..d()
            }),
            "map.resolution_m"
        );
        assert_eq!(
            field(MapConfig {
                resolution_m: 0.001,
                ..d()
            }),
            "map.resolution_m"
        );
        assert_eq!(
            field(MapConfig {
                h_max_m: f64::NAN,
                ..d()
            }),
            "map.h_max_m"
        );
        assert_eq!(
            field(MapConfig {
                ground_max_tilt_deg: 90.0,
                ..d()
            }),
            "map.ground_max_tilt_deg"
        );
        assert_eq!(
            field(MapConfig {
                max_points_per_cloud: 0,
                ..d()
            }),
            "map.max_points_per_cloud"
        );
    }
}
