//! The 2.5-D elevation map `M_e` (paper, "Traversability-Aware Navigation": "we reduce
//! `M_p` to a 2.5D elevation map by projecting voxels between the ground plane, estimated
//! via RANSAC, and a maximum height `h_max`").
//!
//! Three layers over the voxel map's `n x n` window, as grid_map has them: `elevation`
//! (m, `odom` z of the highest occupied voxel centre in the band), `traversability`
//! (the voxels' averages in the band, weighted by their update counts) and `count` (hits in
//! the band: the confidence). Unknown cells are NaN in the two float layers and 0 in
//! `count`. The band is `[-(ransac_threshold_m + resolution_m), h_max_m]` above the ground
//! plane (the ground's own voxels sit up to a voxel below the fitted plane).
//!
//! Frame and indexing: `odom`, row-major `layer[row * n + col]`, `col` along +x and `row`
//! along +y from the window's minimum corner [`ElevationMap::origin_m`]; cell `(col, row)`
//! is centred at `origin_m + ((col + 0.5) r, (row + 0.5) r)`. (grid_map's index 0 is at the
//! maximum corner: an adapter flips both axes.) The ground plane is fitted on the lowest
//! occupied voxel of every column. [`ElevationMap::update`] allocates nothing.

use super::{GroundPlane, MapConfig, Plane, VoxelMap};
use crate::plan::GridView;
use crate::CoreError;

/// The 2.5-D map and the ground plane it was cut at.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ElevationMap {
    n: usize,
    resolution: f64,
    h_max: f64,
    below: f64,
    origin: [i64; 2],
    elevation: Vec<f32>,
    traversability: Vec<f32>,
    count: Vec<u32>,
    /// Ground candidates of one update (capacity `n * n`, never grown).
    candidates: Vec<[f64; 3]>,
    ground: GroundPlane,
    plane: Option<Plane>,
}

impl ElevationMap {
    /// Allocates the layers for the window of a [`VoxelMap`] made with the same `cfg`.
    pub fn new(cfg: &MapConfig) -> Result<Self, CoreError> {
        let ground = GroundPlane::new(cfg)?;
        let n = cfg.cells_xy();
        Ok(ElevationMap {
            n,
            resolution: cfg.resolution_m,
            h_max: cfg.h_max_m,
            below: cfg.ransac_threshold_m + cfg.resolution_m,
            origin: [-(n as i64) / 2; 2],
            elevation: vec![f32::NAN; n * n],
            traversability: vec![f32::NAN; n * n],
            count: vec![0; n * n],
            candidates: Vec::with_capacity(n * n),
            ground,
            plane: None,
        })
    }

    /// Cells per side.
    pub fn cells(&self) -> usize {
        self.n
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// `odom` position of the window's minimum corner (m).
    pub fn origin_m(&self) -> [f64; 2] {
        self.origin.map(|i| i as f64 * self.resolution)
    }

    /// `odom` z of the highest occupied voxel centre in the band (NaN unknown).
    pub fn elevation(&self) -> &[f32] {
        &self.elevation
    }

    /// Mean voxel traversability in the band (NaN unknown or never seen by the camera).
    pub fn traversability(&self) -> &[f32] {
        &self.traversability
    }

    /// Hits in the band (0 unknown).
    pub fn count(&self) -> &[u32] {
        &self.count
    }

    /// The ground plane of the last successful update.
    pub fn plane(&self) -> Option<Plane> {
        self.plane
    }

    /// The planner's view of the layers.
    pub fn grid(&self) -> GridView<'_> {
        GridView {
            width: self.n,
            height: self.n,
            resolution: self.resolution,
            origin: self.origin_m(),
            elevation: &self.elevation,
            traversability: &self.traversability,
        }
    }

    /// Re-cuts the layers from `voxels`: fits the ground, then fills every column. On error
    /// (a voxel map of another shape, too little ground) the layers stay as they were.
    pub fn update(&mut self, voxels: &VoxelMap) -> Result<Plane, CoreError> {
        if voxels.cells_xy() != self.n || voxels.resolution() != self.resolution {
            return Err(CoreError::Shape {
                what: "voxel map cells per side (same [map] config)",
                expected: self.n,
                got: voxels.cells_xy(),
            });
        }
        let [ox, oy, oz] = voxels.origin();
        let r = self.resolution;
        let centre = |col: usize, row: usize, k: usize| {
            [
                (ox + col as i64) as f64 * r + 0.5 * r,
                (oy + row as i64) as f64 * r + 0.5 * r,
                (oz + k as i64) as f64 * r + 0.5 * r,
            ]
        };
        self.candidates.clear();
        for row in 0..self.n {
            for col in 0..self.n {
                if let Some(k) = voxels.column(col, row).position(|v| v.hits > 0) {
                    self.candidates.push(centre(col, row, k));
                }
            }
        }
        let plane = self.ground.fit(&self.candidates)?;
        for row in 0..self.n {
            for col in 0..self.n {
                let (mut top, mut hits) = (f64::NAN, 0u32);
                let (mut trav_sum, mut trav_n) = (0.0f64, 0u64);
                for (k, v) in voxels.column(col, row).enumerate() {
                    let c = centre(col, row, k);
                    let h = plane.height_of(c);
                    if v.hits == 0 || h < -self.below || h > self.h_max {
                        continue;
                    }
                    top = c[2];
                    hits = hits.saturating_add(v.hits);
                    trav_sum += f64::from(v.trav) * f64::from(v.trav_updates);
                    trav_n += u64::from(v.trav_updates);
                }
                let i = row * self.n + col;
                self.elevation[i] = top as f32;
                self.traversability[i] = if trav_n > 0 {
                    (trav_sum / trav_n as f64) as f32
                } else {
                    f32::NAN
                };
                self.count[i] = hits;
            }
        }
        self.origin = [ox, oy];
        self.plane = Some(plane);
        Ok(plane)
    }
}
