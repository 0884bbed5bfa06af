//! The 3-D voxel map `M_p` (paper, "Traversability-Aware Navigation": point-wise scores "are
//! aggregated into a 3D voxel map using LiDAR odometry, where voxel-wise traversability
//! scores are updated over time using a recursive moving average").
//!
//! A robot-centred cube of `n x n x nz` voxels allocated once in [`VoxelMap::new`]. World
//! voxel `(i, j, k) = floor(p / resolution)` (`p` in `odom`) lives in slot
//! `(i mod n, j mod n, k mod nz)`: when the robot moves, [`VoxelMap::scroll_to`] only moves
//! the window's origin and clears the slabs of voxels that left it (ring indexing: memory
//! re-used, nothing allocated, cost at most one full clear), so a voxel re-entering later
//! starts empty. [`VoxelMap::insert`] takes at most `max_points_per_cloud` points of a cloud
//! and counts what it drops: beyond the budget, not finite, outside the window.
//!
//! ```
//! use cotrate_core::map::{MapConfig, PointTraversability, VoxelMap};
//! use nalgebra::Isometry3;
//! let mut map = VoxelMap::new(&MapConfig::default()).unwrap();
//! map.scroll_to([0.0, 0.0, 0.0]);
//! let stats = map.insert(&Isometry3::identity(), &[[1.0, 2.0, 0.1], [f32::NAN, 0.0, 0.0]],
//!     &PointTraversability::geometry_only());
//! assert_eq!((stats.inserted, stats.non_finite), (1, 1));
//! assert_eq!(map.voxel_at([1.05, 2.05, 0.15]).unwrap().hits, 1);
//! ```

use nalgebra::{Isometry3, Point3};

use super::{MapConfig, PointTraversability};
use crate::CoreError;

/// One voxel: hits of any point, and the recursive moving average of the traversability of
/// the points that had one, with its own update count.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Voxel {
    pub hits: u32,
    /// Meaningful when `trav_updates > 0`.
    pub trav: f32,
    pub trav_updates: u32,
}

/// What one [`VoxelMap::insert`] did with its cloud.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct InsertStats {
    pub inserted: usize,
    /// Of `inserted`, the points that also updated a traversability average.
    pub with_trav: usize,
    pub non_finite: usize,
    pub outside: usize,
    /// Points beyond `max_points_per_cloud`.
    pub over_budget: usize,
}

/// The robot-centred scrolling voxel grid.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct VoxelMap {
    n: usize,
    nz: usize,
    resolution: f64,
    /// World voxel index of the window's minimum corner.
    origin: [i64; 3],
    voxels: Vec<Voxel>,
    max_points: usize,
    average_window: u32,
    totals: InsertStats,
}

impl VoxelMap {
    /// Allocates the whole grid (`cells_xy^2 * cells_z` voxels), centred on the `odom` origin.
    pub fn new(cfg: &MapConfig) -> Result<Self, CoreError> {
        cfg.validate()?;
        let (n, nz) = (cfg.cells_xy(), cfg.cells_z());
        Ok(VoxelMap {
            n,
            nz,
            resolution: cfg.resolution_m,
            origin: [-(n as i64) / 2, -(n as i64) / 2, -(nz as i64) / 2],
            voxels: vec![Voxel::default(); n * n * nz],
            max_points: cfg.max_points_per_cloud,
            average_window: cfg.average_window,
            totals: InsertStats::default(),
        })
    }

    /// Voxels along x and y.
    pub fn cells_xy(&self) -> usize {
        self.n
    }

    /// Voxels along z.
    pub fn cells_z(&self) -> usize {
        self.nz
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// World voxel index of the window's minimum corner (`odom` position
    /// `origin * resolution`).
    pub fn origin(&self) -> [i64; 3] {
        self.origin
    }

    /// Every insert's counts, summed.
    pub fn totals(&self) -> InsertStats {
        self.totals
    }

    /// Centres the window on `center` (m, `odom`): voxels that leave it are cleared, the
    /// others keep their data. Centres not finite or farther than `1e9` m are ignored.
    pub fn scroll_to(&mut self, center: [f64; 3]) {
        if !center.iter().all(|c| c.abs() < 1e9) {
            return;
        }
        let dims = [self.n, self.n, self.nz];
        for axis in 0..3 {
            let half = (dims[axis] / 2) as i64;
            let target = (center[axis] / self.resolution).floor() as i64 - half;
            self.shift_axis(axis, target);
        }
    }

    /// Moves the window's origin along one axis to `target`, clearing the slabs that left.
    fn shift_axis(&mut self, axis: usize, target: i64) {
        let old = self.origin[axis];
        let len = [self.n, self.n, self.nz][axis] as i64;
        let moved = (target - old).unsigned_abs();
        if moved >= len as u64 {
            self.voxels.fill(Voxel::default());
        } else {
            // The indices that leave: [old, target) moving up, [target + len, old + len) down.
            let (from, to) = if target > old {
                (old, target)
            } else {
                (target + len, old + len)
            };
            for index in from..to {
                self.clear_slab(axis, index.rem_euclid(len) as usize);
            }
        }
        self.origin[axis] = target;
    }

    /// Clears every voxel whose slot along `axis` is `slot`.
    fn clear_slab(&mut self, axis: usize, slot: usize) {
        let (n, nz) = (self.n, self.nz);
        match axis {
            // Layout: ((x * n) + y) * nz + z, so an x-slab is contiguous.
            0 => self.voxels[slot * n * nz..(slot + 1) * n * nz].fill(Voxel::default()),
            1 => {
                for x in 0..n {
                    let start = (x * n + slot) * nz;
                    self.voxels[start..start + nz].fill(Voxel::default());
                }
            }
            _ => {
                for column in self.voxels.chunks_exact_mut(nz) {
                    column[slot] = Voxel::default();
                }
            }
        }
    }

    /// Slot of a world voxel index, if the window holds it.
    fn slot(&self, index: [i64; 3]) -> Option<usize> {
        let dims = [self.n as i64, self.n as i64, self.nz as i64];
        let mut s = [0usize; 3];
        for a in 0..3 {
            let rel = index[a].checked_sub(self.origin[a])?;
            if !(0..dims[a]).contains(&rel) {
                return None;
            }
            s[a] = index[a].rem_euclid(dims[a]) as usize;
        }
        Some((s[0] * self.n + s[1]) * self.nz + s[2])
    }

    /// World voxel index of a point in `odom`.
    pub fn index_of(&self, p: [f64; 3]) -> [i64; 3] {
        p.map(|c| (c / self.resolution).floor() as i64)
    }

    /// The voxel holding a point in `odom`, if the window holds it.
    pub fn voxel_at(&self, p: [f64; 3]) -> Option<&Voxel> {
        if !p.iter().all(|c| c.is_finite()) {
            return None;
        }
        self.voxel(self.index_of(p))
    }

    /// The voxel of a world voxel index, if the window holds it.
    pub fn voxel(&self, index: [i64; 3]) -> Option<&Voxel> {
        self.slot(index).map(|s| &self.voxels[s])
    }

    /// The `nz` voxels of window column `(col, row)` (offsets from the origin along x and y),
    /// bottom to top: element `k` is world voxel `origin + (col, row, k)`.
    pub fn column(&self, col: usize, row: usize) -> impl Iterator<Item = &Voxel> + '_ {
        let (n, nz) = (self.n as i64, self.nz as i64);
        let x = (self.origin[0] + col as i64).rem_euclid(n) as usize;
        let y = (self.origin[1] + row as i64).rem_euclid(n) as usize;
        let z0 = self.origin[2];
        let start = (x * self.n + y) * self.nz;
        let column = &self.voxels[start..start + self.nz];
        (0..nz).map(move |k| &column[(z0 + k).rem_euclid(nz) as usize])
    }

    /// Adds one cloud given in the sensor frame, `odom_from_sensor` the pose at its stamp;
    /// each point takes its traversability from `trav` when it has one.
    pub fn insert(
        &mut self,
        odom_from_sensor: &Isometry3<f64>,
        points: &[[f32; 3]],
        trav: &PointTraversability,
    ) -> InsertStats {
        let taken = points.len().min(self.max_points);
        let mut stats = InsertStats {
            over_budget: points.len() - taken,
            ..InsertStats::default()
        };
        for p in &points[..taken] {
            if !p.iter().all(|c| c.is_finite()) {
                stats.non_finite += 1;
                continue;
            }
            let q = odom_from_sensor.transform_point(&Point3::new(
                f64::from(p[0]),
                f64::from(p[1]),
                f64::from(p[2]),
            ));
            let Some(slot) = self.slot(self.index_of([q.x, q.y, q.z])) else {
                stats.outside += 1;
                continue;
            };
            stats.inserted += 1;
            let t = trav.at(&q);
            let v = &mut self.voxels[slot];
            v.hits = v.hits.saturating_add(1);
            if let Some(t) = t {
                stats.with_trav += 1;
                v.trav_updates = v.trav_updates.saturating_add(1);
                let weight = 1.0 / v.trav_updates.min(self.average_window) as f32;
                v.trav += (t - v.trav) * weight;
            }
        }
        let s = &mut self.totals;
        s.inserted += stats.inserted;
        s.with_trav += stats.with_trav;
        s.non_finite += stats.non_finite;
        s.outside += stats.outside;
        s.over_budget += stats.over_budget;
        stats
    }
}
